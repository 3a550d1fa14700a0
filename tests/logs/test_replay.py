"""A logged flight replays through a fresh ground station bit for bit; bad logs are LogErrors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarmhive.config import load_scenario, parse_scenario, shipped_scenarios
from swarmhive.experiments.trial import start_positions
from swarmhive.logs import FlightLog
from swarmhive.logs.flight_log import OBSERVATIONS_TOPIC, scenario_yaml
from swarmhive.logs.log_reader import LogError, read_flight_log
from swarmhive.logs.recorder import GroundStationRecorder
from swarmhive.logs.replay import replay_flight
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.interface import MocapFrame, Observations, TagDetection
from swarmhive.sim.backend import SimBackend
from tests.logs.log_edit import fly_short_flight

PAPER = load_scenario(None)
NAMES = [d.name for d in PAPER.drones]


@pytest.fixture(scope="module")
def flight_log(tmp_path_factory) -> Path:
    return fly_short_flight(tmp_path_factory.mktemp("flight"))


@pytest.fixture(scope="module")
def logged(flight_log):
    return read_flight_log(flight_log)


def test_simulated_flight_replays_with_zero_difference(logged) -> None:
    result = replay_flight(logged)
    assert result.ticks == len(logged.observations) > 100
    # Same observations, same scenario: the same float operations, so exactly 0, not round-off.
    assert result.max_position_diff_m == 0.0
    assert result.max_velocity_diff_mps == 0.0
    assert result.max_acceleration_diff_mps2 == 0.0
    assert result.max_yaw_diff_rad == 0.0
    assert result.mode_mismatches == 0
    assert result.first_divergence is None
    assert result.phases_identical
    assert [p.phase for p in result.phases_replayed][-1] == "landed"


def test_a_stiffer_attraction_gain_diverges_after_take_off(logged) -> None:
    stiffer = logged.scenario.with_overrides(**{"planner.xi": 3 * logged.scenario.planner.xi})
    result = replay_flight(logged, stiffer)
    assert result.first_divergence is not None
    assert result.first_divergence.what == "setpoints"
    assert result.first_divergence.t <= logged.phases[0].t  # already during take-off
    assert result.max_position_diff_m > 0.01  # m: a planner change worth seeing


def test_recorder_log_of_any_backend_loop_replays_identically(tmp_path: Path) -> None:
    """The hardware path's logging (a loop over any Backend with GroundStationRecorder as its
    tick sink), here on the simulator for 3 s: take-off, search, tag found."""
    positions, yaws = start_positions(PAPER, np.random.default_rng(1))
    backend = SimBackend(PAPER, 1, positions, yaws)
    gs = GroundStation(PAPER.ground_station, "paper")
    with FlightLog(tmp_path / "loop.mcap", NAMES) as log:
        recorder = GroundStationRecorder(log, PAPER, "paper")
        for k in range(1, 151):  # 50 Hz
            obs = backend.advance(k * 0.02)
            command = gs.tick(obs)
            backend.send(command)
            recorder(gs, obs, command)
    backend.close()
    logged = read_flight_log(tmp_path / "loop.mcap")
    result = replay_flight(logged)
    assert result.ticks == 150 and result.identical and result.max_position_diff_m == 0.0
    assert [p.phase for p in logged.phases] == [p.phase for p in gs.log.phases]
    assert len(logged.phases) >= 1  # airborne at least


@pytest.mark.parametrize("name", shipped_scenarios())
def test_logged_scenario_text_reads_back_equal(name: str) -> None:
    scenario = load_scenario(name)
    assert parse_scenario(yaml.safe_load(scenario_yaml(scenario))) == scenario


def _obs(t: float, positions=None, valid=None, link_ok=None, detections=()) -> Observations:
    positions = np.array([[0.0, 0.0, 0.1], [0.0, 0.3, 0.1], [0.0, -0.3, 0.1]]) + t \
        if positions is None else positions
    n = len(positions)
    frame = MocapFrame(t - 0.01, positions, np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
                       np.ones(n, bool) if valid is None else valid)
    return Observations(t, [frame], list(detections), link_ok)


def _write(path: Path, ticks: list[Observations]) -> Path:
    """A log of the paper scenario with these observations and idle setpoints."""
    with FlightLog(path, NAMES) as log:
        log.log_mission_config(ticks[0].t, PAPER, "paper")
        for obs in ticks:
            log.log_observations(obs)
            log.log_setpoints(obs.t, np.zeros(3, int), np.zeros((3, 3)), np.zeros((3, 3)),
                              np.zeros((3, 3)), np.zeros(3))
    return path


def test_observations_read_back_exactly(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    stale = rng.normal(size=(3, 3))
    stale[1] = np.nan  # hardware: a drone never seen yet has no pose, and is not valid
    detection = TagDetection(0.013, 0.019, 0, rng.normal(size=3), np.eye(3) * 0.1 + 0.3,
                             rng.uniform(0, 640, (4, 2)), predicted=True, decision_margin=41.5)
    written = [_obs(0.02, rng.normal(size=(3, 3)), link_ok=np.array([True, False, True]),
                    detections=[detection]),
               _obs(0.04, stale, valid=np.array([True, False, True]))]
    read = read_flight_log(_write(tmp_path / "a.mcap", written)).observations
    for a, b in zip(written, read, strict=True):
        assert a.t == b.t and len(a.mocap) == len(b.mocap) == 1
        np.testing.assert_array_equal(a.mocap[0].positions, b.mocap[0].positions)  # NaN == NaN
        np.testing.assert_array_equal(a.mocap[0].valid, b.mocap[0].valid)
        assert a.mocap[0].t_capture == b.mocap[0].t_capture
        assert (a.link_ok is None) == (b.link_ok is None)
    assert read[0].link_ok.tolist() == [True, False, True]
    got = read[0].detections[0]
    for field in ("position_m", "rotation", "corners_px"):
        np.testing.assert_array_equal(getattr(got, field), getattr(detection, field))
    assert (got.t_capture, got.t_arrival, got.predicted, got.decision_margin) == (
        0.013, 0.019, True, 41.5)


@pytest.mark.parametrize(("ticks", "message"), [
    ([_obs(0.02, np.full((3, 3), np.nan))], "mocap[0].positions: non-finite value"),
    ([_obs(0.04), _obs(0.02)], "[1].t: time goes backwards"),
    ([_obs(0.02, np.zeros((2, 3)))], "mocap[0].valid: 2 entries, expected 3"),
    ([_obs(0.02, np.zeros((3, 2)))], "mocap[0].positions: shape (3, 2), expected (3, 3)"),
    ([_obs(0.02, link_ok=np.ones(4, bool))], "link_ok: 4 entries, expected 3"),
    ([_obs(0.02, detections=[TagDetection(0.013, 0.061, 0, np.ones(3), np.eye(3),
                                          np.zeros((4, 2)))])],
     "detections[0]: times out of order"),  # arrived after the tick that got it
])
def test_bad_observations_name_the_field(tmp_path: Path, ticks, message: str) -> None:
    with pytest.raises(LogError) as caught:
        read_flight_log(_write(tmp_path / "bad.mcap", ticks))
    assert message in str(caught.value) and OBSERVATIONS_TOPIC in str(caught.value)
    assert "\n" not in str(caught.value)


@pytest.fixture(scope="module")
def log_bytes(flight_log) -> bytes:
    return flight_log.read_bytes()


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_random_bytes_and_truncations_are_one_line_log_errors(tmp_path_factory, log_bytes,
                                                              data) -> None:
    kind = data.draw(st.sampled_from(["random", "truncated", "prefixed"]))
    if kind == "random":
        content = data.draw(st.binary(max_size=2000))
    elif kind == "truncated":
        content = log_bytes[:data.draw(st.integers(0, len(log_bytes) - 1))]
    else:  # a real start, then noise ending in the end magic: must not parse as a log
        cut = data.draw(st.integers(8, 4000))
        content = log_bytes[:cut] + data.draw(st.binary(max_size=200)) + log_bytes[-8:]
    path = tmp_path_factory.mktemp("fuzz") / "log.mcap"
    path.write_bytes(content)
    with pytest.raises(LogError) as caught:
        read_flight_log(path)
    assert "\n" not in str(caught.value)


def test_flight_log_file_writes_nothing_until_a_tick_and_keeps_the_log_of_a_failed_flight(
        tmp_path: Path) -> None:
    """The hardware `fly`'s log: no file for a flight that never ticks (a bad swarm file), and a
    replayable flight.mcap, put in place, for one that raised after some ticks."""
    from swarmhive.logs.recorder import FlightLogFile

    never = FlightLogFile(tmp_path / "never", PAPER, "paper")
    assert never.finish() is None and not (tmp_path / "never").exists()
    positions, yaws = start_positions(PAPER, np.random.default_rng(2))
    backend = SimBackend(PAPER, 2, positions, yaws)
    gs = GroundStation(PAPER.ground_station, "paper")
    sink = FlightLogFile(tmp_path / "run", PAPER, "paper")
    with pytest.raises(RuntimeError):
        try:
            for k in range(1, 51):
                obs = backend.advance(k * 0.02)
                command = gs.tick(obs)
                backend.send(command)
                sink(gs, obs, command)
            raise RuntimeError("link lost in the lab")
        finally:
            sink.finish()
            backend.close()
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == ["flight.mcap"]
    result = replay_flight(read_flight_log(tmp_path / "run" / "flight.mcap"))
    assert result.ticks == 50 and result.identical
