"""The differential-drive robot carrying the landing pad.

The robot starts at the origin heading `RobotSpec.heading_rad` (0: +x, docs/architecture.md,
conventions) and drives along a path at a speed profile limited by its acceleration; the path
is laid out in its start frame (heading +x) and turned to the world by that heading. Motion is
a closed-form function of time, so `Robot.state(t)` is deterministic and costs a few scalar
operations. A differential drive cannot slip sideways: the heading is always the path's
tangent and the yaw rate is curvature x speed.

Paths (`RobotPath.kind`): stationary; line (straight along +x); arc (turn left by
`arc_angle_rad` on `radius_m`, then straight); circle (left turns on `radius_m` forever);
s_curve (y = A sin(2 pi x / wavelength)); stop_and_go (straight, alternately driving and
standing still for `stop_period_s` each); waypoints (straight legs through `waypoints_m` with
fillets of `radius_m`, sim.waypoint_path).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarmhive.config import PadSpec, RobotPath, RobotSpec
from swarmhive.sim.waypoint_path import WaypointPath


@dataclass(frozen=True)
class PlatformState:
    """The pad's pose and motion: `position` (3,) m of the pad centre on the pad surface (world
    frame), `yaw` rad, `velocity` (3,) m/s, `yaw_rate` rad/s."""

    position: np.ndarray
    yaw: float
    velocity: np.ndarray
    yaw_rate: float


def _trapezoid_distance(t: float, speed: float, accel: float) -> tuple[float, float]:
    """Distance and speed after `t` s starting from rest, accelerating at `accel` to `speed`."""
    if t <= 0.0 or speed <= 0.0:
        return 0.0, 0.0
    t_ramp = speed / accel
    if t < t_ramp:
        return 0.5 * accel * t * t, accel * t
    return 0.5 * speed * t_ramp + speed * (t - t_ramp), speed


def _drive_segment(t: float, period: float, speed: float, accel: float) -> tuple[float, float]:
    """Distance and speed `t` s into a drive of `period` s that starts and ends at rest."""
    peak = min(speed, 0.5 * accel * period)  # short periods never reach the cruise speed
    t_ramp = peak / accel
    total = peak * (period - t_ramp)
    if t <= 0.0:
        return 0.0, 0.0
    if t >= period:
        return total, 0.0
    if t < t_ramp:
        return 0.5 * accel * t * t, accel * t
    if t <= period - t_ramp:
        return 0.5 * peak * t_ramp + peak * (t - t_ramp), peak
    left = period - t
    return total - 0.5 * accel * left * left, accel * left


class Robot:
    """The robot and its pad. `state(t)` gives the pad's `PlatformState` at time t (s)."""

    def __init__(self, robot: RobotSpec, pad: PadSpec, brake_at_s: float | None = None):
        self.spec = robot
        self.path: RobotPath = robot.path
        self.pad_height_m = pad.height_m
        self.pad_radius_m = pad.radius_m
        self.body_radius_m = robot.body_radius_m
        self.pad_edge_margin_m = pad.edge_margin_m
        # Fault: from this time the robot brakes at its acceleration limit and stays stopped.
        self.brake_at_s = brake_at_s
        if self.path.kind == "s_curve":
            self._build_s_curve_table()
        self._route = (WaypointPath(np.vstack([[0.0, 0.0], self.path.waypoints_m]),
                                    self.path.radius_m)
                       if self.path.kind == "waypoints" else None)
        self._heading0 = robot.heading_rad
        self._cos0, self._sin0 = math.cos(robot.heading_rad), math.sin(robot.heading_rad)

    # --- speed profile ----------------------------------------------------------------------

    def _distance_along(self, t: float) -> tuple[float, float]:
        """Distance along the path (m) and speed (m/s) at time t."""
        path = self.path
        if path.kind == "stationary":
            return 0.0, 0.0
        if self.brake_at_s is not None and t > self.brake_at_s:
            s_brake, v_brake = self._undisturbed(self.brake_at_s)
            dt = min(t - self.brake_at_s, v_brake / path.accel_mps2)
            return s_brake + v_brake * dt - 0.5 * path.accel_mps2 * dt * dt, max(
                0.0, v_brake - path.accel_mps2 * dt)
        return self._undisturbed(t)

    def _undisturbed(self, t: float) -> tuple[float, float]:
        path = self.path
        t = t - path.start_delay_s
        if path.kind != "stop_and_go":
            return _trapezoid_distance(t, path.speed_mps, path.accel_mps2)
        if t <= 0.0:
            return 0.0, 0.0
        cycle = 2.0 * path.stop_period_s
        done, phase = divmod(t, cycle)
        per_cycle, _ = _drive_segment(path.stop_period_s, path.stop_period_s, path.speed_mps,
                                      path.accel_mps2)
        s, v = _drive_segment(phase, path.stop_period_s, path.speed_mps, path.accel_mps2)
        return done * per_cycle + s, v

    # --- path geometry ----------------------------------------------------------------------

    def _build_s_curve_table(self) -> None:
        amp, wave = self.path.s_curve_amplitude_m, self.path.s_curve_wavelength_m
        x = np.linspace(0.0, wave, 4001)
        slope = amp * 2.0 * math.pi / wave * np.cos(2.0 * math.pi * x / wave)
        ds = np.sqrt(1.0 + slope * slope)
        arc = np.concatenate([[0.0], np.cumsum(0.5 * (ds[1:] + ds[:-1]) * np.diff(x))])
        self._s_table_x, self._s_table_arc, self._s_period = x, arc, float(arc[-1])

    def _geometry(self, s: float) -> tuple[float, float, float, float]:
        """Position (x, y), heading and curvature at arc length s."""
        path = self.path
        kind = path.kind
        if kind in ("line", "stop_and_go", "stationary"):
            return s, 0.0, 0.0, 0.0
        if self._route is not None:
            return self._route.geometry(s)
        if kind in ("circle", "arc"):
            radius = path.radius_m
            turn = s / radius
            if kind == "arc" and turn > path.arc_angle_rad:
                end = path.arc_angle_rad
                x0, y0 = radius * math.sin(end), radius * (1.0 - math.cos(end))
                rest = s - end * radius
                return x0 + rest * math.cos(end), y0 + rest * math.sin(end), end, 0.0
            return radius * math.sin(turn), radius * (1.0 - math.cos(turn)), turn, 1.0 / radius
        # s_curve
        amp, wave = path.s_curve_amplitude_m, path.s_curve_wavelength_m
        periods, rest = divmod(s, self._s_period)
        x = periods * wave + float(np.interp(rest, self._s_table_arc, self._s_table_x))
        k = 2.0 * math.pi / wave
        slope = amp * k * math.cos(k * x)
        second = -amp * k * k * math.sin(k * x)
        curvature = second / (1.0 + slope * slope) ** 1.5
        return x, amp * math.sin(k * x), math.atan(slope), curvature

    def state(self, t: float) -> PlatformState:
        s, speed = self._distance_along(t)
        x, y, heading, curvature = self._geometry(s)
        if self._heading0 != 0.0:  # the start frame turned to the world
            x, y = self._cos0 * x - self._sin0 * y, self._sin0 * x + self._cos0 * y
            heading += self._heading0
        c, si = math.cos(heading), math.sin(heading)
        return PlatformState(np.array([x, y, self.pad_height_m]), heading,
                             np.array([speed * c, speed * si, 0.0]), speed * curvature)
