"""Reports are moved into --out whole: an older report is replaced only with --force, a
folder holding other files never; a killed or interrupted `fly` leaves --out as it was and no
`.partial` file; an internal error is one line naming the file that holds its traceback."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from tests.signals import interruptible

from swarmhive.cli import main
from swarmhive.experiments.report_folder import (
    ERROR_LOG,
    ReportFolderError,
    remove_stale_staging,
    scratch_folder,
    staged_report,
)

FLY = ["fly", "--quiet", "--seed", "2"]


def _env() -> dict:
    return {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _leftovers(root: Path) -> list[str]:
    return [p.name for p in root.rglob("*") if ".partial" in p.name or ".staging-" in p.name
            or ".old-" in p.name]


@pytest.fixture(scope="module")
def flown(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fly") / "flown"
    assert main([*FLY, "--out", str(out)]) == 0
    return out


@pytest.mark.slow
def test_an_older_report_is_refused_without_force_and_replaced_with_it(flown, tmp_path, capsys):
    out = tmp_path / "out"
    shutil.copytree(flown, out)
    (out / "faults.md").write_text("a stale file of an older campaign\n")
    before = _snapshot(out)
    capsys.readouterr()
    assert main([*FLY, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "--force" in err, err
    assert _snapshot(out) == before

    assert main([*FLY, "--out", str(out), "--force"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["flight.mcap", "trajectory.png",
                                                      "trial.json"]  # faults.md cleared
    assert not _leftovers(tmp_path)


def test_a_folder_of_other_files_is_refused_even_with_force(tmp_path, capsys):
    out = tmp_path / "notes"
    out.mkdir()
    (out / "thesis.tex").write_text("mine\n")
    assert main([*FLY, "--out", str(out), "--force"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "thesis.tex" in err, err
    assert [p.name for p in out.iterdir()] == ["thesis.tex"]


def _fly_then_signal(out: Path, sig: int, tmp_path: Path) -> subprocess.CompletedProcess:
    """Start `fly --force` into `out`, send `sig` once the flight is under way (its staging
    folder holds the flight log being written), and wait for the end."""
    process = subprocess.Popen([sys.executable, "-m", "swarmhive.cli", *FLY, "--force",
                                "--out", str(out)], env=_env(), start_new_session=True,
                               preexec_fn=interruptible,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not list(tmp_path.glob(".out.staging-*/.flight.mcap.partial")):
            assert time.monotonic() < deadline and process.poll() is None, process.communicate()
            time.sleep(0.05)
        time.sleep(1.0)  # into the flight
        os.killpg(process.pid, sig)
        stdout, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    return subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr)


@pytest.mark.slow
@pytest.mark.realtime
def test_kill_9_mid_flight_leaves_the_old_report_and_the_next_run_clears_its_staging(
        flown, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(flown, out)
    before = _snapshot(out)
    result = _fly_then_signal(out, signal.SIGKILL, tmp_path)
    assert result.returncode == -signal.SIGKILL
    assert _snapshot(out) == before  # the old report, whole
    assert _leftovers(tmp_path), "the kill must land while the report is being staged"
    assert main([*FLY, "--out", str(out), "--force"]) == 0
    assert not _leftovers(tmp_path)  # the killed run's staging folder is gone


@pytest.mark.slow
@pytest.mark.realtime
def test_ctrl_c_mid_flight_says_so_in_one_line_and_leaves_nothing(flown, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(flown, out)
    before = _snapshot(out)
    result = _fly_then_signal(out, signal.SIGINT, tmp_path)
    assert result.returncode == 130, result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("swarmhive: interrupted: "), result.stderr
    assert "nothing written" in lines[0]
    assert _snapshot(out) == before
    assert not _leftovers(tmp_path)


def test_an_internal_error_is_one_line_naming_its_traceback_file(tmp_path):
    # A bug inside (here: the flight raising what no input can explain), run as a user runs
    # the command, in its own interpreter.
    out = tmp_path / "flight"
    program = ("import sys\n"
               "import swarmhive.experiments.fly as fly\n"
               "def broken(*args, **kwargs):\n"
               "    raise RuntimeError('a bug inside')\n"
               "fly.fly_sim = broken\n"
               "from swarmhive.cli import main\n"
               f"sys.exit(main(['fly', '--quiet', '--out', {str(out)!r}]))\n")
    result = subprocess.run([sys.executable, "-c", program], env=_env(), capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 1
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("swarmhive: internal error: ") and "Traceback" not in lines[0]
    assert str(out / ERROR_LOG) in lines[0]
    log = (out / ERROR_LOG).read_text()
    assert "Traceback (most recent call last)" in log
    assert log.rstrip().splitlines()[-1] == "RuntimeError: a bug inside"


def test_an_unreachable_dask_scheduler_is_bad_input(tmp_path):
    out = tmp_path / "campaign"
    env = {**_env(), "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "1s"}
    result = subprocess.run([sys.executable, "-m", "swarmhive.cli", "campaign", "--quiet",
                             "--trials", "1", "--speeds", "0", "--dask", "tcp://127.0.0.1:9",
                             "--out", str(out)], env=env, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("swarmhive: error: --dask: "), result.stderr
    assert not out.exists() and not _leftovers(tmp_path)


def test_the_staging_never_replaces_a_folder_of_other_files(tmp_path):
    (tmp_path / "notes.txt").write_text("mine\n")
    with pytest.raises(ReportFolderError, match="notes.txt"):
        with staged_report(tmp_path) as staging:
            (staging / "trial.json").write_text("{}")
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


def test_a_scratch_folder_goes_when_its_block_ends_or_its_killed_run_is_followed(tmp_path):
    out = tmp_path / "lab"
    with scratch_folder(out) as scratch:
        (scratch / ".flight_paper_0mps_1.mcap.partial").write_bytes(b"mcap")
        assert scratch.parent == tmp_path and not out.exists()
        remove_stale_staging(out)  # this process's own: kept
        assert scratch.is_dir()
    assert list(tmp_path.iterdir()) == []
    # One a killed run left (its process gone) is removed by the next run on the same --out.
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    left = tmp_path / f".lab.scratch-{int(dead.stdout)}-abc123"
    left.mkdir()
    (left / ".flight_paper_0mps_1.mcap.partial").write_bytes(b"mcap")
    remove_stale_staging(out)
    assert list(tmp_path.iterdir()) == []
