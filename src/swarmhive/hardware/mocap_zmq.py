"""Motion capture received over ZeroMQ (`--mocap zmq:tcp://HOST:PORT`).

For a lab whose motion-capture PC bridges its frames onto the network (and for the
software-in-the-loop world, which streams its motion capture the same way): a SUB socket
connected to the bridge's PUB, one `mission.mocap_stream` message per frame. Frames are
stamped with the publisher's capture time mapped onto the backend's clock (the offset between
the wall clock and the backend's clock at receipt), so a ground station that is late to read
them still knows when each pose was true. Receiving happens in ZeroMQ's own I/O thread;
`poll()` only drains what arrived.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np

from swarmhive.hardware.mocap import MocapError
from swarmhive.hardware.zmq_inbox import drain
from swarmhive.mission.interface import MocapFrame
from swarmhive.mission.mocap_stream import MocapMessageError, decode_frame

_MAX_QUEUED = 2000  # frames: ~10 s at 200 Hz; older ones are dropped by the socket


class ZmqPoseSource:
    """Frames of the rigid bodies `body_names` (one per drone, in drone order) from the
    publisher at `address` ('tcp://host:port')."""

    def __init__(self, address: str, body_names: list[str],
                 clock: Callable[[], float] = time.monotonic,
                 wall_clock: Callable[[], float] = time.time, context=None):
        import zmq

        if not address.startswith(("tcp://", "ipc://")):
            raise MocapError(f"zmq motion capture address {address!r}: expected tcp://HOST:PORT")
        self._zmq = zmq
        self.body_names = list(body_names)
        self.clock, self.wall_clock = clock, wall_clock
        self._socket = (context or zmq.Context.instance()).socket(zmq.SUB)
        self._socket.setsockopt(zmq.SUBSCRIBE, b"")
        self._socket.setsockopt(zmq.RCVHWM, _MAX_QUEUED)
        self._socket.setsockopt(zmq.LINGER, 0)
        try:
            self._socket.connect(address)
        except zmq.ZMQError as err:
            self._socket.close()
            raise MocapError(f"zmq motion capture {address!r}: {err}") from None
        n = len(self.body_names)
        self._positions = np.zeros((n, 3))
        self._quaternions = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        self.frames_received = 0
        self.bad_messages = 0
        self.seen_bodies: set[str] = set()
        self._lock = threading.Lock()  # a ZeroMQ socket is not thread-safe

    def poll(self) -> list[MocapFrame]:
        """Frames received since the previous call, oldest first (any thread)."""
        with self._lock:
            return self._drain()

    def _drain(self) -> list[MocapFrame]:
        frames: list[MocapFrame] = []
        for raw, _, to_backend in drain(self._socket, self._zmq, self.clock, self.wall_clock):
            try:
                poses = decode_frame(raw, self.body_names)
            except MocapMessageError:
                self.bad_messages += 1
                continue
            valid = poses.valid
            self._positions[valid] = poses.positions[valid]
            self._quaternions[valid] = poses.quaternions[valid]
            self.seen_bodies.update(n for n, ok in zip(self.body_names, valid, strict=True) if ok)
            self.frames_received += 1
            frames.append(MocapFrame(to_backend(poses.t_wall), self._positions.copy(),
                                     self._quaternions.copy(), valid.copy()))
        return frames

    def bind_clock(self, clock: Callable[[], float]) -> None:
        """Map capture times onto `clock` (s) from now on: the backend binds its own clock."""
        self.clock = clock

    def close(self) -> None:
        with self._lock:
            self._socket.close()
