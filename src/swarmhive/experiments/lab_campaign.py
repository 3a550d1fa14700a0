"""`swarmhive campaign --backend cflib`: Table I flown in the lab.

    swarmhive campaign --backend cflib --crazyflies lab.yaml --mocap vicon:10.0.0.5 \\
        --camera tcp://leader-pi:5556 --speeds 0,0.5 --trials 5 --methods paper --out lab1

One connection for the whole campaign: the links, motion capture and camera are opened once
(hardware.cli.connect_lab). Before each trial the operator is given a pause (`pause_between`:
reposition the robot and set it going at the trial's speed, press Enter; `--pause-s` waits a
fixed time instead; with stdin not a terminal and no `--pause-s` there is no pause); after
each trial the swarm flies itself back to its start positions (`CflibBackend.fly_to_start`),
on the same links. Each trial is scored by the swarm file's `platform:` rigid body
(hardware.platform_scoring), so the landing errors, success rule, results.json and table.md
are the simulated campaign's (experiments.metrics, experiments.report); each finished trial
is appended to trials.jsonl as it lands, its flight log (what `swarmhive replay` reruns) beside
it as flight_<method>_<speed>mps_<seed>.mcap.

Trials fly by speed, then trial index, then method: the operator sets each robot speed once
and every method flies the same condition back to back. Seeds and keys are plan_jobs', so
results.json lists the trials in the simulated campaign's order.

Ctrl-C lands the drones (the backend's handler; twice cuts the motors) and ends the campaign:
the trial it interrupted is dropped, the finished ones are kept and reported (exit 130). A lab
fault between trials (a drone not back at its start, an estimator that does not converge) also
ends it, with the report of the trials finished so far and one line saying why (`LabStopped`,
exit 2). A trial a safety watchdog stopped is a trial like any other (outcome aborted).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from swarmhive.atomic_files import write_json_atomic
from swarmhive.config import Scenario
from swarmhive.experiments.campaign import (
    TrialJob,
    append_trial,
    job_key,
    plan_jobs,
    public_record,
    scenario_for_speed,
)
from swarmhive.experiments.journal import (
    REQUEST_FILE,
    TRIALS_FILE,
    JournalError,
    cut_torn_tail,
    read_trials,
    request_sha256,
)
from swarmhive.experiments.metrics import summarise
from swarmhive.experiments.report import write_report
from swarmhive.experiments.report_folder import (
    Interrupted,
    check_out_folder,
    clear_report,
    remove_stale_staging,
    scratch_folder,
    staged_report,
)
from swarmhive.hardware.cli import HardwareInputError

FLIGHT_LOGS = "flight_*.mcap"  # each kept trial's flight log (flight_log_name)
# A measured robot speed this far from the declared one (m/s, or this fraction of it, the
# larger) is pointed out to the operator after the trial.
SPEED_CHECK_MPS, SPEED_CHECK_FRACTION = 0.1, 0.2
BACKEND = "cflib"  # campaign.json's backend: a simulated campaign's has none
START_TOLERANCE_M = 0.15  # a drone this close to its start needs no flight back to it

Pause = Callable[[TrialJob, int, int], None]


class LabStopped(HardwareInputError):
    """The campaign ended early on a lab fault (a drone not back at its start, an estimator
    that did not converge), the report of its finished trials written: one line, exit 2 as
    `fly` exits for an unreachable lab."""


@dataclass
class LabCampaignRequest:
    scenario: Scenario
    methods: list[str]
    speeds: list[float]
    trials: int
    seed: int
    out: Path
    crazyflies: Path
    mocap: str
    camera: str | None = None
    pause_s: float | None = None  # None: Enter on a terminal, no pause otherwise
    force: bool = False
    resume: bool = False

    @classmethod
    def from_folder(cls, folder: Path, crazyflies: Path | None = None, mocap: str | None = None,
                    camera: str | None = None, pause_s: float | None = None
                    ) -> LabCampaignRequest:
        """The lab campaign saved in `folder`, to finish (JournalError, one line, when it
        cannot be). The swarm file given must be the saved one; motion capture, the camera
        and the pause given replace the saved ones (how to reach the same lab today)."""
        from swarmhive.experiments.run_campaign import checked_request

        saved, scenario = checked_request(folder, backend=BACKEND)
        for field, kind in (("crazyflies", str), ("mocap", str), ("camera", str | None),
                            ("pause_s", float | int | None)):
            if not isinstance(saved.get(field), kind) or isinstance(saved.get(field), bool):
                raise JournalError(f"--resume: {folder / REQUEST_FILE} is damaged: {field} "
                                   "is missing or of the wrong type")
        if crazyflies is not None and str(crazyflies) != saved["crazyflies"]:
            raise JournalError(f"--resume: --crazyflies {crazyflies} is not the swarm file of "
                               f"the campaign in {folder} ({saved['crazyflies']})")
        return cls(scenario, saved["methods"], [float(v) for v in saved["speeds"]],
                   saved["trials"], saved["seed"], folder, Path(saved["crazyflies"]),
                   mocap or saved["mocap"], camera if camera is not None else saved["camera"],
                   pause_s if pause_s is not None else saved["pause_s"], resume=True)

    def config(self) -> dict:
        return {"scenario": self.scenario.name, "methods": self.methods, "speeds": self.speeds,
                "trials": self.trials, "seed": self.seed, "faults": None,
                "scenario_document": self.scenario.model_dump(mode="json"),
                "backend": BACKEND, "crazyflies": str(self.crazyflies), "mocap": self.mocap,
                "camera": self.camera}

    def document(self) -> dict:
        """campaign.json: what `--resume` needs to finish the campaign."""
        document = {"scenario": self.scenario.model_dump(mode="json"), "methods": self.methods,
                    "speeds": self.speeds, "trials": self.trials, "seed": self.seed,
                    "workers": 0, "dask": None, "faults": None, "backend": BACKEND,
                    "crazyflies": str(self.crazyflies), "mocap": self.mocap,
                    "camera": self.camera, "pause_s": self.pause_s}
        document["request_sha256"] = request_sha256(document)
        return document


def lab_order(jobs: list[TrialJob], speeds: list[float]) -> list[TrialJob]:
    """plan_jobs' trials as the lab flies them: by speed, trial index, then method."""
    methods = list(dict.fromkeys(job.method for job in jobs))
    rank = {float(v): k for k, v in enumerate(speeds)}
    return sorted(jobs, key=lambda j: (rank[j.speed_mps], j.index, methods.index(j.method)))


