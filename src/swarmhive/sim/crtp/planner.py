"""The onboard high-level commander's trajectories: takeoff, land, go-to.

The firmware (`planner.c`, `pptraj.c`) plans each of these as a 7th-order polynomial from the
current setpoint to the target, with zero velocity, acceleration and jerk at both ends. We use
the same shape, s(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7, on every axis and on yaw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _smoothstep7(tau: float) -> tuple[float, float, float]:
    """s, ds/dtau, d2s/dtau2 of the 7th-order rest-to-rest polynomial on tau in [0, 1]."""
    tau = min(max(tau, 0.0), 1.0)
    s = 35 * tau**4 - 84 * tau**5 + 70 * tau**6 - 20 * tau**7
    ds = 140 * tau**3 - 420 * tau**4 + 420 * tau**5 - 140 * tau**6
    dds = 420 * tau**2 - 1680 * tau**3 + 2100 * tau**4 - 840 * tau**5
    return s, ds, dds


def wrap_angle(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True)
class Segment:
    """A rest-to-rest move from `start` to `end` (world frame, m) and `yaw0` to `yaw1` (rad),
    beginning at `t0` (s, simulator clock) and lasting `duration_s`."""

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
        s, ds, dds = _smoothstep7((t - self.t0) / duration)
        delta = self.end - self.start
        yaw_delta = wrap_angle(self.yaw1 - self.yaw0)
        position = self.start + s * delta
        velocity = ds / duration * delta
        acceleration = dds / duration**2 * delta
        return position, velocity, acceleration, wrap_angle(self.yaw0 + s * yaw_delta)

    def finished(self, t: float) -> bool:
        return t >= self.t0 + self.duration_s
