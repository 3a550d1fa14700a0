"""The command line fuzzed as a user meets it: `swarmhive.cli:main` (the console script's entry)
with random option values, scenario files and campaign folders. Whatever goes in: exit code
0 or 2, one line on stderr for 2 (and nothing written), nothing on stderr for a quiet 0, and
never a traceback. Capture is at the file-descriptor level (capfd), so a C library printing
on stderr fails it too. Flights that the fuzzer makes valid are cut short (a 0.2 s mission),
so the whole file runs in well under two minutes. The input classes are tabled in
docs/faults.md (Bad input)."""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from swarmhive.cli import main
from swarmhive.config import default_scenario_text

SHORT = ["--set", "mission.time_limit_s=0.2", "--set", "mission.abort_landing_margin_s=0"]
FUZZ = settings(max_examples=20, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])

numbers = (st.integers(-10**20, 10**20) | st.floats(allow_nan=True, allow_infinity=True)
           | st.sampled_from([0, -1, 1e-300, 1e308, -0.0]))
numeric_text = st.one_of(numbers.map(str), st.sampled_from(
    ["", " ", "nan", "inf", "-inf", "1e999", "0x10", "1_000", "true", "１", "\x00", "--", "3.5"]),
    st.text(max_size=6))
yaml_values = st.one_of(numeric_text, st.sampled_from(
    [".inf", "-.inf", ".nan", "true", "null", "[1, 2]", "[.nan, 0, 0]", "{a: 1}", "~", "'1.0'",
     "&a [*a]", "[" * 200 + "]" * 200, "!!python/object:os.system ls", "0o17", "1e400"]))
set_keys = st.sampled_from(["planner.xi", "planner.eta", "pad.radius_m", "robot.path.speed_mps",
                            "camera.width_px", "sim.rate_hz", "mission.control_rate_hz",
                            "vehicles.crazyflie21.mass_kg", "faults.frame_drop_prob",
                            "pad.slots_xy", "start.distance_behind_m", "nosuch.field", "",
                            "planner", "drones"])


def _check(code: int, captured, out: Path | None) -> None:
    text = captured.err + captured.out
    assert "Traceback" not in text, text
    assert code in (0, 2), (code, captured.err)
    if code == 2:
        lines = captured.err.splitlines()
        assert len(lines) == 1 and lines[0].startswith("swarmhive: error: "), captured.err
        if out is not None:
            assert not out.exists(), "bad input wrote its --out folder"
    else:
        assert captured.err == "", captured.err  # --quiet means quiet


@FUZZ
@given(seed=numeric_text, speed=st.none() | numeric_text, method=st.sampled_from(
    ["paper", "predictive", "", "PAPER", "paper ", "nosuch"]) | st.text(max_size=5),
       sets=st.lists(st.tuples(set_keys, yaml_values), max_size=2))
@example(seed="-5", speed=None, method="paper", sets=[])
@example(seed="0", speed="nan", method="paper", sets=[])
@example(seed="0", speed=None, method="paper", sets=[("planner.xi", "true")])
def test_fly_options(capfd, seed, speed, method, sets):
    folder = Path(tempfile.mkdtemp())
    out = folder / "out"
    argv = ["fly", "--out", str(out), "--quiet", "--seed", seed, "--method", method, *SHORT]
    if speed is not None:
        argv += ["--speed", speed]
    for key, value in sets:
        argv += ["--set", f"{key}={value}"]
    try:
        _check(main(argv), capfd.readouterr(), out)
    finally:
        shutil.rmtree(folder)


speed_items = st.sampled_from(["0", "0.5", "-1", "11", "nan", "inf", "", " ", "a", "1e309", "0x1",
                               "1,"])
speed_lists = st.lists(speed_items, min_size=0, max_size=3).map(",".join)


@FUZZ
@given(speeds=speed_lists, methods=st.sampled_from(["paper", "paper,paper", "paper,,", "x", "",
                                                    "paper,predictive"]),
       trials=st.sampled_from(["1", "0", "-3", "1.5", "x", "", "99999999999999999999999"]),
       seed=numeric_text, workers=st.sampled_from(["1", "-1", "x", "1e3"]),
       faults=st.none() | st.sampled_from(["mixed", "nosuch", ""]))
@example(speeds="1,,2", methods="paper", trials="1", seed="0", workers="1", faults=None)
@example(speeds="0", methods="paper", trials="1", seed="-5", workers="1", faults=None)
def test_campaign_options(capfd, speeds, methods, trials, seed, workers, faults):
    folder = Path(tempfile.mkdtemp())
    out = folder / "out"
    argv = ["campaign", "--out", str(out), "--quiet", "--speeds", speeds, "--methods", methods,
            "--trials", trials, "--seed", seed, "--workers", workers, *SHORT]
    if faults is not None:
        argv += ["--faults", faults]
    try:
        _check(main(argv), capfd.readouterr(), out)
    finally:
        shutil.rmtree(folder)


PAPER = yaml.safe_load(default_scenario_text())
EXTREMES = [float("inf"), float("-inf"), float("nan"), 1e308, -1e308, 5e-324, 10**30, -0.0,
            0, True, "1.0", None]


