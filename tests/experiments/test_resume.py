"""Nothing lost: a campaign killed with SIGKILL resumes to the results of an uninterrupted run."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from swarmhive.cli import main
from swarmhive.experiments.campaign import TRIALS_FILE, load_finished

ARGS = ["campaign", "--speeds", "0,1.0", "--trials", "3", "--workers", "2", "--seed", "3",
        "--faults", "mixed", "--quiet"]


def _without_wall_time(trials: list[dict]) -> list[dict]:
    return [{k: v for k, v in t.items() if k != "wall_time_s"} for t in trials]


@pytest.mark.slow
def test_kill_9_mid_campaign_then_resume_equals_an_uninterrupted_run(tmp_path):
    killed = tmp_path / "killed"
    process = subprocess.Popen([sys.executable, "-m", "swarmhive.cli", *ARGS, "--out",
                                str(killed)], start_new_session=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and len(load_finished(killed)) < 2:
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)  # the campaign and its worker processes, at once
    process.wait()
    done_before = (killed / TRIALS_FILE).read_text().splitlines()
    assert 2 <= len(done_before) < 6, "the kill must land mid-campaign"
    assert not (killed / "results.json").exists()

    assert main(["campaign", "--resume", str(killed), "--quiet"]) == 0
    lines = (killed / TRIALS_FILE).read_text().splitlines()
    assert lines[: len(done_before)] == done_before  # append-only: what was done is kept
    finished = load_finished(killed)
    keys = [(r["method"], r["platform_speed_mps"], r["seed"]) for r in finished]
    assert len(keys) == len(set(keys)) == 6  # nothing rerun, nothing missing

    whole = tmp_path / "whole"
    assert main([*ARGS, "--out", str(whole)]) == 0
    resumed = json.loads((killed / "results.json").read_text())
    uninterrupted = json.loads((whole / "results.json").read_text())
    assert _without_wall_time(resumed["trials"]) == _without_wall_time(uninterrupted["trials"])
    assert resumed["summary"] == uninterrupted["summary"]
    assert resumed["config"] == uninterrupted["config"]
    assert (killed / "faults.md").read_text() == (whole / "faults.md").read_text()
