"""Report folders (`--out`): what may be written into one, and reports moved in whole.

An `--out` folder is new, empty, or holds an older swarmhive report, which is replaced only
with `--force`; a folder holding anything else is never touched. A report is written into a
staging folder beside `--out` (same file system) and renamed into place when it is complete,
so a crash, Ctrl-C or `kill -9` leaves either the old folder or the new report, never a mix.
A staging folder left by a killed run is removed by the next run on the same `--out`.
"""

from __future__ import annotations

import contextlib
import fnmatch
import os
import shutil
import tempfile
import uuid
from collections.abc import Iterable, Iterator
from pathlib import Path

ERROR_LOG = "swarmhive-error.log"  # an internal error's traceback (swarmhive.cli)
REPORT_FILES = frozenset({
    "trial.json", "trajectory.png", "flight.mcap", "dry_run.txt",  # fly (dry_run: cflib)
    "swarmhive.log",  # library warnings (logs.python_logging)
    "campaign.json", "trials.jsonl", "results.json", "table.md", "rmse.png", "faults.md",
})
# flight_*.mcap: a lab campaign's flight log of each kept trial (experiments.lab_campaign)
REPORT_PATTERNS = ("trajectories_*.png", "flight_*.mcap", ".*.partial", ".*.partial.*")
JOURNAL_FILES = ("campaign.json", "trials.jsonl")  # a campaign's request and finished trials
_STAGING, _OLD, _SCRATCH = "staging", "old", "scratch"


class ReportFolderError(ValueError):
    """An --out that must not be written into (the CLI prints it as one line, exit 2)."""


class Interrupted(KeyboardInterrupt):
    """Ctrl-C, with one line saying what was kept (the CLI prints it, exit code 130)."""


def is_report_file(name: str) -> bool:
    return (name in REPORT_FILES or name == ERROR_LOG
            or any(fnmatch.fnmatchcase(name, pattern) for pattern in REPORT_PATTERNS))


def check_out_folder(out: Path, force: bool) -> None:
    """Raise ReportFolderError unless `out` is absent, empty (a crash log aside), or holds an
    older report and `force` is set."""
    if not out.is_dir():
        return
    names = sorted(entry.name for entry in out.iterdir() if entry.name != ERROR_LOG)
    if not names:
        return
    foreign = [name for name in names if not is_report_file(name) or (out / name).is_dir()]
    if foreign:
        raise ReportFolderError(f"--out: {out} holds files that are not a swarmhive report "
                                f"({foreign[0]!r}): choose a new or empty folder")
    if force:
        return
    if "campaign.json" in names and "results.json" not in names:
        raise ReportFolderError(f"--out: {out} holds an unfinished campaign: finish it with "
                                f"--resume {out}, or replace it with --force")
    raise ReportFolderError(f"--out: {out} holds an older report: choose another folder, or "
                            "replace it with --force")


def clear_report(out: Path) -> None:
    """Remove the report files in `out` (and only those); `check_out_folder` said they are."""
    if out.is_dir():
        for entry in out.iterdir():
            if is_report_file(entry.name) and not entry.is_dir():
                entry.unlink()


def _sibling(out: Path, kind: str) -> str:
    return f".{out.name}.{kind}-{os.getpid()}-"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def remove_stale_staging(out: Path) -> None:
    """Remove what a killed run left beside `out`: its staging and scratch folders, and an old
    report it had moved aside (put back if `out` itself is missing: the kill fell between two
    renames)."""
    if not out.parent.is_dir():
        return
    for kind in (_OLD, _STAGING, _SCRATCH):
        for entry in out.parent.glob(f".{glob_escape(out.name)}.{kind}-*"):
            try:
                pid = int(entry.name[len(out.name) + len(kind) + 3:].split("-")[0])
            except ValueError:
                continue
            if pid == os.getpid() or _pid_alive(pid):
                continue
            if kind == _OLD and not out.exists():
                os.rename(entry, out)
            else:
                shutil.rmtree(entry, ignore_errors=True)


@contextlib.contextmanager
def scratch_folder(out: Path) -> Iterator[Path]:
    """A folder beside `out` (the same file system: its files are renamed into `out`) for what
    is made before it belongs in the report, removed when the block ends; one a killed run
    left is removed by the next run's remove_stale_staging."""
    out.parent.mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp(prefix=_sibling(out, _SCRATCH), dir=out.parent))
    try:
        yield scratch
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def glob_escape(name: str) -> str:
    return "".join(f"[{c}]" if c in "*?[" else c for c in name)


@contextlib.contextmanager
def staged_report(out: Path, carry: Iterable[str] = ()) -> Iterator[Path]:
    """Yield a fresh staging folder beside `out`; when the block ends normally, the files of
    `out` named by `carry` (names or glob patterns) that the staging folder lacks are carried
    over, and the staging folder replaces `out` whole. If the block raises (Ctrl-C included),
    the staging folder is removed and `out` is left as it was. A folder holding files that
    are not a report is refused (ReportFolderError) before anything is written: replacing it
    would delete them."""
    check_out_folder(out, force=True)
    remove_stale_staging(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=_sibling(out, _STAGING), dir=out.parent))
    try:
        yield staging
        _carry_over(out, staging, carry)
        _replace_folder(staging, out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _carry_over(out: Path, staging: Path, carry: Iterable[str]) -> None:
    if not out.is_dir():
        return
    for pattern in carry:
        for source in out.glob(pattern):
            target = staging / source.name
            if source.is_file() and not target.exists():
                try:
                    os.link(source, target)
                except OSError:  # a file system without hard links
                    shutil.copy2(source, target)


def _replace_folder(staging: Path, out: Path) -> None:
    if not out.exists():
        os.rename(staging, out)
        return
    old = out.parent / f"{_sibling(out, _OLD)}{uuid.uuid4().hex[:8]}"
    os.rename(out, old)
    os.rename(staging, out)
    shutil.rmtree(old, ignore_errors=True)


def write_error_log(folder: Path | None, text: str) -> Path | None:
    """Write an internal error's traceback to `folder`/swarmhive-error.log, or, without a
    folder or if that fails, to a new file in the system's temporary folder. None if neither
    can be written."""
    if folder is not None:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            path = folder / ERROR_LOG
            path.write_text(text)
            return path
        except OSError:
            pass
    try:
        handle, name = tempfile.mkstemp(prefix="swarmhive-error-", suffix=".log")
        with os.fdopen(handle, "w") as stream:
            stream.write(text)
        return Path(name)
    except OSError:
        return None
