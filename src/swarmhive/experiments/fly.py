"""`swarmhive fly` in the simulator: one trial, its record, its figure and its flight log.

The report (flight.mcap, trajectory.png, trial.json) is written into a staging folder beside
`out` and moved into place when all of it is written (experiments.report_folder), so `out`
holds the whole new report or what it held before, never a mix.
"""

from __future__ import annotations

import os
from pathlib import Path

from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from swarmhive.atomic_files import write_json_atomic
from swarmhive.config import Scenario
from swarmhive.experiments.plots import plot_trial
from swarmhive.experiments.report_folder import Interrupted, staged_report
from swarmhive.experiments.trial import TrialRecording, run_trial
from swarmhive.logs import FlightLog
from swarmhive.logs.live import LiveOptions, RealTimePacer, serve
from swarmhive.logs.python_logging import log_to_file

CAMERA_LOG_EVERY = 3  # log every third processed camera frame: ~5-10 Hz of images


def fly_sim(scenario: Scenario, method: str, seed: int, out: Path, quiet: bool = False,
            live: LiveOptions | None = None) -> dict:
    """Fly one simulated trial into `out`; with `live`, also serve it to Foxglove while it
    flies, paced to live.rate (logs.live)."""
    try:
        with staged_report(out) as staging:
            log_to_file(staging)  # the folder is renamed into place with its open log
            return _fly_into(scenario, method, seed, staging, quiet, live)
    except KeyboardInterrupt:
        kept = "left as it was" if out.exists() else "not made"
        raise Interrupted(f"interrupted: the flight was not finished; nothing written, {out} "
                          f"{kept}") from None


def _fly_into(scenario: Scenario, method: str, seed: int, folder: Path, quiet: bool,
              live: LiveOptions | None) -> dict:
    names = [d.name for d in scenario.drones]
    partial_log = folder / ".flight.mcap.partial"
    recording = TrialRecording()
    with FlightLog(partial_log, names, camera_every_n=CAMERA_LOG_EVERY) as flight_log:
        pacing = [] if live is None else [RealTimePacer(live.rate)]
        server = None if live is None else serve(flight_log, live)
        if live is not None and server is not None:
            print(f"live: ws://{live.host}:{server.port} (Foxglove: Open connection, "
                  "Foxglove WebSocket)", flush=True)
        try:
            record = _fly(scenario, method, seed, flight_log, recording, quiet, pacing)
        finally:
            if server is not None:
                server.stop()
    os.replace(partial_log, folder / "flight.mcap")
    plot_trial(recording, record, scenario, folder / "trajectory.png")
    write_json_atomic(folder / "trial.json", record)
    return record


def _fly(scenario: Scenario, method: str, seed: int, flight_log: FlightLog,
         recording: TrialRecording, quiet: bool, pacing: list) -> dict:
    if quiet:
        return run_trial(scenario, method, seed, flight_log=flight_log, recording=recording,
                         extra_sinks=pacing)
    with Progress(TextColumn("[bold]flying[/] {task.description}"), BarColumn(),
                  TextColumn("{task.percentage:>3.0f}% of the time limit"),
                  TimeElapsedColumn(), transient=True) as progress:
        task = progress.add_task(f"{method} at {scenario.robot.path.speed_mps} m/s", total=1.0)
        return run_trial(scenario, method, seed, flight_log=flight_log, recording=recording,
                         extra_sinks=pacing,
                         progress=lambda f: progress.update(task, completed=f))
