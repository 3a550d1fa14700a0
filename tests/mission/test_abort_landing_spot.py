"""An abort lands the swarm clear of where the robot will drive, not only of where it is."""

from __future__ import annotations

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.estimation.base import PlatformEstimate
from swarmhive.mission.ground_station import GroundStation


def _estimate(position_xy, velocity_xy, yaw, yaw_rate=0.0) -> PlatformEstimate:
    return PlatformEstimate(t=60.0, position=np.array([*position_xy, 0.7]),
                            velocity=np.array([*velocity_xy, 0.0]), yaw=yaw, yaw_rate=yaw_rate,
                            position_cov=np.eye(3) * 1e-4, valid=True, age_s=0.05)


def _landing_spots(swarm_xy, velocity_xy, yaw: float = 0.0, yaw_rate: float = 0.0) -> np.ndarray:
    """The abort's goals of a Delta line centred at swarm_xy, across the heading, over a
    robot whose last estimate is at the origin."""
    gs = GroundStation(load_scenario("paper").ground_station, "predictive")
    across = 0.28 * np.array([-np.sin(yaw), np.cos(yaw)])
    xy = np.asarray(swarm_xy, float) + np.outer([0.0, 1.0, -1.0], across)
    positions = np.column_stack([xy, np.full(3, 1.1)])
    gs.home = positions.copy()
    gs.home[:, 2] = 0.0
    gs.last_estimate = _estimate((0.0, 0.0), velocity_xy, yaw, yaw_rate)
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


@pytest.mark.parametrize("noise_mps", [-0.007, 0.0, 0.007])
@pytest.mark.parametrize("yaw", [0.0, -1.1, 2.5])
def test_an_abort_over_a_standing_robot_lands_beside_its_line_whatever_its_velocity_noise(
        noise_mps, yaw):
    """Trial 3500000031 (random, dev seed, stop-and-go): the time limit ended a descent over a
    standing robot whose estimate drifted 7 mm/s backward; "ahead" then kept 3.5 cm more
    clear of that track than "behind", the swarm flew 2 m ahead, and the robot drove on into
    it as it landed. A differential drive moves along its heading, either way: the spot is
    beside that line."""
    heading = np.array([np.cos(yaw), np.sin(yaw)])
    spots = _landing_spots((0.0, 0.0), noise_mps * heading, yaw=yaw)
    across = np.array([-heading[1], heading[0]])
    offset = abs(load_scenario("paper").ground_station.mission.safe_landing_offset_m[0])
    for spot in spots[:, :2]:
        assert abs(spot @ across) > offset - 0.3  # the Delta line's own width either side
    assert abs(spots[0, :2] @ heading) < 1e-9  # the leader's spot straight beside the pad


def test_an_abort_beside_a_turning_robot_lands_outside_its_turn():
    """On a 1 m circle (1 m/s, turning left), the spot 2 m to its left lies on the circle."""
    spots = _landing_spots((0.0, 0.0), (1.0, 0.0), yaw=0.0, yaw_rate=1.0)
    circle = np.column_stack([np.sin(np.linspace(0, 2 * np.pi, 100)),
                              1.0 - np.cos(np.linspace(0, 2 * np.pi, 100))])
    for spot in spots[:, :2]:
        assert spot[1] < 0.0  # the right: outside the turn
        assert np.min(np.linalg.norm(circle - spot, axis=1)) > 1.5
