"""`swarmhive campaign`: the request, its progress bar, Ctrl-C, resume, and the report.

The request is saved as `campaign.json` in the folder before the first trial, so
`--resume DIR` knows what was asked and reruns only what `trials.jsonl` does not hold.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from swarmhive.atomic_files import write_json_atomic
from swarmhive.config import Scenario, ScenarioError, parse_scenario
from swarmhive.experiments.campaign import run_campaign
from swarmhive.experiments.report import write_report

REQUEST_FILE = "campaign.json"


class CampaignInputError(ValueError):
    """A campaign request that cannot run (the CLI prints it as one line, exit 2)."""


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

    @classmethod
    def from_folder(cls, folder: Path) -> CampaignRequest:
        path = folder / REQUEST_FILE
        if not path.is_file():
            raise ScenarioError(f"--resume: {folder} holds no {REQUEST_FILE} (not a campaign "
                                "folder)")
        try:
            saved = json.loads(path.read_text())
            return cls(parse_scenario(saved["scenario"]), saved["methods"], saved["speeds"],
                       saved["trials"], saved["seed"], folder, saved.get("workers", 0),
                       saved.get("dask"), saved.get("faults"), resume=True)
        except (KeyError, TypeError, json.JSONDecodeError):
            raise ScenarioError(f"--resume: {path} is damaged") from None

    def save(self) -> None:
        document = {"scenario": self.scenario.model_dump(mode="json"), "methods": self.methods,
                    "speeds": self.speeds, "trials": self.trials, "seed": self.seed,
                    "workers": self.workers, "dask": self.dask, "faults": self.faults}
        write_json_atomic(self.out / REQUEST_FILE, document, allow_nan=True)


def _workers(requested: int) -> int:
    return requested if requested > 0 else max(1, os.cpu_count() or 1)


def run_campaign_command(request: CampaignRequest, quiet: bool = False) -> dict:
    from swarmhive.experiments.campaign import scenario_for_speed
    from swarmhive.experiments.fault_profiles import check_profile, faults_markdown

    scenario = request.scenario
    if request.faults is not None:
        check_profile(request.faults)  # before anything is written; drawn per trial (workers)
    for speed in request.speeds:
        scenario_for_speed(scenario, speed)  # a speed the drones cannot follow: ScenarioError
    request.out.mkdir(parents=True, exist_ok=True)
    if not request.resume:
        request.save()
    console = Console(stderr=True)
    workers = _workers(request.workers)
    total = len(request.methods) * len(request.speeds) * request.trials
    progress = Progress(TextColumn("[bold]campaign[/]"), BarColumn(), MofNCompleteColumn(),
                        TextColumn("{task.description}"), TimeElapsedColumn(), console=console,
                        disable=quiet)
    with progress:
        task = progress.add_task("", total=total)

        def on_progress(record: dict, done: int, total_jobs: int) -> None:
            progress.update(task, completed=done, description=(
                f"last: {record['method']} {record['platform_speed_mps']:g} m/s "
                f"{record['outcome']}"))

        try:
            document = run_campaign(scenario, request.methods, request.speeds, request.trials,
                                    request.seed, request.out, workers=workers,
                                    dask=request.dask, resume=request.resume,
                                    on_progress=on_progress, faults=request.faults)
        except KeyboardInterrupt:
            console.print(f"interrupted: finished trials are kept in {request.out}/trials.jsonl;"
                          f" finish with: swarmhive campaign --resume {request.out}")
            raise
    write_report(document, scenario, request.out)
    if request.faults is not None:
        (request.out / "faults.md").write_text(faults_markdown(document["trials"],
                                                               request.faults))
    if not quiet:
        Console().print((request.out / "table.md").read_text())
        if request.faults is not None:
            Console().print((request.out / "faults.md").read_text())
        console.print(f"report written to {request.out}")
    return document
