"""Issue 7's harder conditions: the shipped scenarios load by name with pads that hold their
swarms, and a small predictive campaign beside the paper's method flies end to end."""

import json

import numpy as np
import pytest

from swarmhive.cli import main
from swarmhive.config import load_scenario, shipped_scenarios
from swarmhive.planning import pad_slots

BEYOND = ("circle", "s_curve", "stop_and_go", "wind", "fast", "swarm5", "swarm10")


def test_every_beyond_scenario_is_shipped_and_loads_by_name():
    assert set(BEYOND) <= set(shipped_scenarios())
    for name in BEYOND:
        scenario = load_scenario(name)
        assert scenario.name == name
        # Each one is a full scenario: the paper's vehicles, methods and mission.
        assert {"paper", "predictive"} <= set(scenario.methods)
        assert scenario.drones[scenario.leader_index].vehicle == "leader262"


def test_a_file_path_still_loads_and_an_unknown_name_is_one_line(tmp_path):
    path = tmp_path / "circle"  # a file named like a shipped scenario wins over it
    path.write_text(load_scenario().model_dump_json())
    assert load_scenario(path).name == "paper"
    with pytest.raises(ValueError, match="cannot read the file"):
        load_scenario("no_such_scenario")


@pytest.mark.parametrize("name, n", [("swarm5", 5), ("swarm10", 10)])
def test_big_swarm_pads_hold_every_drone_inside_the_landing_rim(name, n):
    scenario = load_scenario(name)
    assert len(scenario.drones) == n
    radii = np.array([scenario.vehicles[d.vehicle].body_radius_m for d in scenario.drones])
    pad = scenario.pad
    slots = pad_slots(n, pad.layout, pad.slot_spacing_m, pad.radius_m, radii)  # raises if not
    # Touchdown counts on the pad within radius - edge margin (sim.contact): every slot is.
    assert np.hypot(*slots.T).max() <= pad.radius_m - pad.edge_margin_m
    # The tag stands at the front edge, ahead of every slot's drone.
    assert scenario.tag.position_m[0] > (slots[:, 0] + radii.max()).max()


def test_fast_scenario_raises_the_drones_limits_and_the_paper_profile_keeps_its_own():
    fast, paper = load_scenario("fast"), load_scenario()
    assert fast.planner.max_velocity_mps >= 1.5 * 4.2  # can close on a 4.2 m/s robot
    assert paper.planner.max_velocity_mps == 2.0
    for vehicle in fast.vehicles:
        assert fast.controller_for(vehicle).max_velocity_mps > fast.planner.max_velocity_mps


def test_wind_scenario_blows_three_metres_per_second_with_gusts():
    wind = load_scenario("wind").wind
    assert np.linalg.norm(wind.mean_mps) == pytest.approx(3.0, abs=0.01)
    assert wind.gust_intensity_mps > 0


@pytest.mark.slow
def test_small_predictive_campaign_beside_the_paper_method_end_to_end(tmp_path, validate):
    out = tmp_path / "line"
    code = main(["campaign", "--scenario", "paper", "--speeds", "1.5", "--methods",
                 "paper,predictive", "--trials", "2", "--workers", "2", "--quiet",
                 "--out", str(out)])
    assert code == 0
    results = json.loads((out / "results.json").read_text())
    validate(results, "results")
    trials = results["trials"]
    # The methods flew the same seeds (the campaign's contract for a side-by-side table).
    seeds = {m: sorted(t["seed"] for t in trials if t["method"] == m)
             for m in ("paper", "predictive")}
    assert seeds["paper"] == seeds["predictive"] and len(seeds["paper"]) == 2
    predictive = [t for t in trials if t["method"] == "predictive"]
    assert all(t["outcome"] == "landed" for t in predictive)
    # Every drone within the paper's 15 cm safe-landing radius of its slot.
    assert max(d["landing_error_m"] for t in predictive for d in t["drones"]) < 0.15
    assert "Method `predictive`" in (out / "table.md").read_text()
