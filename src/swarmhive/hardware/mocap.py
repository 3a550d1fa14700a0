"""Motion capture through the motioncapture library (vicon, optitrack, qualisys, vrpn, mock...).

`MotionCaptureSource` runs the library's blocking `waitForNextFrame()` on a background thread,
maps rigid bodies to drones by name, and stamps each frame with `clock()` on arrival (the
systems' own timestamps are on their own clocks; the arrival time is on ours, and the
system's latency, a few ms for Vicon, is part of what the ground station compensates).
`poll()` returns the frames received since the previous call, as `MocapFrame`s.

Any object with `poll() -> list[MocapFrame]` and `close()` is a pose source for the backend
(`PoseSource`); the SITL harness passes the simulator's motion capture that way.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np

from swarmhive.mission.interface import MocapFrame

MOCAP_TYPES = ("vicon", "optitrack", "optitrack_closed_source", "qualisys", "nokov", "vrpn",
               "motionanalysis", "fzmotion", "mock")


class MocapError(RuntimeError):
    """The motion-capture system could not be reached or configured (one line)."""


@runtime_checkable
class PoseSource(Protocol):
    def poll(self) -> list[MocapFrame]: ...

    def close(self) -> None: ...


def parse_mocap_spec(spec: str) -> tuple[str, str]:
    """'vicon:192.168.1.10' -> ('vicon', '192.168.1.10'); a bare 'mock' has no host."""
    kind, _, host = spec.partition(":")
    if kind not in MOCAP_TYPES:
        raise MocapError(f"mocap type {kind!r} unknown; expected one of "
                         f"{', '.join(MOCAP_TYPES)}, or zmq:tcp://HOST:PORT")
    return kind, host


class MotionCaptureSource:
    """Frames of the rigid bodies `body_names` (one per drone, in drone order).

    `options` go to `motioncapture.connect` as they are (e.g. {"hostname": ...}; for the
    `mock` type {"rigid_bodies": "name(x,y,z,qw,qx,qy,qz);..."}). `clock` stamps arrivals (s).
    """

    def __init__(self, kind: str, options: dict[str, str], body_names: list[str],
                 clock: Callable[[], float] = time.monotonic, max_frames: int = 2000):
        import motioncapture  # imported here so the simulator path needs no mocap library

        self.body_names = list(body_names)
        self.clock = clock
        try:
            self._mc = motioncapture.connect(kind, dict(options))
        except Exception as err:  # the library raises RuntimeError with the SDK's message
            raise MocapError(f"cannot connect to {kind} motion capture "
                             f"({options.get('hostname', '')}): {err}") from None
        n = len(self.body_names)
        self._positions = np.zeros((n, 3))
        self._quaternions = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        self._frames: deque[MocapFrame] = deque(maxlen=max_frames)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.frames_received = 0
        self.seen_bodies: set[str] = set()
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name=f"mocap-{kind}", daemon=True)
        self._thread.start()

    @classmethod
    def from_spec(cls, spec: str, body_names: list[str],
                  clock: Callable[[], float] = time.monotonic) -> MotionCaptureSource:
        """From the CLI's TYPE:HOST form, e.g. 'vicon:192.168.1.10' or 'optitrack:10.0.0.2';
        for `mock`, what follows the colon is its static bodies: 'mock:cf1(0,0,0,1,0,0,0);...'
        (name(x, y, z, qw, qx, qy, qz), m)."""
        kind, host = parse_mocap_spec(spec)
        if kind == "mock":
            return cls(kind, {"rigid_bodies": host} if host else {}, body_names, clock)
        return cls(kind, {"hostname": host} if host else {}, body_names, clock)

    def _run(self) -> None:
        index = {name: i for i, name in enumerate(self.body_names)}
        try:
            while not self._stop.is_set():
                self._mc.waitForNextFrame()
                t_arrival = self.clock()
                valid = np.zeros(len(self.body_names), dtype=bool)
                for name, body in self._mc.rigidBodies.items():
                    self.seen_bodies.add(name)
                    i = index.get(name)
                    if i is None:
                        continue
                    position = np.asarray(body.position, dtype=float)
                    q = body.rotation
                    quaternion = np.array([q.x, q.y, q.z, q.w], dtype=float)  # scipy order
                    if not (np.all(np.isfinite(position)) and np.all(np.isfinite(quaternion))):
                        continue  # occluded bodies come as NaN from some SDKs
                    self._positions[i], self._quaternions[i], valid[i] = position, quaternion, True
                frame = MocapFrame(t_arrival, self._positions.copy(), self._quaternions.copy(),
                                   valid)
                with self._lock:
                    self._frames.append(frame)
                    self.frames_received += 1
        except Exception as err:  # surfaced to the backend: silence then trips the watchdog
            self.error = err

    def poll(self) -> list[MocapFrame]:
        with self._lock:
            frames = list(self._frames)
            self._frames.clear()
        return frames

    def missing_bodies(self) -> list[str]:
        """Drones' rigid bodies not seen in any frame so far (for the dry run)."""
        return [name for name in self.body_names if name not in self.seen_bodies]

    def bind_clock(self, clock: Callable[[], float]) -> None:
        """Stamp arrivals with `clock` (s) from now on: the backend binds its own clock."""
        self.clock = clock

    def close(self) -> None:
        # waitForNextFrame cannot be interrupted; the daemon thread ends with the next frame
        self._stop.set()
        self._thread.join(timeout=2.0)
