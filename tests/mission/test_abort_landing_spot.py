"""An abort lands the swarm clear of where the robot will drive, not only of where it is."""

from __future__ import annotations

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.estimation.base import PlatformEstimate
from swarmhive.mission.ground_station import GroundStation


def _estimate(position_xy, velocity_xy, yaw) -> PlatformEstimate:
    return PlatformEstimate(t=60.0, position=np.array([*position_xy, 0.7]),
                            velocity=np.array([*velocity_xy, 0.0]), yaw=yaw, yaw_rate=0.0,
                            position_cov=np.eye(3) * 1e-4, valid=True, age_s=0.05)


def _landing_spots(swarm_xy, velocity_xy, yaw: float = 0.0) -> np.ndarray:
    """The abort's goals of a Delta line centred at swarm_xy, across the heading, over a
    robot whose last estimate is at the origin."""
    gs = GroundStation(load_scenario("paper").ground_station, "predictive")
    across = 0.28 * np.array([-np.sin(yaw), np.cos(yaw)])
    xy = np.asarray(swarm_xy, float) + np.outer([0.0, 1.0, -1.0], across)
    positions = np.column_stack([xy, np.full(3, 1.1)])
    gs.home = positions.copy()
    gs.home[:, 2] = 0.0
    gs.last_estimate = _estimate((0.0, 0.0), velocity_xy, yaw)
    return gs._abort_goals(positions, gs.last_estimate)


@pytest.mark.parametrize("ahead_m", [-0.7, -0.2, 0.0, 0.2, 0.7])
def test_an_abort_over_a_moving_robot_lands_off_its_track(ahead_m):
    """Trial 3100000000 (random, dev seed): the swarm tracked 0.7 m ahead of a pad driving at
    1 m/s when the time limit ended the flight; the abort's spot, turned "away from the robot"
    from its last position, lay 2 m ahead on its path, and the robot drove into two drones."""
    spots = _landing_spots((ahead_m, 0.0), (1.0, 0.0))
    track_x = np.linspace(0.0, 5.0, 51)  # the next 5 s (mission.abort_clear_horizon_s)
    for x, y in spots[:, :2]:
        clearance = np.min(np.hypot(track_x - x, y))
        assert clearance > 1.0, (x, y)


def test_a_swarm_behind_a_stationary_robot_lands_farther_behind_as_configured():
    """The configured offset (behind the pad's heading) where it is already the farthest."""
    spots = _landing_spots((0.0, -1.2), (0.0, 0.0), yaw=np.pi / 2)
    offset = load_scenario("paper").ground_station.mission.safe_landing_offset_m
    np.testing.assert_allclose(spots[0, :2], [0.0, -1.2 - abs(offset[0])], atol=1e-9)
