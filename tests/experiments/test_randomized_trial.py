"""Randomized trials flown (issue 13, part 1): a drawn trial re-flown alone from the world it
wrote is the same trial, and a campaign's workers draw what the trial's seed says. The trials
are cut short (mission.time_limit_s) to keep the suite fast: the draw and the flight are whole.
"""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from swarmhive.cli import main
from swarmhive.config import load_scenario
from swarmhive.experiments.campaign import TrialJob, run_campaign, run_job, scenario_for_speed

SHORT = "base: random\nname: random_short\nmission:\n  time_limit_s: 6.0\n"


def _fly(capsys, scenario: Path, seed: int, out: Path) -> dict:
    code = main(["fly", "--scenario", str(scenario), "--seed", str(seed), "--out", str(out),
                 "--quiet", "--method", "predictive"])
    assert code == 0, capsys.readouterr().err
    return json.loads((out / "trial.json").read_text())


def test_a_drawn_trial_reflown_from_its_written_world_is_the_same_trial(tmp_path, capsys,
                                                                        validate):
    base = tmp_path / "random_short.yaml"
    base.write_text(SHORT)
    first = _fly(capsys, base, 21, tmp_path / "first")
    validate(first, "trial")
    assert first["sim_time_s"] > 1.0 and first["frames_rendered"] > 0
    drawn = first["drawn"]
    assert drawn["randomize"] is None and {"robot", "start", "wind"} <= set(drawn)
    concrete = tmp_path / "drawn.yaml"
    concrete.write_text(f"base: {base.name}\n" + yaml.safe_dump(drawn))
    assert load_scenario(concrete).randomize is None
    again = _fly(capsys, concrete, 21, tmp_path / "again")
    validate(again, "trial")
    assert "drawn" not in again  # a concrete world: nothing drawn
    for record in (first, again):
        record.pop("wall_time_s")
        record.pop("drawn", None)
    assert again == first
    # Another seed on the same randomized file flies another world.
    other = _fly(capsys, base, 22, tmp_path / "other")
    assert other["drawn"] != drawn


def test_campaign_workers_draw_the_world_of_each_trials_seed(tmp_path, validate):
    base = tmp_path / "random_short.yaml"
    base.write_text(SHORT)
    scenario = load_scenario(base)
    document = run_campaign(scenario, ["paper"], [1.0], 2, 5, tmp_path / "campaign", workers=2,
                            trajectories=False)
    validate({k: v for k, v in document.items() if not k.startswith("_")}, "results")
    assert len(document["trials"]) == 2
    for record in document["trials"]:
        assert record["outcome"] != "error", record.get("error")
        expected = scenario_for_speed(scenario, 1.0).drawn(record["seed"])[1]
        assert json.loads(json.dumps(expected)) == record["drawn"]
        assert record["drawn"]["robot"]["path"]["speed_mps"] == 1.0  # pinned by the speed
        assert record["platform_speed_mps"] == 1.0
        assert record["classes"]["path"] != "stationary"


def test_a_randomized_trial_that_raises_still_records_its_draw():
    # An unknown method raises when the ground station is built, before anything flies.
    scenario = load_scenario("random")
    record = run_job(scenario.model_dump(mode="json"), TrialJob("no_such_method", 0.5, 0, 17))
    assert record["outcome"] == "error"
    expected = scenario_for_speed(scenario, 0.5).drawn(17)[1]
    assert record["drawn"] == json.loads(json.dumps(expected))
    assert record["classes"]["path_kind"] == expected["robot"]["path"]["kind"]
