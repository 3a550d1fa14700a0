"""A campaign's journal: `campaign.json` (the request) and `trials.jsonl` (finished trials).

`campaign.json` is written once, before the first trial (a lab campaign's: with it), with a
SHA-256 of the request (scenario document, methods, speeds, trials, seed, fault profile, and a
lab campaign's backend); `trials.jsonl` gets one
line per finished trial, appended and synced. A resume checks both before it flies anything:
the request must be whole and unedited, and every trial written must be one the request
plans, once. A torn last line (a kill mid-write) is the only damage repaired: it is cut off
before the next append, and that trial is flown again.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from pathlib import Path

REQUEST_FILE = "campaign.json"
TRIALS_FILE = "trials.jsonl"
HASHED_FIELDS = ("scenario", "methods", "speeds", "trials", "seed", "faults")


class JournalError(ValueError):
    """A campaign folder that cannot be resumed (the CLI prints it as one line, exit 2)."""


def request_sha256(document: dict) -> str:
    """The hash of the request fields of a campaign.json document (and of its backend, for a
    lab campaign's: a simulated campaign's document has none, and keeps its hash)."""
    fields = {key: document.get(key) for key in HASHED_FIELDS}
    if "backend" in document:
        fields["backend"] = document["backend"]
    canonical = json.dumps(fields, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(canonical.encode()).hexdigest()


def read_request(folder: Path) -> dict:
    """campaign.json of `folder`, checked: JSON, every field of its type, the hash intact."""
    path = folder / REQUEST_FILE
    if not path.is_file():
        raise JournalError(f"--resume: {folder} holds no {REQUEST_FILE} (not a campaign folder)")
    try:
        document = json.loads(path.read_bytes().decode("utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
        raise JournalError(f"--resume: {path} is damaged: not valid JSON") from None
    if not isinstance(document, dict):
        raise JournalError(f"--resume: {path} is damaged: not a campaign request")

    def bad(field: str, why: str) -> JournalError:
        return JournalError(f"--resume: {path} is damaged: {field} {why}")

    methods, speeds = document.get("methods"), document.get("speeds")
    if (not isinstance(methods, list) or not methods
            or not all(isinstance(m, str) and m for m in methods)):
        raise bad("methods", "must be a non-empty list of method names")
    if (not isinstance(speeds, list) or not speeds
            or not all(_is_number(v) and 0 <= v <= 10 for v in speeds)):
        raise bad("speeds", "must be a non-empty list of speeds within 0 to 10 m/s")
    for field, lowest in (("trials", 1), ("seed", 0), ("workers", 0)):
        value = document.get(field, 0 if field == "workers" else None)
        if isinstance(value, bool) or not isinstance(value, int) or value < lowest:
            raise bad(field, f"must be a whole number of at least {lowest}")
    for field in ("faults", "dask"):
        if document.get(field) is not None and not isinstance(document.get(field), str):
            raise bad(field, "must be a name or null")
    if not isinstance(document.get("scenario"), dict):
        raise bad("scenario", "must be a scenario document")
    if document.get("request_sha256") != request_sha256(document):
        raise JournalError(f"--resume: {path} does not match its request hash (edited or "
                           "damaged): resume only what a campaign wrote")
    return document


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value) -> bool:
    return (isinstance(value, int | float) and not isinstance(value, bool)
            and math.isfinite(value))


def read_trials(folder: Path) -> tuple[list[dict], int]:
    """The records of `trials.jsonl` and the byte length of its whole lines (shorter than the
    file when its last line is torn). Any other damage is a JournalError naming the line."""
    path = folder / TRIALS_FILE
    if not path.exists():
        return [], 0
    if not path.is_file():
        raise JournalError(f"--resume: {path} is not a file")
    data = path.read_bytes()
    whole = data.rfind(b"\n") + 1  # bytes after the last newline are a torn write
    records = []
    for number, line in enumerate(data[:whole].split(b"\n")[:-1], start=1):
        try:
            record = json.loads(line.decode("utf-8"))
        except (UnicodeDecodeError, ValueError, RecursionError):
            raise JournalError(f"--resume: {path}, line {number}: not a trial record "
                               "(damaged)") from None
        if not isinstance(record, dict):
            raise JournalError(f"--resume: {path}, line {number}: not a trial record")
        records.append(record)
    return records, whole


def check_trials(request: dict, scenario_name: str, planned: set, records: list[dict],
                 folder: Path) -> None:
    """Every record is a trial the request plans (method, speed, seed), of its scenario and
    fault profile, and none is there twice."""
    seen = set()
    for number, record in enumerate(records, start=1):
        where = f"--resume: {folder / TRIALS_FILE}, line {number}"
        try:
            key = (record["method"], round(float(record["platform_speed_mps"]), 6),
                   int(record["seed"]))
        except (KeyError, TypeError, ValueError, OverflowError):
            raise JournalError(f"{where}: not a trial record (no method, speed or seed)"
                               ) from None
        if key not in planned:
            raise JournalError(f"{where}: trial {key[0]} at {key[1]:g} m/s, seed {key[2]} is "
                               f"not one {REQUEST_FILE} plans (methods, speeds, trials, seed "
                               "differ)")
        if record.get("scenario") != scenario_name:
            raise JournalError(f"{where}: flown in scenario {record.get('scenario')!r}, the "
                               f"request's is {scenario_name!r}")
        if record.get("faults") != request.get("faults"):
            raise JournalError(f"{where}: fault profile {record.get('faults')!r} differs "
                               f"from the request's {request.get('faults')!r}")
        if key in seen:
            raise JournalError(f"{where}: trial {key[0]} at {key[1]:g} m/s, seed {key[2]} is "
                               "written twice")
        seen.add(key)


def cut_torn_tail(folder: Path, whole_bytes: int) -> None:
    """Cut `trials.jsonl` back to its whole lines, so the next record starts a line."""
    path = folder / TRIALS_FILE
    if path.exists() and path.stat().st_size > whole_bytes:
        with open(path, "r+b") as stream:
            stream.truncate(whole_bytes)
            stream.flush()
            os.fsync(stream.fileno())
