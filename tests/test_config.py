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


def test_a_method_setting_that_needs_another_is_named():
    # settle_on_course carries on the drift the settle check measures: without one, refused.
    with pytest.raises(ScenarioError,
                       match=r"^methods\.predictive\.settle_on_course: it needs settle_speed_mps"):
        load_scenario().with_overrides(**{"methods.predictive.settle_speed_mps": None})


def test_a_scenario_with_a_base_gives_only_its_changes(tmp_path):
    """`base: paper` and one changed key: the rest is the paper's, mappings merge key by key
    and a list replaces the base's list."""
    (tmp_path / "mine.yaml").write_text(
        "base: paper\nname: mine\nrobot: {path: {kind: circle}}\n"
        "drones:\n  - {name: solo, role: leader, vehicle: leader262}\n"
        "pad: {layout: line}\n")
    mine = load_scenario(tmp_path / "mine.yaml")
    paper = load_scenario()
    assert mine.name == "mine" and mine.robot.path.kind == "circle"
    assert mine.robot.path.accel_mps2 == paper.robot.path.accel_mps2  # merged, not replaced
    assert [d.name for d in mine.drones] == ["solo"]  # a list replaces
    assert mine.vehicles == paper.vehicles and mine.planner == paper.planner


def test_a_base_file_is_found_beside_the_file_that_names_it(tmp_path):
    folder = tmp_path / "lab"
    folder.mkdir()
    (folder / "ours.yaml").write_text("base: paper\nname: ours\nmission: {time_limit_s: 30}\n")
    (folder / "windy.yaml").write_text("base: ours.yaml\nname: windy\n"
                                       "wind: {mean_mps: [1.0, 0.0, 0.0]}\n")
    windy = load_scenario(folder / "windy.yaml")
    assert windy.mission.time_limit_s == 30 and windy.wind.mean_mps == (1.0, 0.0, 0.0)


def test_a_loop_of_bases_is_a_one_line_error(tmp_path):
    (tmp_path / "a.yaml").write_text("base: b.yaml\nname: a\n")
    (tmp_path / "b.yaml").write_text("base: a.yaml\nname: b\n")
    with pytest.raises(ScenarioError, match=r"^base: scenarios form a loop") as caught:
        load_scenario(tmp_path / "a.yaml")
    assert "\n" not in str(caught.value)


def test_a_missing_base_names_the_file(tmp_path):
    (tmp_path / "a.yaml").write_text("base: nowhere.yaml\nname: a\n")
    with pytest.raises(ScenarioError, match=r"nowhere\.yaml: cannot read the file"):
        load_scenario(tmp_path / "a.yaml")


def test_shipped_scenarios_are_their_differences_from_the_paper():
    """Each shipped scenario other than the paper's says `base: paper` and is much shorter."""
    import yaml

    from swarmhive.config import shipped_scenarios, shipped_text

    paper_lines = len(default_scenario_text().splitlines())
    for name in shipped_scenarios():
        if name == "paper":
            continue
        text = shipped_text(name)
        assert yaml.safe_load(text)["base"] == "paper", name
        assert len(text.splitlines()) < paper_lines / 2, name
        load_scenario(name)


def test_ground_station_config_holds_no_world():
    """The ground station's half of a scenario has none of the world's sections, and the
    world's half none of the ground station's."""
    from swarmhive.config import GroundStationConfig, WorldSpec

    scenario = load_scenario("wind")
    config = scenario.ground_station
    world_only = {"robot", "wind", "faults", "sim", "start", "mocap", "link", "firmware"}
    assert not world_only & set(GroundStationConfig.model_fields)
    assert not set(GroundStationConfig.model_fields) & set(WorldSpec.model_fields)
    assert config.platform.max_speed_mps == 1.5  # the declared prior, not the robot's speed
    assert scenario.world.wind.mean_mps == (-2.6, -1.5, 0.0)
    # Every scenario field belongs to one half (name and description aside), but for
    # `randomize`: the bands worlds are drawn from before a trial (config.randomize), in
    # neither half, so a ground station never sees them.
    halves = set(GroundStationConfig.model_fields) | set(WorldSpec.model_fields)
    assert set(type(scenario).model_fields) - halves == {"description", "randomize"}


