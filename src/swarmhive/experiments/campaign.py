"""Campaigns: every (method, speed, trial) combination, on a local process pool or on Dask.

A trial's seed depends on its speed and index, never on the method, so every method flies the
same starts and the same noise draws: the comparison is side by side. Each finished trial is
appended to `trials.jsonl` at once (flushed and synced), so a killed campaign loses only the
trials in flight and `resume` finishes it; `results.json` is written from the full set, sorted,
so it is the same whichever executor ran it and in whatever order trials finished.
"""

from __future__ import annotations

import json
import os
import traceback
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from swarmhive.config import Scenario, parse_scenario
from swarmhive.experiments.journal import TRIALS_FILE, cut_torn_tail, read_trials

WORKER_TASKS = 100  # trials a worker process runs before it is replaced


@dataclass(frozen=True)
class TrialJob:
    method: str
    speed_mps: float
    index: int
    seed: int
    faults: str | None = None  # a fault profile (experiments.fault_profiles), drawn per trial

    @property
    def key(self) -> tuple[str, float, int]:
        return (self.method, round(self.speed_mps, 6), self.seed)


def trial_seed(base_seed: int, speed_index: int, trial_index: int) -> int:
    return int(base_seed) * 1_000_000 + speed_index * 1000 + trial_index


def plan_jobs(methods: list[str], speeds: list[float], trials: int, seed: int,
              faults: str | None = None) -> list[TrialJob]:
    return [TrialJob(m, float(v), k, trial_seed(seed, si, k), faults)
            for m in methods for si, v in enumerate(speeds) for k in range(trials)]


def scenario_for_speed(scenario: Scenario, speed: float) -> Scenario:
    """The scenario with the robot at `speed`; speed 0 is the paper's static platform. A
    scenario that draws the robot's path flies every path at this speed: the speed band is
    pinned to it (a campaign's speeds are its conditions)."""
    path = scenario.robot.path
    kind = "stationary" if speed == 0 else ("line" if path.kind == "stationary" else path.kind)
    pinned: dict[str, object] = {"robot.path.speed_mps": float(speed), "robot.path.kind": kind}
    if scenario.randomize is not None and scenario.randomize.robot is not None:
        pinned["randomize.robot.speed_mps"] = (float(speed), float(speed))
    return scenario.with_overrides(**pinned)


def error_record(scenario: Scenario, job: TrialJob, message: str) -> dict:
    """The record of a trial that raised: outcome 'error', and what it raised."""
    return {
        "scenario": scenario.name, "method": job.method, "seed": job.seed,
        "platform_speed_mps": job.speed_mps, "outcome": "error",
        "drones": [{"name": d.name, "role": d.role, "landed": False, "slot_xy": [0.0, 0.0],
                    "touchdown_xy": None, "landing_error_m": None} for d in scenario.drones],
        "min_separation_m": float("nan"), "collisions": 0, "time_to_land_s": None,
        "sim_time_s": 0.0, "wall_time_s": 0.0, "error": message,
    }


