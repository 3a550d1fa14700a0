"""`swarmhive replay` end to end: a flown log replays identically, --set diverges, bad logs: 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from tests.logs.log_edit import SHORT_FLIGHT, edit_scenario, rewrite_log

from swarmhive.cli import main
from swarmhive.logs.flight_log import CONFIG_TOPIC, OBSERVATIONS_TOPIC


@pytest.fixture(scope="module")
def flight(tmp_path_factory) -> Path:
    """One short flight flown through the CLI, as a user does."""
    out = tmp_path_factory.mktemp("fly")
    code = main(["fly", "--out", str(out), "--quiet", "--speed", str(SHORT_FLIGHT["speed_mps"]),
                 "--seed", str(SHORT_FLIGHT["seed"])])
    assert code == 0
    return out


def test_replay_of_a_flown_log_is_identical(flight, tmp_path, capsys) -> None:
    out = tmp_path / "replay"
    assert main(["replay", str(flight / "flight.mcap"), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert ": identical" in printed and "phases: identical" in printed
    report = json.loads((out / "replay.json").read_text())
    trial = json.loads((flight / "trial.json").read_text())
    assert report["identical"] and report["first_divergence"] is None
    assert report["max_position_diff_m"] == 0.0 and report["max_velocity_diff_mps"] == 0.0
    assert [p["phase"] for p in report["phases_replayed"]] == [p["phase"]
                                                              for p in trial["phases"]]
    # One tick per 20 ms control period until the mission ended (the settle second is not).
    assert report["ticks"] == round(report["t_last"] / 0.02)
    assert sorted(p.name for p in out.iterdir()) == ["replay.json"]


def test_set_planner_gain_shows_where_commands_diverge(flight, tmp_path, capsys) -> None:
    out = tmp_path / "replay"
    code = main(["replay", str(flight / "flight.mcap"), "--out", str(out), "--quiet",
                 "--set", "planner.xi=1.5"])
    assert code == 0 and capsys.readouterr().out == ""
    report = json.loads((out / "replay.json").read_text())
    assert report["overrides"] == ["planner.xi=1.5"]
    assert not report["identical"]
    assert report["first_divergence"]["what"] == "setpoints"
    assert report["max_position_diff_m"] > 0.01  # m


def _text_file(flight: Path, path: Path) -> None:
    path.write_text("this is not a flight log\n")


def _truncated(flight: Path, path: Path) -> None:
    data = (flight / "flight.mcap").read_bytes()
    path.write_bytes(data[:len(data) // 2])


def _no_observations(flight: Path, path: Path) -> None:
    rewrite_log(flight / "flight.mcap", path, lambda topic, doc: None, {OBSERVATIONS_TOPIC})


def _scenario_change(change):
    def write(flight: Path, path: Path) -> None:
        rewrite_log(flight / "flight.mcap", path,
                    lambda topic, doc: edit_scenario(doc, change), {CONFIG_TOPIC})
    return write


def _drop_follower(scenario: dict) -> None:
    scenario["drones"] = scenario["drones"][:2]
    scenario["pad"]["layout"] = "line"  # delta is for three: keep the scenario itself valid


def _two_drones_named_so(flight: Path, path: Path) -> None:
    """A two-drone scenario whose drone list agrees with the config: the arrays must not."""
    def edit(topic, doc):
        doc = edit_scenario(doc, _drop_follower)
        return {**doc, "drone_names": doc["drone_names"][:2]}
    rewrite_log(flight / "flight.mcap", path, edit, {CONFIG_TOPIC})


def _set_xi(scenario: dict) -> None:
    scenario["planner"]["xi"] = -1.0


BAD_LOGS = {
    "text file": (_text_file, "not an MCAP file"),
    "truncated": (_truncated, "truncated"),
    "no observations": (_no_observations, f"{OBSERVATIONS_TOPIC}: missing"),
    "wrong drone count": (_scenario_change(_drop_follower), "drone_names"),
    "arrays for other drones": (_two_drones_named_so, "expected 2"),
    "invalid scenario field": (_scenario_change(_set_xi),
                               "scenario_yaml: planner.xi: Input should be greater than 0"),
}


@pytest.mark.parametrize("case", list(BAD_LOGS))
def test_bad_log_exits_2_with_one_line_and_writes_nothing(flight, tmp_path, capsys,
                                                          case: str) -> None:
    make, expected = BAD_LOGS[case]
    log = tmp_path / "bad.mcap"
    make(flight, log)
    out = tmp_path / "replay"
    assert main(["replay", str(log), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("swarmhive: error: "), captured.err
    assert expected in lines[0]
    assert "Traceback" not in captured.err + captured.out
    assert not out.exists()


def test_bad_set_value_exits_2_and_writes_nothing(flight, tmp_path, capsys) -> None:
    out = tmp_path / "replay"
    assert main(["replay", str(flight / "flight.mcap"), "--out", str(out),
                 "--set", "planner.xi=-1"]) == 2
    assert "planner.xi" in capsys.readouterr().err
    assert not out.exists()