def test_overlapping_explicit_slots_are_rejected():
    document = _paper_document()
    document["pad"] = {"slots_xy": [[0.0, 0.0], [0.0, 0.1], [0.0, -0.28]]}
    with pytest.raises(ScenarioError, match=r"^pad: slots .* apart are closer"):
        parse_scenario(document)


# --- a calibrated camera (camera.calibration) --------------------------------------------------

_CAMERA_FILE = ("width_px: 640\nheight_px: 480\nfx_px: 530.0\nfy_px: 525.5\ncx_px: 327.25\n"
                "cy_px: 236.5\ndistortion: [-0.1, 0.02, 0.0, 0.0, 0.0]\n")


def _scenario_with_camera(tmp_path, camera_yaml: str, camera_file: str = _CAMERA_FILE):
    (tmp_path / "cam.yaml").write_text(camera_file)
    path = tmp_path / "lab.yaml"
    path.write_text(f"base: paper\ncamera:\n{camera_yaml}")
    return path


def test_a_camera_file_sets_the_matrix_and_distortion(tmp_path):
    from swarmhive.vision import Camera

    scenario = load_scenario(_scenario_with_camera(tmp_path, "  calibration: cam.yaml\n"))
    camera = Camera.from_spec(scenario.camera)
    assert camera.K.tolist() == [[530.0, 0.0, 327.25], [0.0, 525.5, 236.5], [0.0, 0.0, 1.0]]
    assert camera.dist.tolist() == [-0.1, 0.02, 0.0, 0.0, 0.0]
    # the dumped scenario holds the numbers: it loads again without the file
    (tmp_path / "cam.yaml").unlink()
    assert parse_scenario(scenario.model_dump(mode="json")) == scenario


def test_without_a_camera_file_the_matrix_is_the_nominal_one():
    from swarmhive.vision import Camera

    camera = Camera.from_spec(load_scenario().camera)
    assert load_scenario().camera.calibration is None
    assert (camera.cx, camera.cy) == (319.5, 239.5)
    assert camera.fx == pytest.approx(320 / 0.6032, rel=1e-3)  # 320 / tan(31.1 deg)
    assert not camera.has_distortion


@pytest.mark.parametrize(("camera_yaml", "camera_file", "message"), [
    ("  calibration: cam.yaml\n  width_px: 1280\n  height_px: 720\n", _CAMERA_FILE,
     r"^camera\.calibration: calibrated at 640x480 px, the camera is 1280x720"),
    ("  calibration: cam.yaml\n  distortion: [0.1, 0, 0, 0, 0]\n", _CAMERA_FILE,
     r"^camera\.distortion: given beside calibration"),
    ("  calibration: missing.yaml\n", _CAMERA_FILE,
     r"^camera\.calibration: cannot read the camera file .*missing\.yaml"),
    ("  calibration: cam.yaml\n", _CAMERA_FILE.replace("fx_px: 530.0\n", ""),
     r"^camera\.calibration\.fx_px: "),
    ("  calibration: cam.yaml\n", _CAMERA_FILE.replace("530.0", "-530.0"),
     r"^camera\.calibration\.fx_px: "),
    ("  calibration: cam.yaml\n", "width_px: [640\n", r"^camera\.calibration: .*not valid YAML"),
    ("  calibration: cam.yaml\n", "- 640\n", r"^camera\.calibration: .*not a mapping"),
])
def test_a_bad_camera_file_is_one_line_naming_the_field(tmp_path, camera_yaml, camera_file,
                                                        message):
    path = _scenario_with_camera(tmp_path, camera_yaml, camera_file)
    with pytest.raises(ScenarioError, match=message) as err:
        load_scenario(path)
    assert "\n" not in str(err.value)


def test_a_camera_file_given_with_set_is_read_from_the_working_folder(tmp_path, monkeypatch):
    (tmp_path / "cam.yaml").write_text(_CAMERA_FILE)
    monkeypatch.chdir(tmp_path)
    scenario = load_scenario().with_overrides(**{"camera.calibration": "cam.yaml"})
    assert scenario.camera.calibration is not None
    assert scenario.camera.calibration.cx_px == 327.25
