"""Issue 15, part 1: one validation edge for every input. Each bad input below is refused
before anything flies: exit code 2, one line on stderr naming the field or option, no
traceback, and no output folder made. No trial is flown here."""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path

import pytest

from swarmhive.cli import main
from swarmhive.config import ScenarioError, load_scenario, shipped_scenarios
from swarmhive.config.loading import MAX_FILE_BYTES, MAX_NESTING


def run(capsys, *argv: str) -> tuple[int, str]:
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.err


def assert_refused(code: int, err: str, *names: str) -> str:
    assert code == 2, err
    lines = err.splitlines()
    assert len(lines) == 1, err
    line = lines[0]
    assert line.startswith("swarmhive: error: "), line
    assert "Traceback" not in err and "internal error" not in line, line
    for name in names:
        assert name in line, (name, line)
    return line


def fly_refused(tmp_path: Path, capsys, *args: str) -> str:
    out = tmp_path / "out"
    code, err = run(capsys, "fly", "--out", str(out), "--quiet", *args)
    line = assert_refused(code, err)
    assert not out.exists(), "fly made its --out folder for bad input"
    return line


def campaign_refused(tmp_path: Path, capsys, *args: str) -> str:
    out = tmp_path / "campaign"
    code, err = run(capsys, "campaign", "--out", str(out), "--quiet", "--trials", "1",
                    "--workers", "1", *args)
    line = assert_refused(code, err)
    assert not out.exists(), "campaign made its --out folder for bad input"
    return line


def load_refused(path: Path) -> str:
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    message = str(err.value)
    assert message and "\n" not in message
    return message


# --- 1. numbers are finite, everywhere --------------------------------------------------------

@pytest.mark.parametrize("assignment, field", [
    ("planner.xi=.inf", "planner.xi"),
    ("planner.xi=.nan", "planner.xi"),
    ("planner.eta=-.inf", "planner.eta"),
    ("sim.ground_effect_max=.inf", "sim.ground_effect_max"),  # a plain Annotated float
    ("faults.tag_occlusion_start_s=.inf", "faults.tag_occlusion_start_s"),  # float | None
    ("faults.robot_turn_rate_rad_s=.nan", "faults.robot_turn_rate_rad_s"),  # a plain float
    ("camera.pitch_down_deg=.nan", "camera.pitch_down_deg"),
    ("vehicles.crazyflie21.inertia_kgm2=[.nan, 1.666e-5, 2.926e-5]",
     "vehicles.crazyflie21.inertia_kgm2"),  # a Vector3 component
    ("mission.safe_landing_offset_m=[-2.0, .inf, 0.0]", "mission.safe_landing_offset_m"),
    ("wind.mean_mps=[.nan, 0, 0]", "wind.mean_mps"),
    ("start.distance_behind_m=[.nan, 4.0]", "start.distance_behind_m"),
    ("pad.slots_xy=[[0, 0], [.inf, 0.3], [0, -0.3]]", "pad.slots_xy"),
])
def test_non_finite_numbers_are_refused(tmp_path, capsys, assignment, field):
    line = fly_refused(tmp_path, capsys, "--set", assignment)
    assert f"error: {field}" in line and "finite" in line


def test_non_finite_numbers_in_a_file_are_refused(tmp_path):
    path = tmp_path / "inf.yaml"
    path.write_text("base: paper\nplanner:\n  xi: .inf\n")
    assert load_refused(path) == "planner.xi: must be a finite number, got inf"
    path.write_text("base: paper\nmission:\n  safe_landing_offset_m: [-2.0, 0.0, .NaN]\n")
    assert load_refused(path) == ("mission.safe_landing_offset_m.2: must be a finite number, "
                                  "got nan")


# --- 2. strict booleans and numbers ------------------------------------------------------------

@pytest.mark.parametrize("assignment, field", [
    ("planner.xi=true", "planner.xi"),  # flew with xi 1.0
    ("planner.xi=off", "planner.xi"),  # YAML 1.1: off is false
    ("planner.xi='1.5'", "planner.xi"),  # text is not a number
    ("wind.mean_mps=[true, 0, 0]", "wind.mean_mps.0"),
    ("sim.ground_effect=1", "sim.ground_effect"),
    ("sim.ground_effect=0.0", "sim.ground_effect"),
    ("sim.ground_effect='yes'", "sim.ground_effect"),
    ("camera.width_px=true", "camera.width_px"),
    ("tag.tag_id=false", "tag.tag_id"),
])
def test_booleans_numbers_and_text_keep_their_types(tmp_path, capsys, assignment, field):
    line = fly_refused(tmp_path, capsys, "--set", assignment)
    assert f"error: {field}: expected" in line


