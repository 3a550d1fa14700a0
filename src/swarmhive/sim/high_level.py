"""The Crazyflie high-level commander: takeoff, land, go-to and stop.

As the firmware's planner (crazyflie-firmware `src/modules/src/planner.c`, `pptraj.c`), each
command plans a smooth polynomial from the drone's current setpoint to the target in the given
duration; here a 7th-order "smootherstep" s(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7,
whose velocity, acceleration and jerk are zero at both ends. The trajectory's position, velocity,
acceleration and yaw feed the same onboard controller as a full-state setpoint. After the end
the drone holds the target. `stop` stops the motors, as the firmware's does.

Arguments follow cflib's `HighLevelCommander` (absolute heights, absolute go-to).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from swarmhive.geometry import wrap_angle

HighLevelKind = Literal["takeoff", "land", "goto", "stop"]


def smootherstep(tau, duration):
    """s, ds/dt and d2s/dt2 of the rest-to-rest polynomial at normalised time `tau` (clipped to
    [0, 1]) of a move lasting `duration` s; scalars or arrays over drones."""
    tau = np.clip(tau, 0.0, 1.0)
    t2 = tau * tau
    t3 = t2 * tau
    s = t3 * tau * (35.0 - 84.0 * tau + 70.0 * t2 - 20.0 * t3)
    ds = t3 * (140.0 - 420.0 * tau + 420.0 * t2 - 140.0 * t3) / duration
    dds = t2 * (420.0 - 1680.0 * tau + 2100.0 * t2 - 840.0 * t3) / duration**2
    return s, ds, dds


class HighLevelCommander:
    """Polynomial trajectories for N drones; `evaluate(t)` gives full-state setpoints."""

    def __init__(self, n_drones: int):
        n = n_drones
        self.active = np.zeros(n, dtype=bool)
        self.start_t = np.zeros(n)
        self.duration = np.ones(n)
        self.start = np.zeros((n, 3))
        self.goal = np.zeros((n, 3))
        self.start_yaw = np.zeros(n)
        self.yaw_change = np.zeros(n)

    def plan(self, i: int, t: float, kind: HighLevelKind, current: np.ndarray,
             current_yaw: float, target: np.ndarray | None, yaw: float,
             duration_s: float) -> None:
        """Start a trajectory for drone i at time t from `current` (3,) m / `current_yaw` rad.

        takeoff / land: `target` is the absolute height (a scalar or (1,)) or a full (3,)
        position; None lands on the floor (z = 0) below the drone. goto: `target` (3,) absolute.
        """
        if kind == "stop":
            self.active[i] = False
            return
        current = np.asarray(current, dtype=float)
        goal = current.copy()
        if target is None:
            if kind == "goto":
                raise ValueError("goto needs a target position")
            goal[2] = 0.0
        else:
            target = np.atleast_1d(np.asarray(target, dtype=float))
            if target.size == 1:
                goal[2] = target[0]
            else:
                goal = target.reshape(3).copy()
        self.active[i] = True
        self.start_t[i] = t
        self.duration[i] = max(float(duration_s), 1e-3)
        self.start[i] = current
        self.goal[i] = goal
        self.start_yaw[i] = current_yaw
        self.yaw_change[i] = float(wrap_angle(yaw - current_yaw))

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Positions (N, 3), velocities, accelerations and yaws (N,) of every trajectory at t."""
        s, ds, dds = smootherstep((t - self.start_t) / self.duration, self.duration)
        span = self.goal - self.start
        positions = self.start + span * s[:, None]
        velocities = span * ds[:, None]
        accelerations = span * dds[:, None]
        yaws = self.start_yaw + self.yaw_change * s
        return positions, velocities, accelerations, yaws


@dataclass(frozen=True)
class Segment:
    """One drone's rest-to-rest move from `start` to `end` (world frame, m) and `yaw0` to `yaw1`
    (rad), beginning at `t0` (s, simulator clock) and lasting `duration_s`: the CRTP emulator's
    high-level commander (sim.crtp.firmware), one drone at a time."""

    t0: float
    duration_s: float
    start: np.ndarray
    end: np.ndarray
    yaw0: float
    yaw1: float
    kind: str  # "takeoff", "land", "goto"

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """Position (m), velocity (m/s), acceleration (m/s^2) and yaw (rad) at time t."""
        duration = max(self.duration_s, 1e-3)
        s, ds, dds = smootherstep((t - self.t0) / duration, duration)
        delta = self.end - self.start
        yaw_delta = float(wrap_angle(self.yaw1 - self.yaw0))
        return (self.start + s * delta, ds * delta, dds * delta,
                float(wrap_angle(self.yaw0 + s * yaw_delta)))

    def finished(self, t: float) -> bool:
        return t >= self.t0 + self.duration_s