@st.composite
def scenario_texts(draw) -> bytes:
    """Bytes of a scenario file: random bytes, deep nesting, anchors, or the paper scenario with
    a number (found by a random path) set to a non-finite or extreme value."""
    kind = draw(st.sampled_from(["bytes", "nesting", "anchors", "extreme", "extreme"]))
    if kind == "bytes":
        return draw(st.binary(max_size=300))
    if kind == "nesting":
        depth = draw(st.integers(50, 5000))
        return ("a: " + "[" * depth + "]" * depth + "\n").encode()
    if kind == "anchors":
        lines = ['a0: &a0 ["x", "x", "x", "x", "x", "x", "x", "x", "x"]']
        for k in range(1, draw(st.integers(2, 9))):
            refs = ", ".join([f"*a{k - 1}"] * 9)
            lines.append(f"a{k}: &a{k} [{refs}]")
        return ("\n".join(lines) + "\n").encode()
    document = json.loads(json.dumps(PAPER))
    leaves = []

    def walk(node, path):
        items = node.items() if isinstance(node, dict) else enumerate(node)
        for key, value in items:
            if isinstance(value, dict | list):
                walk(value, (*path, key))
            elif isinstance(value, int | float) and not isinstance(value, bool):
                leaves.append((*path, key))

    walk(document, ())
    for _ in range(draw(st.integers(1, 3))):
        *parents, leaf = draw(st.sampled_from(leaves))
        node = document
        for key in parents:
            node = node[key]
        node[leaf] = draw(st.sampled_from(EXTREMES))
    return yaml.safe_dump(document).encode()


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(text=scenario_texts())
@example(text=b"\xff\xfe\x00garbage")
@example(text=b"a: " + b"[" * 100_000 + b"]" * 100_000)
@example(text=b"planner: {xi: 1.0}\nplanner: {xi: 2.0}\n")
def test_scenario_files(capfd, tmp_path, text):
    path = tmp_path / "fuzzed.yaml"
    path.write_bytes(text)
    for argv in (["scenario", "check", str(path)], ["scenario", "show", "--resolved", str(path)]):
        code = main(argv)
        _check(code, capfd.readouterr(), None)


@pytest.fixture(scope="module")
def campaign_folder(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fuzz") / "finished"
    assert main(["campaign", "--out", str(out), "--quiet", "--speeds", "0", "--trials", "2",
                 "--workers", "1", *SHORT]) == 0
    return out


json_values = st.recursive(st.none() | st.booleans() | numbers | st.text(max_size=5),
                           lambda inner: st.lists(inner, max_size=3)
                           | st.dictionaries(st.text(max_size=5), inner, max_size=3),
                           max_leaves=5)


@st.composite
def folder_damage(draw):
    """One way a campaign folder can come back: a file cut short, overwritten with random
    bytes, a request field changed or deleted, journal lines dropped, repeated or invented."""
    target = draw(st.sampled_from(["campaign.json", "trials.jsonl"]))
    action = draw(st.sampled_from(["truncate", "bytes", "field", "delete_field", "drop_line",
                                   "repeat_line", "junk_line", "delete_file"]))
    return target, action, draw(st.integers(0, 10**6)), draw(json_values), draw(
        st.binary(max_size=80)), draw(st.sampled_from(
            ["scenario", "methods", "speeds", "trials", "seed", "faults", "workers",
             "request_sha256", "dask"]))


def _damage(folder: Path, damage) -> None:
    target, action, position, value, junk, field = damage
    path = folder / target
    data = path.read_bytes()
    if action == "truncate":
        path.write_bytes(data[: position % (len(data) + 1)])
    elif action == "bytes":
        path.write_bytes(junk)
    elif action == "delete_file":
        path.unlink()
    elif target == "campaign.json" and action in ("field", "delete_field"):
        document = json.loads(data)
        if action == "field":
            document[field] = value
        else:
            document.pop(field, None)
        path.write_text(json.dumps(document))
    else:
        lines = data.splitlines(keepends=True)
        k = position % max(len(lines), 1)
        if action == "drop_line" and lines:
            del lines[k]
        elif action == "repeat_line" and lines:
            lines.insert(k, lines[k])
        else:
            lines.insert(k, junk + b"\n")
        path.write_bytes(b"".join(lines))


@FUZZ
@given(damage=folder_damage())
@example(damage=("trials.jsonl", "truncate", 700, None, b"", "seed"))
@example(damage=("campaign.json", "field", 0, [0.0, 1.0], b"", "speeds"))
def test_campaign_folders(capfd, campaign_folder, damage):
    scratch = Path(tempfile.mkdtemp())
    folder = scratch / "campaign"
    shutil.copytree(campaign_folder, folder)
    _damage(folder, damage)
    try:
        code = main(["campaign", "--resume", str(folder), "--quiet"])
        captured = capfd.readouterr()
        _check(code, captured, None)
        if code == 2:
            assert captured.err.startswith("swarmhive: error: --resume"), captured.err
        else:
            assert (folder / "results.json").exists()
        assert not [p for p in scratch.rglob("*") if ".partial" in p.name
                    or ".staging-" in p.name]
    finally:
        shutil.rmtree(scratch)
