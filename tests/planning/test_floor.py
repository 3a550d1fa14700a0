"""The planner's floor (ApfPlanner.step(floor_z=...)): a drone pressed down by one above it
keeps its setpoints at the floor instead of being pushed into the pad (docs/methods.md)."""

from __future__ import annotations

import numpy as np

from swarmhive.config import PlannerSpec
from swarmhive.planning.apf import ApfPlanner

FLOOR_Z_M = 0.80  # the paper's pad at 0.70 m, half the 0.20 m tracking height above it


def _press_down(floor_z):
    """A follower 8 cm under the leader, both told to hold where they are; the follower's
    setpoint heights over 1 s of ticks, each drone following its setpoint exactly."""
    planner = ApfPlanner(PlannerSpec(), np.array([0.12, 0.07]))
    positions = np.array([[0.0, 0.0, FLOOR_Z_M + 0.10], [0.0, 0.0, FLOOR_Z_M + 0.02]])
    goals = positions.copy()
    heights = []
    for _ in range(50):
        out = planner.step(positions, goals, 0.02, floor_z=floor_z,
                           measured_velocities=np.zeros((2, 3)))
        positions = out.position.copy()
        heights.append(out.position[1, 2])
    return np.array(heights)


def test_a_drone_pressed_down_by_the_one_above_stops_at_the_floor():
    without = _press_down(None)
    assert without.min() < FLOOR_Z_M - 0.02  # the field alone presses it below
    held = _press_down(FLOOR_Z_M)
    assert held.min() >= FLOOR_Z_M - 1e-9
