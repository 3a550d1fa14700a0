"""Scenario files: the embedded default, and errors that name the field."""

import pytest

from swarmhive.config import ScenarioError, default_scenario_text, load_scenario, parse_scenario


def _paper_document():
    import yaml

    return yaml.safe_load(default_scenario_text())


def test_embedded_paper_scenario_matches_the_paper():
    scenario = load_scenario()
    masses = {d.role: scenario.vehicles[d.vehicle].mass_kg for d in scenario.drones}
    assert masses == {"leader": 0.262, "follower": 0.032}
    assert len(scenario.drones) == 3
    assert scenario.pad.height_m == pytest.approx(0.70)
    assert scenario.tag.size_m == pytest.approx(0.166)
    assert (scenario.camera.width_px, scenario.camera.height_px) == (640, 480)


def test_unknown_key_is_named():
    document = _paper_document()
    document["mission"] = {"landing_treshold_m": 0.1}
    with pytest.raises(ScenarioError, match=r"^mission\.landing_treshold_m: unknown key"):
        parse_scenario(document)


def test_negative_mass_is_named():
    document = _paper_document()
    document["vehicles"]["crazyflie21"]["mass_kg"] = -0.03
    with pytest.raises(ScenarioError, match=r"vehicles\.crazyflie21\.mass_kg"):
        parse_scenario(document)


def test_a_vehicle_that_cannot_hover_is_rejected():
    document = _paper_document()
    document["vehicles"]["crazyflie21"]["mass_kg"] = 0.2
    with pytest.raises(ScenarioError, match="cannot lift"):
        parse_scenario(document)


def test_exactly_one_leader():
    document = _paper_document()
    document["drones"][1]["role"] = "leader"
    with pytest.raises(ScenarioError, match="exactly one drone"):
        parse_scenario(document)


def test_broken_yaml_names_the_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("name: x\nvehicles: [unclosed\n")
    with pytest.raises(ScenarioError, match=r"bad\.yaml: not valid YAML at line"):
        load_scenario(path)


def test_errors_are_one_line():
    document = _paper_document()
    document["camera"] = {"fps": "fast"}
    with pytest.raises(ScenarioError) as err:
        parse_scenario(document)
    assert "\n" not in str(err.value) and str(err.value).startswith("camera.fps")


def test_overrides_are_validated():
    scenario = load_scenario()
    assert scenario.with_overrides(**{"robot.path.speed_mps": 1.5}).robot.path.speed_mps == 1.5
    with pytest.raises(ScenarioError, match="robot.path.speed_mps"):
        scenario.with_overrides(**{"robot.path.speed_mps": -1.0})
