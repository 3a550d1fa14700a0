"""The spin search (MethodSpec.search_pattern "spin", the paper method's): while the tag has
never been seen, the leader turns on the spot at mission.search_yaw_rate_rad_s. Flown in the
simulator's physics (its attitude loop turns the drone), with no camera frames at all."""

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.geometry import yaw_of
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.phases import Phase
from swarmhive.mission.runner import fly
from swarmhive.sim.backend import SimBackend
from tests.mission.kinematic_world import start_line


@pytest.mark.parametrize("rate_rad_s", [0.4, 0.15])
def test_the_leader_turns_at_the_configured_rate_and_the_followers_hold_the_formation(
        rate_rad_s: float) -> None:
    scenario = load_scenario().with_overrides(**{
        "faults.frame_drop_prob": 1.0,  # no frame ever reaches the detector
        "mission.search_yaw_rate_rad_s": rate_rad_s, "mission.time_limit_s": 12.0})
    start = start_line(scenario)
    backend = SimBackend(scenario, 0, start, np.zeros(len(start)))
    gs = GroundStation(scenario.ground_station, "paper")
    assert gs.method.search_pattern == "spin"
    searching: list[tuple[float, np.ndarray, np.ndarray]] = []

    def record(gs, obs, command) -> None:
        if gs.phase == Phase.SEARCH and obs.mocap:
            frame = obs.mocap[-1]
            searching.append((frame.t_capture, yaw_of(frame.quaternions), frame.positions))

    fly(backend, gs, sinks=[record])
    t = np.array([s[0] for s in searching])
    yaws = np.unwrap(np.array([s[1] for s in searching]), axis=0)
    later = t >= t[0] + 2.0  # the attitude loop has caught up with the turning setpoint
    turned = np.polyfit(t[later], yaws[later, gs.leader], 1)[0]
    assert turned == pytest.approx(rate_rad_s, rel=0.05)
    # The followers keep the take-off heading's formation beside the turning leader.
    followers = np.arange(gs.n) != gs.leader
    assert np.ptp(yaws[later][:, followers], axis=0).max() < 0.05
    positions = np.array([s[2] for s in searching])[later]
    assert np.ptp(positions[:, :, :2], axis=0).max() < 0.1, "hovering on the spot"
