"""The one interface between the ground station and the world it flies in.

The ground station sees the world only as timestamped observations and acts only by returning
commands. The simulator (`swarmhive.sim.backend.SimBackend`) and real hardware
(`swarmhive.hardware.cflib_backend.CflibBackend`) implement `Backend`; `check_backend` is the
conformance check every backend must pass.

All arrays are over drones, in the order of `Backend.drone_names`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Protocol, runtime_checkable

import numpy as np

from swarmhive.vision.tracker import TrackResult


@dataclass(frozen=True)
class MocapFrame:
    """One motion-capture frame: every drone's pose at `t_capture` (backend clock, s).

    `valid[i]` is False where drone i was not seen in this frame (its row is then stale).
    """

    t_capture: float
    positions: np.ndarray  # (N, 3) m, world frame
    quaternions: np.ndarray  # (N, 4) x, y, z, w
    valid: np.ndarray  # (N,) bool


@dataclass(frozen=True)
class TagDetection:
    """The tag as the leader's camera saw it, sent by the leader to the ground station.

    Pose of the tag in the OpenCV camera frame. `t_capture` is the frame's mid-exposure time and
    `t_arrival` when the ground station received it (both backend clock), so the latency is
    explicit. `predicted` marks estimates the optical-flow tracker carried through a missed
    detection.
    """

    t_capture: float
    t_arrival: float
    tag_id: int
    position_m: np.ndarray  # (3,) tag centre in the camera frame
    rotation: np.ndarray  # (3, 3) tag frame -> camera frame
    corners_px: np.ndarray  # (4, 2)
    predicted: bool = False
    decision_margin: float = 0.0

    @classmethod
    def from_track(cls, track: TrackResult, t_arrival: float) -> TagDetection:
        """What the leader sends of one tracked frame, arriving at `t_arrival` (s)."""
        d = track.detection
        return cls(t_capture=float(track.t_capture), t_arrival=float(t_arrival),
                   tag_id=int(d.tag_id), position_m=np.asarray(d.position_m, float),
                   rotation=np.asarray(d.rotation, float),
                   corners_px=np.asarray(d.corners_px, float), predicted=bool(track.predicted),
                   decision_margin=float(d.decision_margin))


@dataclass(frozen=True)
class Observations:
    """Everything that reached the ground station since the previous tick."""

    t: float
    mocap: list[MocapFrame] = field(default_factory=list)
    detections: list[TagDetection] = field(default_factory=list)
    link_ok: np.ndarray | None = None  # (N,) bool: radio link to each drone alive
    # (N,) bool: the drone's battery has stayed under its critical voltage (None: not known)
    battery_critical: np.ndarray | None = None


class Mode(IntEnum):
    """What a drone's onboard controller does with the setpoint it holds."""

    IDLE = 0  # disarmed on the ground, motors stopped
    FULL_STATE = 1  # track position, velocity, acceleration and yaw
    POSITION = 2  # track position and yaw only
    CUT = 3  # emergency stop: motors off now, stays off
    # Attitude level, yaw rate zero, height held at the setpoint's z: what a stock Crazyflie's
    # commander watchdog does after 0.5 s without a setpoint (commander.c). No ground station
    # sends it; the simulated firmware does (sim.onboard).
    LEVEL = 4
    # Setpoints of a stock Crazyflie's generic commander that no SwarmHive ground station
    # sends, flown by the simulated firmware (sim.crtp.commander) for other tools' scripts:
    VELOCITY = 5  # track the velocity (world frame) on all three axes, and yaw
    HOVER = 6  # track the horizontal velocity (world frame), hold the height at z, and yaw
    # Tilt given as the horizontal acceleration it makes in hover (the acceleration's x, y),
    # height held at z, and yaw: the firmware's roll / pitch angle setpoints (zDistance).
    ATTITUDE = 7


@dataclass(frozen=True)
class SwarmCommand:
    """Setpoints for every drone, sent at the ground station's control rate."""

    t: float
    modes: np.ndarray  # (N,) int, values of Mode
    positions: np.ndarray  # (N, 3) m
    velocities: np.ndarray  # (N, 3) m/s
    accelerations: np.ndarray  # (N, 3) m/s^2
    yaws: np.ndarray  # (N,) rad

    @classmethod
    def hold(cls, t: float, modes: np.ndarray, positions: np.ndarray, yaws: np.ndarray):
        n = len(modes)
        return cls(t, np.asarray(modes), np.asarray(positions, float), np.zeros((n, 3)),
                   np.zeros((n, 3)), np.asarray(yaws, float))


class BackendStop(RuntimeError):
    """Raised by `Backend.advance` when the backend itself has ended the flight (a lab's safety
    landing has brought every drone down); `reason` says why. The flight loop ends on it."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


@runtime_checkable
class Backend(Protocol):
    """A world the ground station can fly in: the simulator or the lab."""

    drone_names: list[str]

    def now(self) -> float:
        """The backend's clock, seconds."""
        ...

    def advance(self, until_t: float) -> Observations:
        """Let the world run until `until_t` (simulated, or waited for on hardware) and return
        what the ground station received meanwhile."""
        ...

    def send(self, command: SwarmCommand) -> None:
        """Stream setpoints to the drones."""
        ...

    def close(self) -> None:
        """Stop every drone's motors and release the backend's resources."""
        ...


def check_backend(backend: Backend, duration_s: float = 0.5, step_s: float = 0.02) -> None:
    """Conformance check: raise AssertionError naming the first thing a backend gets wrong.

    Drives the backend for `duration_s` with idle commands and checks the clock, the shapes
    and the timestamps of what it returns. Does not arm or fly anything.
    """
    assert isinstance(backend, Backend), "does not implement the Backend protocol"
    names = list(backend.drone_names)
    assert names and len(set(names)) == len(names), "drone_names must be non-empty and unique"
    n = len(names)
    t0 = backend.now()
    t_prev = t0
    last_capture = -np.inf
    seen_mocap = False
    while backend.now() < t0 + duration_s:
        idle = SwarmCommand.hold(backend.now(), np.full(n, Mode.IDLE), np.zeros((n, 3)),
                                 np.zeros(n))
        backend.send(idle)
        obs = backend.advance(backend.now() + step_s)
        assert obs.t >= t_prev, "clock went backwards"
        assert backend.now() >= obs.t - 1e-9, "now() is behind the observations' time"
        t_prev = obs.t
        for frame in obs.mocap:
            seen_mocap = True
            assert frame.positions.shape == (n, 3), "mocap positions must be (N, 3)"
            assert frame.quaternions.shape == (n, 4), "mocap quaternions must be (N, 4)"
            assert frame.valid.shape == (n,), "mocap valid must be (N,)"
            assert frame.t_capture <= obs.t + 1e-9, "mocap frame captured in the future"
            assert frame.t_capture >= last_capture, "mocap frames out of order"
            last_capture = frame.t_capture
        for det in obs.detections:
            assert det.t_capture <= det.t_arrival <= obs.t + 1e-9, "detection timestamps"
            assert det.position_m.shape == (3,) and det.rotation.shape == (3, 3)
        if obs.link_ok is not None:
            assert obs.link_ok.shape == (n,), "link_ok must be (N,)"
    assert seen_mocap, f"no motion-capture frame in {duration_s} s"
