"""The drones' measured velocities (the settle check before a descent, the braking cap) are
differences of motion-capture poses: they must read the true speed whatever the motion
capture's latency, which a lab's system has (2-30 ms) and the ground station does not set."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from swarmhive.config import load_scenario
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.interface import MocapFrame, Observations
from swarmhive.mission.phases import Phase
from tests.mission.kinematic_world import KinematicWorld, start_line


def _gs_fed_a_steady_flight(latency_s: float, velocity: np.ndarray, until_s: float = 1.0):
    gs = GroundStation(load_scenario("paper").ground_station, "predictive")
    n, quats = gs.n, np.tile([0.0, 0.0, 0.0, 1.0], (gs.n, 1))
    start = np.column_stack([np.zeros(n), np.arange(n, dtype=float), np.ones(n)])
    captured = np.arange(0.0, until_s, 0.01)  # 100 Hz
    dt = 1.0 / gs.config.mission.control_rate_hz
    t, sent = 0.0, 0
    while t < until_s:
        t += dt
        due = captured[sent:][captured[sent:] + latency_s <= t]
        frames = [MocapFrame(float(c), start + c * velocity, quats, np.ones(n, dtype=bool))
                  for c in due]
        sent += len(due)
        gs.tick(Observations(t, frames, [], np.ones(n, dtype=bool)))
    return gs, t


@pytest.mark.parametrize("latency_s", [0.0, 0.005, 0.012, 0.023, 0.03])
def test_measured_velocities_are_unbiased_whatever_the_motion_capture_latency(latency_s):
    velocity = np.array([1.0, -0.5, 0.2])
    gs, t = _gs_fed_a_steady_flight(latency_s, velocity)
    measured = gs._measured_velocities(t)
    assert measured is not None
    np.testing.assert_allclose(measured, np.tile(velocity, (gs.n, 1)), atol=1e-9)


def test_velocities_are_unknown_while_motion_capture_is_silent():
    gs, t = _gs_fed_a_steady_flight(0.005, np.array([1.0, 0.0, 0.0]))
    gs.tick(Observations(t + 0.1, [], [], np.ones(gs.n, dtype=bool)))  # 100 ms of nothing
    assert gs._measured_velocities(t + 0.1) is None


def test_predictive_descends_on_a_moving_robot_with_30_ms_motion_capture_latency():
    """The settle check compares each drone's measured velocity with its slot's: read through a
    latency-biased velocity (1 m/s seen as 0.5 m/s at 23 ms) the swarm never settles, tracks
    until the time limit and aborts."""
    scenario = load_scenario("paper")
    world = KinematicWorld(scenario, start_line(scenario), robot_speed_mps=1.0,
                           mocap_latency_s=0.03)
    gs = GroundStation(scenario.ground_station, "predictive")
    dt = 1.0 / gs.config.mission.control_rate_hz
    t = 0.0
    while not gs.finished and t < 40.0:
        t += dt
        world.send(gs.tick(world.advance(t)))
    assert gs.phase == Phase.LANDED, [(p.phase, p.reason) for p in gs.log.phases][-3:]
    assert t < 20.0


def test_the_braking_cap_reads_the_tilts_motion_capture_sees_for_the_methods_that_ask():
    lean = Rotation.from_euler("ZYX", [0.0, 0.25, 0.0]).as_quat()  # leaning toward +x
    readings = {}
    for method in ("paper", "predictive", "imm"):
        gs = GroundStation(load_scenario("paper").ground_station, method)
        n = gs.n
        quats = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        quats[1] = lean
        start = np.column_stack([np.zeros(n), np.arange(n, dtype=float), np.ones(n)])
        for k in range(1, 30):  # drifting at 0.3 m/s: motion capture that is not frozen
            t = 0.01 * k
            frame = MocapFrame(t, start + [0.0, 0.3 * t, 0.0], quats, np.ones(n, dtype=bool))
            gs.tick(Observations(t, [frame], [], np.ones(n, dtype=bool)))
        readings[method] = gs._thrust_accelerations(t, gs._measured_velocities(t))
    assert readings["paper"] is None  # the paper's cap: velocities alone
    for method in ("predictive", "imm"):
        expected = np.zeros((3, 3))
        expected[1, 0] = 9.81 * np.tan(0.25)
        np.testing.assert_allclose(readings[method], expected, atol=1e-9)