def test_yaml_1_2_floats_are_still_numbers(tmp_path):
    """A strict float refuses text; PyYAML alone reads `2e-8` and `1e3` as text. The loader
    reads them as numbers, as before (when the float field coerced the text)."""
    path = tmp_path / "exp.yaml"
    path.write_text("base: paper\nvehicles:\n  crazyflie21:\n    thrust_coeff: 2.3e-8\n"
                    "planner:\n  escape_gain: 2e0\nhealth:\n  max_plausible_accel_mps2: 1E1\n")
    scenario = load_scenario(path)
    assert scenario.vehicles["crazyflie21"].thrust_coeff == 2.3e-8
    assert scenario.planner.escape_gain == 2.0
    assert scenario.health.max_plausible_accel_mps2 == 10.0


# --- 3. physically meaningless values ----------------------------------------------------------

@pytest.mark.parametrize("assignments, field", [
    (["vehicles.crazyflie21.inertia_kgm2=[-1.657e-5, 1.666e-5, 2.926e-5]"],
     "vehicles.crazyflie21.inertia_kgm2"),
    (["vehicles.leader262.inertia_kgm2=[2.5e-4, 0, 4.5e-4]"], "vehicles.leader262.inertia_kgm2"),
    (["vehicles.crazyflie21.drag_coeff=[-50, 0, 0]"], "vehicles.crazyflie21.drag_coeff"),
    (["vehicles.crazyflie21.rotor_speed_min_rad_s=1e9"],
     "vehicles.crazyflie21.rotor_speed_min_rad_s"),
    (["controllers={crazyflie21: {kp_pos: [-2.0, 2.0, 2.0]}}"], "controllers.crazyflie21.kp_pos"),
    (["controllers={crazyflie21: {ki_vel: [0.17, -1, 2.0]}}"], "controllers.crazyflie21.ki_vel"),
    (["camera.width_px=1", "camera.height_px=1"], "camera.width_px"),  # crashed the renderer
    (["camera.height_px=15"], "camera.height_px"),
    (["camera.hfov_deg=170"], "camera"),  # the tag is 4.6 px at 1 m: never detected
    (["tag.size_m=0.02"], "camera"),
    (["camera.fps=0.001"], "camera.fps"),
    (["camera.fps=1e6"], "camera.fps"),
    (["camera.exposure_s=1.0"], "camera.exposure_s"),
    (["camera.fps=2", "mission.tag_lost_timeout_s=0.4"], "camera.fps"),
    (["mission.control_rate_hz=1e9"], "mission.control_rate_hz"),  # ran forever
    (["mission.control_rate_hz=0.01"], "mission.control_rate_hz"),
    (["mission.control_rate_hz=200"], "mission.control_rate_hz"),  # above the sim's minimum
    (["sim.rate_hz=20"], "sim.rate_hz"),  # slower than the control rate: drones crashed
    (["sim.rate_hz=1e7"], "sim.rate_hz"),
    (["vision.quad_decimate=1000"], "vision.quad_decimate"),  # AprilTag segfaulted
    (["vision.quad_decimate=0.5"], "vision.quad_decimate"),
    (["vision.threads=10000"], "vision.threads"),  # hung
    (["mocap.rate_hz=0.01"], "mocap.rate_hz"),
    (["mission.search_spiral_start_m=2.5"], "mission.search_spiral_start_m"),  # outside it
    (["mission.search_radius_m=0"], "mission.search_radius_m"),
    (["mission.search_speed_mps=3.0"], "mission.search_speed_mps"),  # faster than the planner
    (["methods.predictive.tracking_lag_yield_floor=1.5"],
     "methods.predictive.tracking_lag_yield_floor"),
    (["methods.predictive.tracking_lag_deadband_m=0"],  # the yield's share falls over it
     "methods.predictive.tracking_lag_yield_floor"),
    (["methods.imm.tracking_lag_steady_s=-5"], "methods.imm.tracking_lag_steady_s"),
])
def test_physically_meaningless_values_are_refused(tmp_path, capsys, assignments, field):
    args = [arg for assignment in assignments for arg in ("--set", assignment)]
    line = fly_refused(tmp_path, capsys, *args)
    assert line.startswith(f"swarmhive: error: {field}:"), line


