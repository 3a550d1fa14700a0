"""Randomized scenarios (issue 13, part 1): the `randomize:` bands, the draw from a trial's seed
and the errors of bad bands. No trial is flown here (tests/experiments/test_randomized_trial.py
flies them)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarmhive.cli import main
from swarmhive.config import ScenarioError, load_scenario, merge, parse_scenario, resolve_document
from swarmhive.config.randomize import RandomizeSpec
from swarmhive.experiments.campaign import scenario_for_speed
from swarmhive.experiments.trial import trial_classes

RANDOM = load_scenario("random")
PAPER = load_scenario("paper")
seeds = st.integers(min_value=0, max_value=2**40)


def _within(value: float, band: tuple[float, float]) -> bool:
    return band[0] <= value <= band[1]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=seeds)
def test_every_drawn_world_validates_and_lies_within_its_bands(seed):
    drawn, fragment = RANDOM.drawn(seed)
    bands = RANDOM.randomize
    assert bands is not None and bands.robot and bands.start and bands.wind
    assert bands.mocap and bands.link and bands.camera_sensor
    assert drawn.randomize is None  # concrete: flying it draws nothing more
    path = drawn.robot.path
    assert path.kind in bands.robot.kinds
    for name in ("speed_mps", "accel_mps2", "radius_m", "arc_angle_rad", "s_curve_amplitude_m",
                 "s_curve_wavelength_m", "stop_period_s", "start_delay_s"):
        assert _within(getattr(path, name), getattr(bands.robot, name)), name
    assert _within(drawn.robot.heading_rad, bands.robot.heading_rad)
    # An S-curve bends no tighter than an arc may: its crests' radius is radius_m's low end
    # or more (the amplitude capped for short wavelengths).
    crest_radius = path.s_curve_wavelength_m ** 2 / (4 * math.pi ** 2 * path.s_curve_amplitude_m)
    assert crest_radius >= bands.robot.radius_m[0] * (1 - 1e-12)
    if path.kind == "waypoints":  # a route the scenario accepts (parsed), of the drawn size
        assert _within(len(path.waypoints_m), bands.robot.leg_count)
    brake = drawn.faults.robot_brake_at_s
    assert brake is None or _within(brake, bands.robot.stop_at_s)
    low, high = drawn.start.distance_behind_m
    assert low == high and _within(low, bands.start.distance_m)
    assert _within(drawn.start.bearing_rad, bands.start.bearing_rad)
    wind = drawn.wind.mean_mps
    assert _within(math.hypot(wind[0], wind[1]), (bands.wind.mean_mps[0] - 1e-12,
                                                  bands.wind.mean_mps[1] + 1e-12))
    assert wind[2] == 0.0
    assert _within(drawn.wind.gust_intensity_mps, bands.wind.gust_intensity_mps)
    for name in ("position_noise_m", "attitude_noise_rad", "latency_s"):
        assert _within(getattr(drawn.mocap, name), getattr(bands.mocap, name)), name
    assert _within(drawn.link.command_drop_prob, bands.link.command_drop_prob)
    assert _within(drawn.link.command_latency_s, bands.link.command_latency_s)
    assert _within(drawn.vision.latency.link_mean_s, bands.link.detection_link_mean_s)
    assert _within(drawn.camera_sensor.noise_std, bands.camera_sensor.noise_std)
    assert _within(drawn.camera_sensor.defocus_sigma_px, bands.camera_sensor.defocus_sigma_px)
    # The fragment written into trial.json is the drawn world: the base plus it is the draw.
    assert parse_scenario(merge(resolve_document("random"), fragment)) == drawn


@settings(max_examples=40, deadline=None)
@given(seed=seeds)
def test_the_ground_station_half_of_a_draw_is_the_bases(seed):
    drawn, _ = RANDOM.drawn(seed)
    assert drawn.ground_station == RANDOM.ground_station
    # and the paper's, but for its name
    assert drawn.ground_station.model_dump(exclude={"name"}) == PAPER.ground_station.model_dump(
        exclude={"name"})


@settings(max_examples=40, deadline=None)
@given(seed=seeds)
def test_same_seed_same_draw(seed):
    assert RANDOM.drawn(seed) == load_scenario("random").drawn(seed)


@settings(max_examples=40, deadline=None)
@given(pair=st.lists(seeds, min_size=2, max_size=2, unique=True))
def test_different_seeds_draw_different_worlds(pair):
    first, second = (RANDOM.drawn(seed)[1] for seed in pair)
    assert first["robot"]["path"]["speed_mps"] != second["robot"]["path"]["speed_mps"]
    assert first["start"] != second["start"] and first["wind"] != second["wind"]


def test_draws_cover_every_path_kind_and_every_start_class():
    classes = [trial_classes(RANDOM.drawn(seed)[0]) for seed in range(200)]
    assert {c["path_kind"] for c in classes} == set(RANDOM.randomize.robot.kinds)
    assert {c["start"] for c in classes} == {"behind", "beside", "ahead"}
    assert any(c["stops_for_good"] for c in classes)
    assert not all(c["stops_for_good"] for c in classes)


def test_s_curves_reach_the_tightest_bend_allowed_and_no_further():
    crests = []
    for seed in range(300):
        path = RANDOM.drawn(seed)[0].robot.path
        crests.append(path.s_curve_wavelength_m ** 2 / (4 * math.pi ** 2
                                                         * path.s_curve_amplitude_m))
    low = RANDOM.randomize.robot.radius_m[0]
    assert min(crests) >= low * (1 - 1e-12)
    assert min(crests) < 1.05 * low  # the cap bounds the draw, it does not shrink it
    assert max(crests) > 5 * low


def test_a_section_left_out_is_not_drawn():
    only_wind = RANDOM.with_overrides(randomize={"wind": {"mean_mps": (1.0, 2.0)}})
    drawn, fragment = only_wind.drawn(7)
    assert set(fragment) == {"wind", "randomize"}
    assert drawn.robot == RANDOM.robot and drawn.start == RANDOM.start
    assert drawn.mocap == RANDOM.mocap and drawn.camera_sensor == RANDOM.camera_sensor
    assert 1.0 <= math.hypot(*drawn.wind.mean_mps[:2]) <= 2.0 + 1e-12


def test_a_scenario_without_randomize_is_its_own_draw():
    assert PAPER.drawn(3) == (PAPER, {})


@pytest.mark.parametrize("speed", [0.0, 1.5])
def test_a_campaign_speed_pins_the_drawn_speed(speed):
    pinned = scenario_for_speed(RANDOM, speed)
    for seed in range(20):
        drawn, _ = pinned.drawn(seed)
        assert drawn.robot.path.speed_mps == speed
    classes = trial_classes(pinned.drawn(0)[0])
    assert (classes["path"] == "stationary") == (speed == 0.0)


def test_the_default_start_is_the_papers_behind_the_robot():
    assert PAPER.start.bearing_rad == math.pi
    assert trial_classes(PAPER)["start"] == "behind"


@pytest.mark.parametrize(("change", "named"), [
    ({"robot": {"speed_mps": [1.5, 0.5]}}, "randomize.robot.speed_mps: must be at least 1.5"),
    ({"robot": {"radius_m": [0.5, 3.0]}}, "randomize.robot.radius_m: must be at least 1 m"),
    ({"robot": {"speed_mps": [0.0, 2.5]}}, "randomize.robot.speed_mps: up to 2.5 m/s"),
    ({"robot": {"kinds": []}}, "randomize.robot.kinds"),
    ({"robot": {"kinds": ["line", "line"]}}, "randomize.robot.kinds: each path kind"),
    ({"robot": {"kinds": ["teleport"]}}, "randomize.robot.kinds.0"),
    ({"robot": {"leg_count": [0, 3]}}, "randomize.robot.leg_count: must be from 1"),
    ({"robot": {"s_curve_amplitude_m": [0.5, 1.5]}},
     "randomize.robot.s_curve_amplitude_m: 0.5 m at the 4 m wavelength bends tighter than "
     "radius_m's 1 m"),
    ({"robot": {"leg_count": [2.5, 3]}}, "randomize.robot.leg_count"),
    ({"robot": {"turn_rad": [0.5, 3.1]}}, "randomize.robot.turn_rad: must be from 0 to 2.96"),
    ({"robot": {"heading_rad": [-4.0, 0.0]}}, "randomize.robot.heading_rad: must be from"),
    ({"start": {"distance_m": [0.2, 3.0]}}, "randomize.start.distance_m: must be from 1"),
    ({"start": {"bearing_rad": [0.0, 4.0]}}, "randomize.start.bearing_rad: must be from"),
    ({"wind": {"mean_mps": [0.0]}}, "randomize.wind.mean_mps"),
    ({"wind": {"gust_intensity_mps": [0.0, ".inf"]}}, "randomize.wind.gust_intensity_mps"),
    ({"mocap": {"latency_s": [0.0, 0.5]}}, "randomize.mocap.latency_s: must be from 0 to 0.25 s"),
    ({"link": {"command_drop_prob": [-0.1, 0.1]}}, "randomize.link.command_drop_prob"),
    ({"camera_sensor": {"noise_std": [3.0, 2.0]}}, "randomize.camera_sensor.noise_std"),
    ({"camera": {"fps": [10.0, 30.0]}}, "randomize.camera: unknown key"),
])
def test_bad_bands_are_one_line_errors_naming_the_field(change, named):
    document = merge(resolve_document("random"), {"randomize": change})
    with pytest.raises(ScenarioError) as err:
        parse_scenario(document)
    message = str(err.value)
    assert "\n" not in message and message.startswith(named), message


def test_the_cli_refuses_a_bad_band_with_exit_2_and_writes_nothing(tmp_path: Path, capsys):
    scenario = tmp_path / "bad.yaml"
    scenario.write_text("base: random\nrandomize:\n  robot:\n    accel_mps2: [2.0, 1.0]\n")
    out = tmp_path / "out"
    code = main(["fly", "--scenario", str(scenario), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1, err
    assert "randomize.robot.accel_mps2: must be at least 2" in err
    assert not out.exists()


def test_bands_are_fields_of_the_section_model():
    # A band of every drawn quantity is a field with its unit in its name.
    for section, fields in RandomizeSpec.model_fields.items():
        model = fields.annotation.__args__[0]  # type: ignore[union-attr]
        for name in model.model_fields:
            units = ("_mps", "_mps2", "_m", "_rad", "_s", "_prob", "_std", "_px", "_count")
            assert name == "kinds" or name.endswith(units), (section, name)
