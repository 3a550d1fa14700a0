"""`swarmhive campaign`: the request, its progress bar, Ctrl-C, resume, and the report.

The request is saved as `campaign.json` in the folder before the first trial, so
`--resume DIR` knows what was asked and reruns only what `trials.jsonl` does not hold; both
are checked before a resume flies anything (experiments.journal). The report (results.json,
table.md, figures) is staged beside the folder and moved in whole (experiments.report_folder).
"""

from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from swarmhive.atomic_files import write_json_atomic
from swarmhive.config import Scenario, ScenarioError, parse_scenario
from swarmhive.experiments.campaign import load_finished, plan_jobs, run_campaign
from swarmhive.experiments.journal import (
    REQUEST_FILE,
    TRIALS_FILE,
    JournalError,
    check_trials,
    read_request,
    read_trials,
    request_sha256,
)
from swarmhive.experiments.report import write_report
from swarmhive.experiments.report_folder import (
    JOURNAL_FILES,
    Interrupted,
    check_out_folder,
    clear_report,
    remove_stale_staging,
    staged_report,
)


def checked_request(folder: Path, backend: str | None) -> tuple[dict, Scenario]:
    """`folder`'s campaign.json and its scenario, checked for a resume on `backend` (None:
    the simulator): whole and unedited, flown on that backend, its methods known, and every
    trial written one it plans, once (JournalError, one line, otherwise)."""
    saved = read_request(folder)
    if saved.get("backend") != backend:
        flown = ("the simulator" if saved.get("backend") is None
                 else f"--backend {saved['backend']}")
        raise JournalError(f"--resume: {folder} holds a campaign flown with {flown}: resume "
                           "it with that backend")
    try:
        scenario = parse_scenario(saved["scenario"])
    except ScenarioError as err:
        raise JournalError(f"--resume: {folder / REQUEST_FILE}: {err}") from None
    unknown = [m for m in saved["methods"] if m not in scenario.methods]
    if unknown:
        raise JournalError(f"--resume: {folder / REQUEST_FILE}: unknown method {unknown[0]!r}")
    planned = {job.key for job in plan_jobs(saved["methods"], [float(v) for v in saved["speeds"]],
                                            saved["trials"], saved["seed"])}
    check_trials(saved, scenario.name, planned, read_trials(folder)[0], folder)
    return saved, scenario


@dataclass
class CampaignRequest:
    scenario: Scenario
    methods: list[str]
    speeds: list[float]
    trials: int
    seed: int
    out: Path
    workers: int = 0
    dask: str | None = None
    faults: str | None = None
    resume: bool = False
    force: bool = False  # replace an older report in `out`

    @classmethod
    def from_folder(cls, folder: Path) -> CampaignRequest:
        """The request saved in `folder`, checked against itself and the trials written
        (JournalError, one line, otherwise)."""
        saved, scenario = checked_request(folder, backend=None)
        return cls(scenario, saved["methods"], [float(v) for v in saved["speeds"]],
                   saved["trials"], saved["seed"], folder, saved.get("workers", 0),
                   saved.get("dask"), saved.get("faults"), resume=True)

    def document(self) -> dict:
        document = {"scenario": self.scenario.model_dump(mode="json"), "methods": self.methods,
                    "speeds": self.speeds, "trials": self.trials, "seed": self.seed,
                    "workers": self.workers, "dask": self.dask, "faults": self.faults}
        document["request_sha256"] = request_sha256(document)
        return document

    def check_matches(self, given: dict) -> None:
        """Options given beside --resume must say what the folder's request says."""
        saved = self.document()
        for option, value in given.items():
            if value is None:
                continue
            field = option.removeprefix("--")
            if field == "scenario":
                if value.model_dump(mode="json") != saved["scenario"]:
                    raise JournalError(f"--resume: the scenario given (--scenario, --set) is not "
                                       f"the one of the campaign in {self.out}")
            elif value != saved[field]:
                raise JournalError(f"--resume: {option} {value} does not match the campaign "
                                   f"in {self.out} ({saved[field]})")

    def save(self) -> None:
        write_json_atomic(self.out / REQUEST_FILE, self.document(), allow_nan=True)


def _workers(requested: int) -> int:
    return requested if requested > 0 else max(1, os.cpu_count() or 1)


def run_campaign_command(request: CampaignRequest, quiet: bool = False) -> dict:
    from swarmhive.experiments.campaign import check_scheduler, scenario_for_speed
    from swarmhive.experiments.fault_profiles import check_profile, faults_markdown

    scenario = request.scenario
    if request.faults is not None:
        check_profile(request.faults)  # before anything is written; drawn per trial (workers)
    for speed in request.speeds:
        scenario_for_speed(scenario, speed)  # a speed the drones cannot follow: ScenarioError
    if request.dask not in (None, "local"):
        check_scheduler(request.dask)  # an address with no scheduler: before anything is made
    if request.resume:
        remove_stale_staging(request.out)
    else:
        check_out_folder(request.out, request.force)
        clear_report(request.out)
        request.out.mkdir(parents=True, exist_ok=True)
        request.save()
    console = Console(stderr=True)
    workers = _workers(request.workers)
    total = len(request.methods) * len(request.speeds) * request.trials
    progress = Progress(TextColumn("[bold]campaign[/]"), BarColumn(), MofNCompleteColumn(),
                        TextColumn("{task.description}"), TimeElapsedColumn(), console=console,
                        disable=quiet)
    try:
        # Not started at all when quiet: rich before 14.3 prints a blank line when a disabled
        # progress display stops (the floor is 13.8).
        with progress if not quiet else contextlib.nullcontext():
            task = progress.add_task("", total=total)

            def on_progress(record: dict, done: int, total_jobs: int) -> None:
                progress.update(task, completed=done, description=(
                    f"last: {record['method']} {record['platform_speed_mps']:g} m/s "
                    f"{record['outcome']}"))

            document = run_campaign(scenario, request.methods, request.speeds, request.trials,
                                    request.seed, request.out, workers=workers,
                                    dask=request.dask, resume=request.resume,
                                    on_progress=on_progress, faults=request.faults)
        # The journal and (on a resume) the trajectory figures of trials flown before it
        # travel with the new report.
        with staged_report(request.out, carry=(*JOURNAL_FILES, "trajectories_*.png")) as staging:
            write_report(document, scenario, staging)
            if request.faults is not None:
                (staging / "faults.md").write_text(faults_markdown(document["trials"],
                                                                   request.faults))
    except KeyboardInterrupt:
        kept = len(load_finished(request.out))
        raise Interrupted(f"interrupted: {kept} of {total} trials kept in "
                          f"{request.out / TRIALS_FILE}; finish with: swarmhive campaign "
                          f"--resume {request.out}") from None
    if not quiet:
        Console().print((request.out / "table.md").read_text())
        if request.faults is not None:
            Console().print((request.out / "faults.md").read_text())
        console.print(f"report written to {request.out}")
    return document
