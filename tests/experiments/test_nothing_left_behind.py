"""Nothing left behind: a campaign's worker processes die with it, whatever kills it, and an
interrupted campaign says in one line what it kept. Real processes, real signals."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest
from tests.signals import interruptible

from swarmhive.experiments.campaign import TRIALS_FILE, load_finished

pytestmark = pytest.mark.realtime  # waits on the wall clock for processes to start and die

CAMPAIGN = ["campaign", "--speeds", "0,1.0", "--trials", "2", "--workers", "2", "--seed", "5",
            "--quiet"]


def _start(out: Path, *extra: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    return subprocess.Popen([sys.executable, "-m", "swarmhive.cli", *CAMPAIGN, *extra,
                             "--out", str(out)], start_new_session=True, env=env,
                            preexec_fn=interruptible,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _descendants_once_workers_run(process: subprocess.Popen, timeout_s: float = 120.0,
                                  count: int = 4) -> list[psutil.Process]:
    """The campaign's descendants once both workers have started flying: forkserver, resource
    tracker and 2 workers for the local pool (`count` 4); resource tracker and 2 worker
    processes for a Dask LocalCluster, whose nannies live in the campaign process (3)."""
    parent = psutil.Process(process.pid)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert process.poll() is None, process.stderr.read() if process.stderr else ""
        children = parent.children(recursive=True)
        if len(children) >= count:  # the workers then run a trial for seconds
            time.sleep(1.0)  # into the first trials
            return parent.children(recursive=True)
        time.sleep(0.05)
    raise AssertionError("the campaign's workers never started")


def _alive(processes: list[psutil.Process]) -> list[psutil.Process]:
    alive = []
    for process in processes:
        try:
            if process.is_running() and process.status() != psutil.STATUS_ZOMBIE:
                alive.append(process)
        except psutil.NoSuchProcess:
            pass
    return alive


def _wait_all_gone(processes: list[psutil.Process], within_s: float) -> list[psutil.Process]:
    deadline = time.monotonic() + within_s
    while _alive(processes) and time.monotonic() < deadline:
        time.sleep(0.1)
    return _alive(processes)


def _kill_leftovers(processes: list[psutil.Process]) -> None:
    for process in _alive(processes):
        process.kill()


@pytest.mark.parametrize("executor,count", [((), 4), (("--dask", "local"), 3)],
                         ids=["local-pool", "dask-local-cluster"])
def test_kill_9_of_the_campaign_leaves_no_process_alive_5_s_later(tmp_path, executor, count):
    process = _start(tmp_path / "killed", *executor)
    descendants: list[psutil.Process] = []
    try:
        descendants = _descendants_once_workers_run(process, count=count)
        os.kill(process.pid, signal.SIGKILL)  # the main process only, not its group
        process.wait(timeout=10)
        left = _wait_all_gone(descendants, within_s=5.0)
        assert not left, [(p.pid, p.name(), p.cmdline()[-2:]) for p in left]
    finally:
        _kill_leftovers(descendants)
        if process.poll() is None:
            process.kill()
        process.communicate()


def test_ctrl_c_stops_workers_and_says_in_one_line_what_was_kept(tmp_path):
    out = tmp_path / "interrupted"
    process = _start(out)
    descendants: list[psutil.Process] = []
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not load_finished(out):
            assert process.poll() is None, process.communicate()
            time.sleep(0.05)
        kept = len(load_finished(out))
        assert 1 <= kept < 4, "the interrupt must land mid-campaign"
        descendants = psutil.Process(process.pid).children(recursive=True)
        # A terminal's Ctrl-C: SIGINT to the whole foreground process group.
        os.killpg(process.pid, signal.SIGINT)
        stdout, stderr = process.communicate(timeout=30)
    finally:
        _kill_leftovers(descendants)
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 130, stderr
    lines = stderr.splitlines()
    assert len(lines) == 1, stderr
    kept_now = len(load_finished(out))
    assert lines[0].startswith("swarmhive: interrupted: ")
    assert f"{kept_now} of 4 trials kept" in lines[0] and f"--resume {out}" in lines[0]
    assert stdout == ""
    assert not _wait_all_gone(descendants, within_s=5.0)
    assert (out / TRIALS_FILE).exists() and (out / "campaign.json").exists()
    assert not (out / "results.json").exists()
    leftovers = [p.name for p in out.parent.rglob("*") if p.name.endswith(".partial")
                 or ".staging-" in p.name]
    assert not leftovers, leftovers
