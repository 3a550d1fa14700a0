"""Lab safety, as a pure state machine the hardware backend consults on every tick.

    NOMINAL --(Ctrl-C, watchdog, fence breach)--> LANDING --(Ctrl-C again)--> CUT
    NOMINAL --(Ctrl-C twice)--> CUT

- Every setpoint is checked (`filter_command`): positions are clipped into the geofence box,
  velocity and acceleration to their norms' limits. With `breach_action="land"`, a setpoint
  outside the fence is not clipped but lands the swarm instead. Whatever the action, a drone
  *measured* outside the fence by more than `breach_tolerance_m` lands the swarm.
- Watchdogs (`check`): once flying, motion capture silent for `mocap_timeout_s`, the leader's
  camera stream silent for `detection_timeout_s` (the camera node sends a heartbeat with
  every processed frame, tag seen or not, so silence means the stream is gone, not that the
  tag is out of view), or a radio link down for `link_timeout_s` -> LANDING.
- A drone whose link is down cannot be told to land: its own firmware watchdog stops its
  motors (2 s without setpoints, Crazyflie commander.c). The others land.

No clock, no I/O: times are passed in (s, backend clock), so every path is testable.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from enum import StrEnum

import numpy as np

from swarmhive.mission.awake_clock import AwakeClock
from swarmhive.mission.interface import SwarmCommand


class SafetyState(StrEnum):
    NOMINAL = "nominal"
    LANDING = "landing"
    CUT = "cut"


@dataclass(frozen=True)
class SafetyLimits:
    """Limits for a lab flight; defaults fit a 6 x 6 x 2.5 m Vicon volume."""

    fence_min_m: tuple[float, float, float] = (-3.0, -3.0, -0.1)  # world frame
    fence_max_m: tuple[float, float, float] = (3.0, 3.0, 2.5)
    max_speed_mps: float = 2.0  # above the paper's 1.5 m/s platform speed
    max_accel_mps2: float = 6.0
    breach_action: str = "clip"  # "clip" | "land"
    breach_tolerance_m: float = 0.3
    mocap_timeout_s: float = 0.3  # 30 frames at Vicon's 100 Hz
    detection_timeout_s: float = 1.0  # 30 frames of the 30 fps camera
    link_timeout_s: float = 0.5
    land_speed_mps: float = 0.3  # descent speed of the safety landing
    landed_height_m: float = 0.08  # below this (above the floor), a drone counts as down
    # A battery under its voltage_critical this long without a break is flat (a sag under a
    # burst of thrust lasts a fraction of a second): that drone is landed.
    battery_critical_hold_s: float = 1.0
    # A gap between two checks longer than this is the monitor's own stall (its process frozen
    # or starved): it counts this long only toward a stream's silence (mission.awake_clock).
    max_check_gap_s: float = 0.1

    def __post_init__(self):
        if self.breach_action not in ("clip", "land"):
            raise ValueError(f"breach_action must be 'clip' or 'land', got {self.breach_action!r}")
        if np.any(np.asarray(self.fence_min_m) >= np.asarray(self.fence_max_m)):
            raise ValueError("fence_min_m must be below fence_max_m on every axis")


@dataclass
class SafetyMonitor:
    """Tracks the streams and decides when the swarm must land or cut its motors."""

    limits: SafetyLimits
    n_drones: int
    watch_detections: bool = True
    state: SafetyState = SafetyState.NOMINAL
    reason: str = ""
    events: list[tuple[float, str]] = field(default_factory=list)
    flying: bool = False
    last_mocap_t: float | None = None
    last_detection_t: float | None = None
    link_down_since: np.ndarray = field(init=False)  # (N,) s, nan where the link is up
    link_drops: np.ndarray = field(init=False)  # (N,) times each link went down

    def __post_init__(self) -> None:
        self.link_down_since = np.full(self.n_drones, np.nan)
        self.link_drops = np.zeros(self.n_drones, dtype=int)
        self._awake = AwakeClock(self.limits.max_check_gap_s)

    # --- inputs ---------------------------------------------------------------------------------
    def start_flight(self, t: float) -> None:
        """Arm the watchdogs (call at takeoff). Silence counts from now, not from boot."""
        self.flying = True
        self.last_mocap_t = t if self.last_mocap_t is None else max(self.last_mocap_t, t)
        self.last_detection_t = t if self.last_detection_t is None else max(
            self.last_detection_t, t)

    def mocap_arrived(self, t: float) -> None:
        self.last_mocap_t = t

    def detection_arrived(self, t: float) -> None:
        """The camera's newest message was received at t; an older one (a receiver nobody
        polled between two flights) does not move the stream's last sign of life back."""
        if self.last_detection_t is not None and t <= self.last_detection_t:
            return
        self.last_detection_t = t

    def links(self, t: float, link_ok: np.ndarray) -> None:
        link_ok = np.asarray(link_ok, dtype=bool)
        newly_down = ~link_ok & np.isnan(self.link_down_since)
        self.link_down_since[newly_down] = t
        self.link_drops += newly_down
        self.link_down_since[link_ok] = np.nan

    def interrupt(self, t: float) -> SafetyState:
        """Ctrl-C: the first lands everyone, the second cuts every motor."""
        if self.state == SafetyState.NOMINAL:
            self._trigger(t, SafetyState.LANDING, "interrupted (Ctrl-C): landing all")
        else:
            self._trigger(t, SafetyState.CUT, "interrupted twice (Ctrl-C): motors cut")
        return self.state

    # --- decisions ------------------------------------------------------------------------------
    def check(self, t: float, positions: np.ndarray | None = None) -> SafetyState:
        """Run the watchdogs and the measured-position fence at time t; returns the state."""
        self._awake.tick(t)
        if self.state != SafetyState.NOMINAL or not self.flying:
            return self.state
        lim = self.limits
        # Silence in the monitor's awake time: its own stall is not a stream's outage.
        mocap_silent = (None if self.last_mocap_t is None else
                        float(self._awake.silence(t, self.last_mocap_t)))
        camera_silent = (None if self.last_detection_t is None else float(
            self._awake.silence(t, self.last_detection_t)))
        if mocap_silent is not None and mocap_silent > lim.mocap_timeout_s:
            self._trigger(t, SafetyState.LANDING,
                          f"motion capture silent for {mocap_silent:.2f} s")
        elif (self.watch_detections and camera_silent is not None
              and camera_silent > lim.detection_timeout_s):
            self._trigger(t, SafetyState.LANDING,
                          f"leader camera silent for {camera_silent:.2f} s")
        else:
            down_for = t - self.link_down_since
            lost = np.flatnonzero(down_for > lim.link_timeout_s)
            if lost.size:
                self._trigger(t, SafetyState.LANDING, f"radio link lost to drone {lost[0]}")
            elif positions is not None and self.outside_fence(positions, lim.breach_tolerance_m):
                self._trigger(t, SafetyState.LANDING, "drone outside the geofence")
        return self.state

    def outside_fence(self, positions: np.ndarray, margin: float = 0.0) -> bool:
        p = np.asarray(positions, dtype=float)
        lo = np.asarray(self.limits.fence_min_m) - margin
        hi = np.asarray(self.limits.fence_max_m) + margin
        return bool(np.any((p < lo) | (p > hi)))

    def filter_command(self, t: float, command: SwarmCommand) -> SwarmCommand:
        """The command clipped to the fence and the speed / acceleration limits."""
        lim = self.limits
        if lim.breach_action == "land" and self.outside_fence(command.positions):
            if self.state == SafetyState.NOMINAL:
                self._trigger(t, SafetyState.LANDING, "setpoint outside the geofence")
        positions = np.clip(command.positions, lim.fence_min_m, lim.fence_max_m)
        return replace(command, positions=positions,
                       velocities=_clip_norm(command.velocities, lim.max_speed_mps),
                       accelerations=_clip_norm(command.accelerations, lim.max_accel_mps2))

    def _trigger(self, t: float, state: SafetyState, reason: str) -> None:
        self.state, self.reason = state, reason
        self.events.append((t, reason))


def _clip_norm(vectors: np.ndarray, limit: float) -> np.ndarray:
    """Scale each row of (N, 3) `vectors` down to at most `limit` in norm, keeping direction."""
    vectors = np.asarray(vectors, dtype=float)
    norms = np.linalg.norm(vectors, axis=1, keepdims=True)
    scale = np.minimum(1.0, limit / np.maximum(norms, 1e-12))
    return vectors * scale
