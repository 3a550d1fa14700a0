"""`swarmhive fly` end to end, as a user runs it: vision in the loop, every output checked."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from swarmhive.cli import main


def fly(tmp_path: Path, *args: str) -> tuple[int, dict | None]:
    out = tmp_path / "out"
    code = main(["fly", "--out", str(out), "--quiet", *args])
    trial = out / "trial.json"
    return code, json.loads(trial.read_text()) if trial.exists() else None


@pytest.mark.slow
@pytest.mark.parametrize("speed", ["0", "1.5"])
def test_paper_scenario_lands_every_drone_within_15_cm(tmp_path, validate, speed):
    code, record = fly(tmp_path, "--speed", speed, "--seed", "3")
    assert code == 0
    validate(record, "trial")
    assert record["outcome"] == "landed"
    assert record["collisions"] == 0
    for drone in record["drones"]:
        assert drone["landed"] and drone["landing_error_m"] < 0.15
    out = tmp_path / "out"
    assert (out / "trajectory.png").stat().st_size > 20_000
    assert not list(out.glob(".*partial*"))


@pytest.mark.slow
def test_same_seed_gives_the_same_trial(tmp_path):
    _, first = fly(tmp_path / "a", "--speed", "1.0", "--seed", "11")
    _, second = fly(tmp_path / "b", "--speed", "1.0", "--seed", "11")
    first.pop("wall_time_s")
    second.pop("wall_time_s")
    assert first == second


@pytest.mark.slow
def test_flight_log_reads_back_with_every_topic(tmp_path):
    code, record = fly(tmp_path, "--speed", "0.5", "--seed", "2")
    assert code == 0
    counts: dict[str, int] = {}
    with open(tmp_path / "out" / "flight.mcap", "rb") as stream:
        for _schema, channel, _message in make_reader(stream).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    ticks = round(record["sim_time_s"] * 50) - 50  # 50 Hz control, without the settle second
    for topic in ("/tf", "/setpoints", "/apf/goals", "/platform/truth"):
        assert counts[topic] >= 0.9 * ticks, topic
    assert counts["/vision/detections"] >= record["measurements"] * 0.9
    assert counts["/mission/phase"] == len(record["phases"])
    assert 0 < counts["/camera/image"] <= record["frames_rendered"] / 3 + 1


def test_malformed_scenario_is_one_line_exit_2_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("vehicles: {}\ndrones: []\nmision: {}\n")
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "swarmhive.cli", "fly", "--scenario", str(bad),
                             "--out", str(out)], capture_output=True, text=True)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "mision" in lines[0] and "unknown key" in lines[0]
    assert not out.exists()


@pytest.mark.parametrize("args, field", [
    (["--method", "magic"], "--method"),
    (["--speed", "-1"], "--speed"),
    (["--speed", "fast"], "--speed"),
    (["--backend", "ros"], "--backend"),
])
def test_bad_arguments_exit_2_naming_the_option(tmp_path, capsys, args, field):
    out = tmp_path / "out"
    assert main(["fly", "--out", str(out), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and field in err
    assert not out.exists()


def test_packaged_schemas_are_valid_json_schemas_that_a_record_must_meet():
    """The contracts shipped in swarmhive/schemas are schemas, and they reject a record that
    lacks a required key (every file the CLI writes is validated against them elsewhere)."""
    from importlib import resources

    import jsonschema

    trial = json.loads(resources.files("swarmhive.schemas").joinpath("trial.schema.json")
                       .read_text())
    results = json.loads(resources.files("swarmhive.schemas").joinpath("results.schema.json")
                         .read_text())
    for schema in (trial, results):
        jsonschema.validators.validator_for(schema).check_schema(schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"scenario": "paper", "method": "paper"}, trial)
