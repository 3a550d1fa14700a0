"""Ideal point agents that fly the planner's setpoints as the onboard controller does, without
its lag: the velocity setpoint plus the position loop's pull toward the position setpoint
(PlannerSpec.tracking_gain_per_s, the drones' kp_pos), the velocity the braking cap limits. The
planner's own limits (max velocity, max acceleration, braking cap) are the only dynamics."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmhive.config import PlannerSpec
from swarmhive.planning import ApfPlanner
from swarmhive.planning.failure_modes import metric_scale


@dataclass
class Flight:
    positions: np.ndarray  # (T+1, N, 3) m
    velocities: np.ndarray  # (T, N, 3) m/s, the setpoints flown
    min_clearance_m: float  # over the whole flight, between any two bodies
    reached_s: float | None  # first time every planned agent is within 2 cm of its goal
    outputs: list  # PlannerOutput per tick


def clearances(positions: np.ndarray, radii: np.ndarray, stretch: float = 1.0) -> np.ndarray:
    """Pairwise body clearances (N*(N-1)/2,) m in the planner's (stretched) metric."""
    i, j = np.triu_indices(len(positions), k=1)
    offset = (positions[i] - positions[j]) * metric_scale(stretch)
    return np.linalg.norm(offset, axis=1) - radii[i] - radii[j]


def fly(start, goals, radii, spec: PlannerSpec, duration_s: float, dt: float = 0.02,
        active=None, goal_velocities=None, tolerance_m: float = 0.02) -> Flight:
    planner = ApfPlanner(spec, radii)
    p = np.array(start, dtype=float)
    goals = np.array(goals, dtype=float)
    planned = np.ones(len(p), bool) if active is None else np.asarray(active)
    trace, speeds, outputs = [p.copy()], [], []
    min_clearance, reached = np.inf, None
    for k in range(int(round(duration_s / dt))):
        out = planner.step(p, goals, dt, goal_velocities=goal_velocities, active=active)
        p = p + (out.velocity + spec.tracking_gain_per_s * (out.position - p)) * dt
        if goal_velocities is not None:
            goals = goals + np.asarray(goal_velocities) * dt
        trace.append(p.copy())
        speeds.append(out.velocity)
        outputs.append(out)
        if len(p) > 1:
            min_clearance = min(min_clearance, clearances(p, radii, spec.vertical_stretch).min())
        error = np.linalg.norm(p - goals, axis=1)[planned]
        if reached is None and (error < tolerance_m).all():
            reached = (k + 1) * dt
    return Flight(np.array(trace), np.array(speeds), float(min_clearance), reached, outputs)
