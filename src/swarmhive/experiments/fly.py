"""`swarmhive fly` in the simulator: one trial, its record, its figure and its flight log.

Outputs are written under temporary names and renamed when the trial has finished, so a folder
never holds half a report.
"""

from __future__ import annotations

import os
from pathlib import Path

from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from swarmhive.atomic_files import write_json_atomic
from swarmhive.config import Scenario
from swarmhive.experiments.plots import plot_trial
from swarmhive.experiments.trial import TrialRecording, run_trial
from swarmhive.logs import FlightLog

CAMERA_LOG_EVERY = 3  # log every third processed camera frame: ~5-10 Hz of images


def fly_sim(scenario: Scenario, method: str, seed: int, out: Path, quiet: bool = False) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    names = [d.name for d in scenario.drones]
    partial_log = out / ".flight.mcap.partial"
    recording = TrialRecording()
    with FlightLog(partial_log, names, camera_every_n=CAMERA_LOG_EVERY) as flight_log:
        if quiet:
            record = run_trial(scenario, method, seed, flight_log=flight_log,
                               recording=recording)
        else:
            with Progress(TextColumn("[bold]flying[/] {task.description}"), BarColumn(),
                          TextColumn("{task.percentage:>3.0f}% of the time limit"),
                          TimeElapsedColumn(), transient=True) as progress:
                task = progress.add_task(f"{method} at {scenario.robot.path.speed_mps} m/s",
                                         total=1.0)
                record = run_trial(scenario, method, seed, flight_log=flight_log,
                                   recording=recording,
                                   progress=lambda f: progress.update(task, completed=f))
    os.replace(partial_log, out / "flight.mcap")
    tmp_png = out / ".trajectory.partial.png"
    plot_trial(recording, record, scenario, tmp_png)
    os.replace(tmp_png, out / "trajectory.png")
    write_json_atomic(out / "trial.json", record)
    return record