def run_job(scenario_doc: dict, job: TrialJob, record_trajectory: bool = False) -> dict:
    """Run one trial in a worker. Never raises: a failure becomes an 'error' record."""
    _quiet_worker()
    scenario = parse_scenario(scenario_doc)
    kinds: list[str] = []
    try:
        from swarmhive.experiments.fault_profiles import apply_fault_profile, draw_faults
        from swarmhive.experiments.trial import TrialRecording, run_trial

        recording = TrialRecording() if record_trajectory else None
        flown = scenario_for_speed(scenario, job.speed_mps)
        if job.faults is not None:
            kinds, _ = draw_faults(job.faults, job.seed, len(flown.drones), flown.leader_index)
            flown = apply_fault_profile(flown, job.faults, job.seed)
        record = run_trial(flown, job.method, job.seed, recording=recording)
        record["trial_index"] = job.index
        record["_worker_pid"] = os.getpid()  # private (not written): which process flew it
        if job.faults is not None:
            record["faults"] = job.faults
            record["fault_kinds"] = kinds
        if recording is not None:
            t, positions, platform, yaw = recording.arrays()
            step = max(1, len(t) // 400)
            record["_trajectory"] = {"t": t[::step].tolist(),
                                     "positions": positions[::step].tolist(),
                                     "platform": platform[::step].tolist(),
                                     "platform_yaw": yaw[::step].tolist()}
        return record
    except Exception as err:  # noqa: BLE001 - a trial's failure is data, not a crash
        detail = "".join(traceback.format_exception_only(type(err), err)).strip()
        record = error_record(scenario, job, detail)
        record["trial_index"] = job.index
        try:  # what was drawn, so the trial that raised can be re-flown alone
            from swarmhive.experiments.trial import drawn_record_fields

            record.update(drawn_record_fields(scenario_for_speed(scenario, job.speed_mps),
                                              job.seed))
        except Exception:  # noqa: BLE001, S110 - the error record stands without them
            pass
        record["exception"] = detail
        record["drones_left_flying"] = 0  # the trial raised before or after flight
        if job.faults is not None:
            record["faults"] = job.faults
            record["fault_kinds"] = kinds
        return record


def _quiet_worker() -> None:
    # One trial per core: keep OpenCV and BLAS from spawning threads of their own.
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    try:
        import cv2

        cv2.setNumThreads(1)
    except ImportError:  # pragma: no cover - opencv is a dependency
        pass


def load_finished(out_dir: Path) -> list[dict]:
    """Trials already written to `trials.jsonl`; a torn last line (a kill mid-write) is skipped."""
    path = out_dir / TRIALS_FILE
    if not path.exists():
        return []
    finished = []
    for line in path.read_text().splitlines():
        try:
            finished.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return finished


def append_trial(out_dir: Path, record: dict) -> None:
    """One finished trial onto `trials.jsonl`, flushed and synced."""
    with open(out_dir / TRIALS_FILE, "a") as stream:
        stream.write(json.dumps(public_record(record), allow_nan=False,
                                default=_json_default) + "\n")
        stream.flush()
        os.fsync(stream.fileno())


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def public_record(record: dict) -> dict:
    """The record as written: private keys (`_...`) left out, a separation never measured
    (NaN) as -1."""
    clean = {k: v for k, v in record.items() if not k.startswith("_")}
    if isinstance(clean.get("min_separation_m"), float) and not np.isfinite(
            clean["min_separation_m"]):
        clean["min_separation_m"] = -1.0  # no separation measured (the trial raised)
    return clean


def job_key(record: dict) -> tuple[str, float, int]:
    return (record["method"], round(float(record["platform_speed_mps"]), 6), int(record["seed"]))


Executor = Callable[[dict, list[TrialJob], Callable[[dict], None]], None]


def run_local(scenario_doc: dict, jobs: list[TrialJob], on_done: Callable[[dict], None],
              workers: int, trajectory_keys: set,
              tasks_per_worker: int = WORKER_TASKS) -> None:
    """A process pool over `workers` cores (1: in this process).

    Workers are recycled: the jobs run in rounds of `workers x tasks_per_worker`, each on a
    fresh pool, which keeps a long campaign's native memory flat (each trial leaves ~0.1 MiB
    in a worker). Not with `max_tasks_per_child`: on CPython 3.11 a pool whose workers all
    reach it together spawns no replacements and the campaign hangs (it did at 200 trials).
    Workers exit with the campaign, whatever ends it (experiments.workers)."""
    if workers <= 1:
        for job in jobs:
            on_done(run_job(scenario_doc, job, job.key in trajectory_keys))
        return
    from swarmhive.experiments.workers import campaign_lifeline, forkserver_context, watch_campaign

    context = forkserver_context()
    per_round = workers * max(1, int(tasks_per_worker))
    lifeline_read, lifeline_write = campaign_lifeline(context)
    try:
        for start in range(0, len(jobs), per_round):
            with ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                     initializer=watch_campaign,
                                     initargs=(lifeline_read,)) as pool:
                pending = {pool.submit(run_job, scenario_doc, job, job.key in trajectory_keys)
                           for job in jobs[start:start + per_round]}
                try:
                    while pending:
                        done, pending = wait(pending, return_when=FIRST_COMPLETED)
                        for future in done:
                            on_done(future.result())
                except BaseException:
                    # Closing the lifeline stops every worker now, mid-trial: the pool's
                    # shutdown then has nothing to wait for.
                    lifeline_write.close()
                    for future in pending:
                        future.cancel()
                    pool.shutdown(wait=False, cancel_futures=True)
                    raise
    finally:
        lifeline_write.close()
        lifeline_read.close()