@contextlib.contextmanager
def _plain_ctrl_c() -> Iterator[None]:
    """Ctrl-C as KeyboardInterrupt while the drones are down (the backend's handler lands
    drones, and a prepare() would forget it had been pressed)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def pause_between(pause_s: float | None, console=None) -> Pause:
    """The operator's pause before each trial: a fixed wait with `pause_s`, else Enter on a
    terminal, else none."""
    def pause(job: TrialJob, number: int, total: int) -> None:
        text = (f"trial {number}/{total}: {job.method} at {job.speed_mps:g} m/s. Reposition "
                "the robot and set it going at that speed")
        if pause_s is not None:
            _say(console, f"{text}; flying in {pause_s:g} s")
            time.sleep(pause_s)
        elif sys.stdin is not None and sys.stdin.isatty():
            input(f"{text}, then press Enter: ")
        else:
            _say(console, f"{text} (stdin is not a terminal: no pause)")
    return pause


def _say(console, text: str) -> None:
    if console is not None:
        console.print(text, markup=False, highlight=False)


def check_lab_swarm(request: LabCampaignRequest) -> None:
    """HardwareInputError unless the swarm file is valid and declares the platform's rigid
    body (a lab campaign without it would have no landing errors)."""
    from swarmhive.hardware.swarm_file import SwarmFileError, load_swarm_file

    try:
        swarm = load_swarm_file(request.crazyflies)
    except SwarmFileError as err:
        raise HardwareInputError(str(err)) from None
    if swarm.platform is None:
        raise HardwareInputError(f"--crazyflies: {request.crazyflies} declares no platform: "
                                 "rigid body; a lab campaign scores landings against it "
                                 "(docs/hardware.md)")


def run_lab_campaign(request: LabCampaignRequest, quiet: bool = False,
                     pause: Pause | None = None,
                     on_trial: Callable[[dict, int, int], None] | None = None) -> dict:
    """Fly the campaign and write its report into `request.out`; returns results.json's
    document. `pause(job, number, total)` before each trial (default: `pause_between`);
    `on_trial(record, number, total)` after each kept one, the drones still on the pad.
    Raises Interrupted (Ctrl-C) or LabStopped (a lab fault) after writing the report of the
    trials finished; HardwareInputError before anything is written for bad input."""
    from rich.console import Console

    console = Console(stderr=True)
    check_lab_swarm(request)
    for speed in request.speeds:
        scenario_for_speed(request.scenario, speed)  # a speed it cannot fly: ScenarioError
    results: list[dict] = []
    if request.resume:  # checked by LabCampaignRequest.from_folder
        remove_stale_staging(request.out)
        finished, whole_bytes = read_trials(request.out)
        cut_torn_tail(request.out, whole_bytes)  # the next record must start its own line
        results = [public_record(r) for r in finished]
    else:
        check_out_folder(request.out, request.force)
    planned = plan_jobs(request.methods, request.speeds, request.trials, request.seed)
    jobs = lab_order(planned, request.speeds)
    done = {job_key(r) for r in results}
    todo = [(number, job) for number, job in enumerate(jobs, start=1) if job.key not in done]
    stopped: str | None = None
    interrupted = False
    if todo:
        pause = pause or pause_between(request.pause_s, None if quiet else console)
        interrupted, stopped = _fly(request, todo, len(jobs), results, pause, on_trial, quiet,
                                    console)
    if not results:
        if interrupted:
            raise Interrupted("interrupted: the drones landed; no trial finished, nothing "
                              "written")
        raise LabStopped(f"campaign stopped {stopped}; no trial finished, nothing written")
    order = {job.key: n for n, job in enumerate(planned)}
    results.sort(key=lambda r: order.get(job_key(r), len(order)))
    document = {"config": request.config(), "trials": results,
                "summary": summarise(results), "_trajectories": {}}
    with staged_report(request.out, carry=(REQUEST_FILE, TRIALS_FILE, FLIGHT_LOGS)) as staging:
        write_report(document, request.scenario, staging)
    kept = f"{len(results)} of {len(jobs)} trials kept, report in {request.out}"
    if interrupted:
        raise Interrupted(f"interrupted: the drones landed; {kept}")
    if stopped is not None:
        raise LabStopped(f"campaign stopped {stopped}; {kept}")
    if not quiet:
        print((request.out / "table.md").read_text())
        console.print(f"report written to {request.out}")
    return document


def flight_log_name(job: TrialJob) -> str:
    """The file of a lab trial's flight log in the campaign's folder."""
    return f"flight_{job.method}_{job.speed_mps:g}mps_{job.seed}.mcap"


def _fly(request: LabCampaignRequest, todo: list[tuple[int, TrialJob]], total: int,
         results: list[dict], pause: Pause, on_trial, quiet: bool, console
         ) -> tuple[bool, str | None]:
    """Fly `todo` ((number, job) pairs) on one lab connection, appending each kept trial to
    `results` and to trials.jsonl, its flight log beside them (flight_log_name); returns
    (interrupted, why it stopped early or None)."""
    from swarmhive.hardware.cli import connect_lab

    backend, scorer = connect_lab(request.scenario, request.crazyflies, request.mocap,
                                  request.camera)
    assert scorer is not None  # check_lab_swarm: the platform is declared
    try:
        # A trial's log is written beside the folder while it flies, and moved in when the
        # trial is kept: a dropped trial (Ctrl-C) leaves none, and an older report is only
        # cleared by a first kept trial.
        with scratch_folder(request.out) as scratch:
            return _fly_trials(request, todo, total, results, pause, on_trial, quiet, console,
                               backend, scorer, scratch)
    finally:
        try:
            backend.close()
        finally:
            scorer.close()


def _fly_trials(request: LabCampaignRequest, todo: list[tuple[int, TrialJob]], total: int,
                results: list[dict], pause: Pause, on_trial, quiet: bool, console, backend,
                scorer, scratch: Path) -> tuple[bool, str | None]:
    from swarmhive.hardware.cli import run_hardware_trial
    from swarmhive.hardware.link import LinkError
    from swarmhive.hardware.status import FlightStatusLine
    from swarmhive.logs.recorder import FlightLogFile
    from swarmhive.mission.interface import BackendStop

    stopped: str | None = None
    interrupted = False
    try:
        for flown, (number, job) in enumerate(todo):
            try:
                if flown > 0:
                    backend.fly_to_start()  # off the pad first: then the robot can be moved
                elif request.resume:
                    _back_at_start(backend)
                with _plain_ctrl_c():
                    pause(job, number, total)
                    backend.prepare()
            except (LinkError, BackendStop) as err:  # a lab fault, or Ctrl-C on the way back
                if str(err).startswith("interrupted"):
                    interrupted = True
                else:
                    stopped = f"before trial {number}: {err}"
                break
            status = None if quiet else FlightStatusLine(backend.batteries)
            flown_scenario = scenario_for_speed(request.scenario, job.speed_mps)
            log_file = FlightLogFile(scratch, flown_scenario, job.method,
                                     name=flight_log_name(job))
            try:
                record = run_hardware_trial(
                    backend, flown_scenario, job.method, seed=job.seed, tick_sink=log_file,
                    hardware_sink=log_file.log_hardware,
                    sinks=[] if status is None else [status], keep_open=True, scorer=scorer)
            finally:
                if status is not None:
                    status.stop()
                log = log_file.finish()
            if str(record.get("safety_stop", "")).startswith("interrupted"):
                interrupted = True  # the operator stopped it: not a trial of the campaign
                break
            record["trial_index"] = job.index
            if not results:  # the folder is made (an older report cleared) by a first trial
                clear_report(request.out)
                request.out.mkdir(parents=True, exist_ok=True)
                write_json_atomic(request.out / REQUEST_FILE, request.document(),
                                  allow_nan=True)
            if log is not None:
                os.replace(log, request.out / log.name)
            append_trial(request.out, record)
            results.append(public_record(record))
            if not quiet:
                _say(console, trial_line(record, number, total))
            if on_trial is not None:
                on_trial(record, number, total)
    except KeyboardInterrupt:
        interrupted = True
    return interrupted, stopped


def _back_at_start(backend, wait_s: float = 2.0) -> None:
    """A resumed campaign's swarm rests where its last trial left it (on the pad, or where a
    Ctrl-C landed it), unless the operator carried it back: fly it to its start positions
    unless every drone is within START_TOLERANCE_M of its own."""
    deadline = time.monotonic() + wait_s  # motion capture's first frames on a new connection
    resting = backend.resting_positions()
    while not np.all(np.isfinite(resting)) and time.monotonic() < deadline:
        time.sleep(0.05)
        resting = backend.resting_positions()
    if (np.all(np.isfinite(resting))
            and np.all(np.linalg.norm(resting - backend.starts, axis=1) < START_TOLERANCE_M)):
        return
    backend.fly_to_start(tolerance_m=START_TOLERANCE_M)


def trial_line(record: dict, number: int, total: int) -> str:
    """The operator's line after a trial: outcome, landing errors, the robot's speed as
    measured against the declared one."""
    errors = " ".join(f"{d['name']} " + ("-" if d["landing_error_m"] is None
                                         else f"{100 * d['landing_error_m']:.1f}")
                      for d in record["drones"])
    declared = record["platform_speed_mps"]
    measured = (record.get("platform_tracked") or {}).get("measured_speed_mps")
    line = (f"trial {number}/{total}: {record['method']} at {declared:g} m/s: "
            f"{record['outcome']}, landing errors (cm) {errors}; robot measured "
            + ("-" if measured is None else f"{measured:.2f} m/s"))
    if measured is not None and abs(measured - declared) > max(SPEED_CHECK_MPS,
                                                               SPEED_CHECK_FRACTION * declared):
        line += f" (declared {declared:g} m/s: check the robot's speed)"
    return line