def test_scenario_check_refuses_what_flight_would_crash_on(tmp_path, capsys):
    path = tmp_path / "pinhole.yaml"
    path.write_text("base: paper\ncamera:\n  width_px: 1\n  height_px: 1\n")
    code, err = run(capsys, "scenario", "check", str(path))
    assert_refused(code, err, "camera.width_px")


def test_a_rotor_speed_past_float_powers_is_refused_not_an_internal_error(tmp_path, capsys):
    # Found by the fuzz test: the hover check squared it with ** and raised OverflowError.
    path = tmp_path / "fast_rotor.yaml"
    path.write_text("base: paper\nvehicles:\n  crazyflie21:\n    rotor_speed_max_rad_s: 1.0e+200\n")
    code, err = run(capsys, "scenario", "check", str(path))
    assert_refused(code, err, "rotor_speed_max_rad_s")
    assert "times the weight" in err


@pytest.mark.parametrize("rotor_speed, refused", [(8_000.0, False), (8_500.0, True)])
def test_thrust_to_weight_past_twenty_is_refused(tmp_path, capsys, rotor_speed, refused):
    # The Crazyflie 2.1: 4 x 2.3e-8 N/(rad/s)^2, 0.032 kg: T/W 20 at 8 261 rad/s. Rpm typed
    # as rad/s (23 900 for 2500 rad/s) is refused.
    path = tmp_path / "rotor.yaml"
    path.write_text("base: paper\nvehicles:\n  crazyflie21:\n"
                    f"    rotor_speed_max_rad_s: {rotor_speed}\n")
    code, err = run(capsys, "scenario", "check", str(path))
    if refused:
        assert_refused(code, err, "rotor_speed_max_rad_s")
    else:
        assert code == 0, err


def test_shipped_scenarios_pass_every_new_check():
    for name in shipped_scenarios():
        load_scenario(name)


# --- 4. scenario files -------------------------------------------------------------------------

def test_random_bytes_are_one_line(tmp_path, capsys):
    path = tmp_path / "noise.yaml"
    path.write_bytes(bytes(range(256)) * 8)
    assert "not a text file" in load_refused(path)
    out = tmp_path / "out"
    code, err = run(capsys, "fly", "--scenario", str(path), "--out", str(out))
    assert_refused(code, err, "noise.yaml")
    assert not out.exists()


@pytest.mark.parametrize("text", [
    "planner: " + "[" * 5000 + "]" * 5000 + "\n",
    "planner: " + "{a: " * 3000 + "1" + "}" * 3000 + "\n",
    "".join(f"{'  ' * i}k{i}:\n" for i in range(200)) + "  " * 200 + "v: 1\n",
])
def test_deep_nesting_is_one_line_not_a_recursion_error(tmp_path, capsys, text):
    path = tmp_path / "deep.yaml"
    path.write_text(text)
    assert f"nested more than {MAX_NESTING} levels deep" in load_refused(path)
    code, err = run(capsys, "scenario", "check", str(path))
    assert_refused(code, err, "deep.yaml", "nested")


def test_a_key_given_twice_is_named_with_its_lines(tmp_path):
    path = tmp_path / "twice.yaml"
    path.write_text("base: paper\nplanner:\n  xi: 1.0\n  xi: 2.0\n")
    assert load_refused(path) == f"{path}: key 'xi' given twice (lines 3 and 4)"
    path.write_text("base: paper\nplanner: {eta: 0.002, eta: 0.003}\n")
    assert "key 'eta' given twice (line 2)" in load_refused(path)


def test_aliases_are_refused_so_no_billion_laughs(tmp_path, capsys):
    levels = ['a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    levels += [f"{c}: &{c} [{', '.join(['*' + p] * 9)}]"
               for p, c in zip("abcdefgh", "bcdefghi", strict=True)]
    path = tmp_path / "laughs.yaml"
    path.write_text("\n".join(levels) + "\n")
    assert "aliases are not allowed (*a) at line 2" in load_refused(path)
    code, err = run(capsys, "fly", "--out", str(tmp_path / "out"), "--set", "planner.xi=*a")
    assert_refused(code, err, "--set", "planner.xi", "aliases")


