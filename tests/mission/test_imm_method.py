"""The `imm` method: the IMM estimator chosen by its name, its descent gated on the predicted
uncertainty at touchdown, and a flown trial on the paper scenario that lands."""

from __future__ import annotations

import pytest

from swarmhive.config import load_scenario
from swarmhive.estimation import ImmPlatformEstimator
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.phases import Phase
from tests.mission.kinematic_world import KinematicWorld, start_line


def _fly(scenario, method, speed_mps=1.0, max_t=40.0):
    world = KinematicWorld(scenario, start_line(scenario, distance_m=3.0),
                           robot_speed_mps=speed_mps)
    gs = GroundStation(scenario.ground_station, method)
    dt = 1.0 / scenario.mission.control_rate_hz
    t = 0.0
    while not gs.finished and t < max_t:
        t += dt
        world.send(gs.tick(world.advance(t)))
    return gs


def test_the_imm_method_flies_the_imm_estimator_and_lands_on_a_moving_pad():
    gs = _fly(load_scenario(), "imm")
    assert isinstance(gs.estimator, ImmPlatformEstimator)
    assert gs.phase == Phase.LANDED


def test_the_descent_waits_while_the_uncertainty_at_touchdown_exceeds_the_bound():
    # A bound the estimate meets now but not predicted over the rest of the descent: judged at
    # touchdown the swarm never descends; judged now (the predictive method's gate) it does.
    scenario = load_scenario()
    bound_m = 0.03
    method = scenario.methods["imm"].model_copy(update={"confidence_std_m": bound_m})
    at_touchdown = scenario.model_copy(update={"methods": {**scenario.methods, "t": method}})
    gs = _fly(at_touchdown, "t", max_t=20.0)
    assert Phase.DESCEND not in [p.phase for p in gs.log.phases]
    estimate = gs.estimator.estimate(gs._last_t)
    assert estimate.horizontal_std_m < bound_m < gs.estimator.estimate(
        gs._last_t + 0.3).horizontal_std_m
    now = method.model_copy(update={"confidence_at_touchdown": False})
    judged_now = scenario.model_copy(update={"methods": {**scenario.methods, "t": now}})
    assert Phase.DESCEND in [p.phase for p in _fly(judged_now, "t", max_t=20.0).log.phases]


@pytest.mark.slow
def test_a_flown_trial_with_the_imm_method_on_the_paper_scenario_lands():
    from swarmhive.experiments.trial import run_trial

    scenario = load_scenario()
    scenario = scenario.model_copy(update={"robot": scenario.robot.model_copy(update={
        "path": scenario.robot.path.model_copy(update={"speed_mps": 1.5})})})
    record = run_trial(scenario, "imm", seed=0)
    assert record["outcome"] == "landed"
    assert all(d["landed"] and d["landing_error_m"] < 0.15 for d in record["drones"])
