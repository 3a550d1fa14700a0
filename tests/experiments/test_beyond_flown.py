"""The `fast` and `swarm10` scenarios flown, not only loaded: the predictive method lands every
drone within the paper's 15 cm, with no collision, on the robot at 4.2 m/s and with ten drones
(README, "Beyond the paper"; the rates over 20 seeds are in docs/results.md)."""

from __future__ import annotations

import pytest

from swarmhive.config import load_scenario
from swarmhive.experiments.campaign import scenario_for_speed
from swarmhive.experiments.metrics import trial_succeeded
from swarmhive.experiments.trial import run_trial


@pytest.mark.slow
@pytest.mark.parametrize("name, speed, n_drones", [("fast", 4.2, 3), ("swarm10", 1.0, 10)])
def test_the_predictive_method_lands_the_beyond_scenario(name, speed, n_drones):
    record = run_trial(scenario_for_speed(load_scenario(name), speed), "predictive", 0)
    assert len(record["drones"]) == n_drones
    assert record["platform_speed_mps"] == speed
    assert record["outcome"] == "landed" and record["collisions"] == 0
    assert all(d["landing_error_m"] < 0.15 for d in record["drones"])
    assert trial_succeeded(record)