def test_a_file_larger_than_the_bound_is_refused_unread(tmp_path):
    path = tmp_path / "huge.yaml"
    path.write_text("base: paper\n" + "# padding\n" * (MAX_FILE_BYTES // 10 + 1))
    assert "larger than a scenario file can be" in load_refused(path)


def test_a_folder_is_not_a_scenario_file(tmp_path, capsys):
    folder = tmp_path / "scenarios.yaml"
    folder.mkdir()
    assert "a folder, not a scenario file" in load_refused(folder)
    code, err = run(capsys, "fly", "--scenario", str(folder), "--out", str(tmp_path / "out"))
    assert_refused(code, err, "scenarios.yaml", "folder")
    assert not (tmp_path / "out").exists()


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no named pipes")
def test_a_pipe_is_refused_without_blocking(tmp_path):
    pipe = tmp_path / "pipe.yaml"
    os.mkfifo(pipe)
    assert stat.S_ISFIFO(os.stat(pipe).st_mode)
    assert "not a regular file" in load_refused(pipe)


def test_a_base_that_is_no_file_name_is_one_line(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text("base: '" + "a" * 5000 + "'\n")  # too long for the system to look up
    assert "cannot read the file" in load_refused(path)
    path.write_text('base: "x\\0y"\n')
    assert "not a file name" in load_refused(path)


def test_set_values_are_read_like_files(tmp_path, capsys):
    line = fly_refused(tmp_path, capsys, "--set", "planner={xi: 1.0, xi: 2.0}")
    assert "--set: the value of planner: key 'xi' given twice" in line
    line = fly_refused(tmp_path, capsys, "--set", "description=" + "[" * 100 + "]" * 100)
    assert "nested more than" in line


# --- 5. command-line options -------------------------------------------------------------------

def test_a_negative_seed_is_refused_by_fly_and_campaign(tmp_path, capsys):
    assert "--seed: must be 0 or more, got -5" in fly_refused(tmp_path, capsys, "--seed", "-5")
    assert "--seed: must be 0 or more, got -5" in campaign_refused(tmp_path, capsys,
                                                                   "--seed", "-5")


@pytest.mark.parametrize("option, text", [
    ("--speeds", "1,,2"), ("--speeds", "1,2,"), ("--speeds", ",0.5"),
    ("--methods", "paper,,predictive"),
])
def test_a_list_with_an_empty_item_is_refused(tmp_path, capsys, option, text):
    line = campaign_refused(tmp_path, capsys, option, text)
    assert f"{option}: {text!r} has an empty item" in line


def test_out_under_a_regular_file_is_refused(tmp_path, capsys):
    file = tmp_path / "notes.txt"
    file.write_text("x")
    for command in (["fly"], ["campaign", "--trials", "1"]):
        code, err = run(capsys, *command, "--out", str(file / "sub" / "out"))
        assert_refused(code, err, "--out", "notes.txt is a file, not a folder")
    assert file.read_text() == "x"


def test_out_where_no_folder_can_be_made_is_refused(tmp_path, capsys, monkeypatch):
    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkdtemp", refuse)
    for command in (["fly"], ["campaign", "--trials", "1"]):
        out = tmp_path / "out"
        code, err = run(capsys, *command, "--out", str(out))
        assert_refused(code, err, "--out: cannot make a folder in", "Permission denied")
        assert not out.exists()


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0,
                    reason="root writes into read-only folders")
def test_out_in_a_read_only_folder_is_refused(tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        code, err = run(capsys, "fly", "--out", str(locked / "out"))
        assert_refused(code, err, "--out: cannot make a folder in")
        assert not (locked / "out").exists()
    finally:
        locked.chmod(0o755)


def test_the_out_check_leaves_nothing_behind(tmp_path, capsys):
    """The folder made to try --out is removed at once (here --backend fails after it)."""
    code, err = run(capsys, "fly", "--out", str(tmp_path / "out"), "--backend", "ros")
    assert_refused(code, err, "--backend")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("value", ["-1", "1001"])
def test_camera_node_frame_every_out_of_range_is_refused(capsys, value):
    code, err = run(capsys, "camera-node", "--source", "no-such-video.avi", "--frame-every",
                    value)
    assert_refused(code, err, f"--frame-every: must be from 0 (no images) to 1000, got {value}")
