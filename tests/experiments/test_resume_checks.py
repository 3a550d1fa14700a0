"""`campaign --resume` checks what it resumes: a folder whose campaign.json is damaged or
edited, or whose trials.jsonl holds trials the request does not plan, is refused (exit 2, one
line, nothing written); a torn last line is cut before the next append; a second resume of a
finished folder reruns nothing."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from swarmhive.cli import main
from swarmhive.experiments.journal import REQUEST_FILE, TRIALS_FILE

ARGS = ["--speeds", "0", "--trials", "2", "--seed", "4", "--workers", "1", "--quiet"]


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """A finished two-trial campaign (flown once for the module)."""
    out = tmp_path_factory.mktemp("resume") / "finished"
    assert main(["campaign", *ARGS, "--out", str(out)]) == 0
    return out


def _copy(finished: Path, tmp_path: Path) -> Path:
    folder = tmp_path / "campaign"
    shutil.copytree(finished, folder)
    return folder


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _refused(folder: Path, capsys, *extra: str) -> str:
    before = _snapshot(folder)
    code = main(["campaign", "--resume", str(folder), "--quiet", *extra])
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.splitlines()) == 1 and err.startswith("swarmhive: error: --resume"), err
    assert "Traceback" not in err
    assert _snapshot(folder) == before, "a refused resume wrote into the folder"
    assert not list(folder.parent.glob(".*staging*"))
    return err


def _edit_request(folder: Path, **changes) -> None:
    path = folder / REQUEST_FILE
    document = json.loads(path.read_text())
    document.update(changes)
    path.write_text(json.dumps(document))


@pytest.mark.slow
@pytest.mark.parametrize("changes", [{"speeds": [0.0, 1.0]}, {"trials": 1}, {"seed": 5},
                                     {"methods": ["paper", "predictive"]}])
def test_an_edited_campaign_json_is_refused(finished, tmp_path, capsys, changes):
    folder = _copy(finished, tmp_path)
    _edit_request(folder, **changes)
    assert "request hash" in _refused(folder, capsys)


@pytest.mark.slow
def test_an_edited_scenario_in_campaign_json_is_refused(finished, tmp_path, capsys):
    folder = _copy(finished, tmp_path)
    document = json.loads((folder / REQUEST_FILE).read_text())
    document["scenario"]["planner"]["xi"] = 2.5
    (folder / REQUEST_FILE).write_text(json.dumps(document))
    assert "request hash" in _refused(folder, capsys)


@pytest.mark.slow
@pytest.mark.parametrize("text", ["{", "[]", "\xff\xfe", '{"methods": "paper"}', "null"])
def test_a_malformed_campaign_json_is_refused(finished, tmp_path, capsys, text):
    folder = _copy(finished, tmp_path)
    (folder / REQUEST_FILE).write_bytes(text.encode("latin-1"))
    _refused(folder, capsys)


@pytest.mark.slow
def test_trials_the_request_does_not_plan_are_refused(finished, tmp_path, capsys):
    folder = _copy(finished, tmp_path)
    lines = (folder / TRIALS_FILE).read_text().splitlines()
    record = json.loads(lines[1])
    record["seed"] = 999  # a trial of another campaign
    (folder / TRIALS_FILE).write_text(lines[0] + "\n" + json.dumps(record) + "\n")
    assert "not one campaign.json plans" in _refused(folder, capsys)


@pytest.mark.slow
def test_a_trial_written_twice_or_a_damaged_middle_line_is_refused(finished, tmp_path, capsys):
    folder = _copy(finished, tmp_path)
    lines = (folder / TRIALS_FILE).read_text().splitlines()
    (folder / TRIALS_FILE).write_text(lines[0] + "\n" + lines[0] + "\n")
    assert "written twice" in _refused(folder, capsys)
    (folder / TRIALS_FILE).write_text(lines[0][:40] + "\n" + lines[1] + "\n")
    assert "line 1" in _refused(folder, capsys)


@pytest.mark.slow
def test_options_beside_resume_must_match_the_folder(finished, tmp_path, capsys):
    folder = _copy(finished, tmp_path)
    assert "--speeds" in _refused(folder, capsys, "--speeds", "0,1")
    assert "--trials" in _refused(folder, capsys, "--trials", "3")
    assert "scenario" in _refused(folder, capsys, "--set", "planner.xi=2.5")
    # The same options as the campaign's are fine.
    assert main(["campaign", "--resume", str(folder), *ARGS]) == 0


@pytest.mark.slow
def test_a_torn_last_line_is_cut_and_a_second_resume_reruns_nothing(finished, tmp_path):
    folder = _copy(finished, tmp_path)
    whole = (folder / TRIALS_FILE).read_bytes()
    first, second = whole.splitlines(keepends=True)
    (folder / TRIALS_FILE).write_bytes(first + second[: len(second) // 2])  # kill mid-write
    for name in ("results.json", "table.md"):
        (folder / name).unlink()

    assert main(["campaign", "--resume", str(folder), "--quiet"]) == 0
    lines = (folder / TRIALS_FILE).read_bytes().splitlines(keepends=True)
    assert len(lines) == 2 and lines[0] == first
    rerun = json.loads(lines[1])
    assert rerun["seed"] == json.loads(second)["seed"]  # the torn trial, flown again
    results = json.loads((folder / "results.json").read_text())
    assert [t["seed"] for t in results["trials"]] == [json.loads(line)["seed"] for line in lines]

    journal = (folder / TRIALS_FILE).read_bytes()
    assert main(["campaign", "--resume", str(folder), "--quiet"]) == 0
    assert (folder / TRIALS_FILE).read_bytes() == journal  # nothing rerun, nothing appended
    again = json.loads((folder / "results.json").read_text())
    assert again["trials"] == results["trials"] and again["summary"] == results["summary"]
    # The trajectory figure of the campaign's first run travels with every new report.
    assert (folder / "trajectories_0.png").stat().st_size > 10_000
    assert not [p for p in folder.parent.rglob("*") if ".partial" in p.name
                or ".staging-" in p.name or ".old-" in p.name]