class CampaignInputError(ValueError):
    """A campaign request that cannot run (the CLI prints it as one line, exit 2)."""


def check_scheduler(address: str) -> None:
    """CampaignInputError unless a Dask scheduler answers at `address`."""
    _dask_client(address).close()


def _dask_client(address: str):
    from distributed import Client

    try:
        return Client(address)
    except OSError as err:  # no scheduler there: the address is the user's input
        raise CampaignInputError(f"--dask: cannot reach a scheduler at {address}: "
                                 f"{err}") from None


def run_dask(scenario_doc: dict, jobs: list[TrialJob], on_done: Callable[[dict], None],
             address: str, workers: int, trajectory_keys: set) -> None:
    """The same jobs on a Dask cluster: `address` of a scheduler, or 'local' for a LocalCluster."""
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError as err:  # pragma: no cover - depends on the cluster extra
        raise RuntimeError("--dask needs the cluster extra: pip install 'swarmhive[cluster]'"
                           ) from err
    cluster = None
    if address != "local":
        client = _dask_client(address)
    else:
        cluster = LocalCluster(n_workers=max(1, workers), threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    try:
        futures = [client.submit(run_job, scenario_doc, job, job.key in trajectory_keys,
                                 pure=False) for job in jobs]
        for future in as_completed(futures):
            on_done(future.result())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_campaign(scenario: Scenario, methods: list[str], speeds: list[float], trials: int,
                 seed: int, out_dir: Path, *, workers: int = 1, dask: str | None = None,
                 resume: bool = False, on_progress: Callable[[dict, int, int], None] | None = None,
                 trajectories: bool = True, faults: str | None = None) -> dict:
    """Run the campaign into `out_dir` and return the results document (results.json)."""
    from swarmhive.experiments.metrics import summarise

    out_dir.mkdir(parents=True, exist_ok=True)
    jobs = plan_jobs(methods, speeds, trials, seed, faults)
    finished: list[dict] = []
    if resume:  # checked by the caller (run_campaign.CampaignRequest.check_folder)
        finished, whole_bytes = read_trials(out_dir)
        cut_torn_tail(out_dir, whole_bytes)  # the next record must start its own line
    if not resume and (out_dir / TRIALS_FILE).exists():
        (out_dir / TRIALS_FILE).unlink()
    done_keys = {job_key(r) for r in finished}
    todo = [job for job in jobs if job.key not in done_keys]
    # One recorded trajectory per (method, speed), for the trajectory figures.
    trajectory_keys = {job.key for job in jobs if job.index == 0} if trajectories else set()
    results = list(finished)
    trajectories_by_key: dict[tuple, dict] = {}

    def on_done(record: dict) -> None:
        if "_trajectory" in record:
            trajectories_by_key[job_key(record)] = record["_trajectory"]
        append_trial(out_dir, record)
        results.append(public_record(record))
        if on_progress is not None:
            on_progress(record, len(results), len(jobs))

    scenario_doc = scenario.model_dump(mode="json")
    if dask is not None:
        run_dask(scenario_doc, todo, on_done, dask, workers, trajectory_keys)
    else:
        run_local(scenario_doc, todo, on_done, workers, trajectory_keys)
    order = {job.key: n for n, job in enumerate(jobs)}
    results.sort(key=lambda r: order.get(job_key(r), len(order)))
    document = {
        "config": {"scenario": scenario.name, "methods": methods, "speeds": speeds,
                   "trials": trials, "seed": seed, "faults": faults,
                   "scenario_document": scenario_doc},
        "trials": results,
        "summary": summarise(results),
    }
    document["_trajectories"] = trajectories_by_key
    return document


def expected_jobs(methods: Iterable[str], speeds: Iterable[float], trials: int) -> int:
    return len(list(methods)) * len(list(speeds)) * trials
