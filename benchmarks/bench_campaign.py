"""Campaign throughput: the paper campaign (4 speeds x 10 trials, vision in the loop) on 1 and on
2 worker processes and on a Dask LocalCluster, in one run: wall time, trials per second and
real-time factor; beside it, where the time of one trial goes (render, detect, ground station,
physics, logging, the rest).

    .venv/bin/python benchmarks/bench_campaign.py [--trials 10] [--workers 2] [--no-dask]
        [--against SRC] [--cpu] [--breakdown-only]

--against SRC runs the same measurement with the package at SRC (another checkout's `src`
folder, e.g. the previous commit's) in a subprocess of this command, before this code's, and
prints each figure's ratio: the reference measured in the same run. --cpu times the
breakdown's parts in the process's CPU time (time.process_time), steadier than wall time on
a machine shared with other jobs (the campaigns stay in wall time: their work is in other
processes); --breakdown-only measures the breakdown alone.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

SPEEDS = [0.0, 0.5, 1.0, 1.5]
BREAKDOWN_SPEED_MPS = 1.0
clock = time.perf_counter  # of the breakdown; --cpu: time.process_time
# (part, module, class, method) timed in the breakdown. Nested calls count in the innermost
# part only: the ground station's tick is timed without the detector it never calls, the
# backend's camera frame is split into render and detect, and "other" is what is left (the
# backend's per-frame glue, the flight loop, the scoring).
TIMED = [
    ("render", "swarmhive.sim.render", "FrameRenderer", "render"),
    ("detect", "swarmhive.vision.tracker", "LeaderTracker", "process"),
    ("ground station", "swarmhive.mission.ground_station", "GroundStation", "tick"),
    ("physics", "swarmhive.sim.world", "World", "step_to"),
    ("logging", "swarmhive.logs.recorder", "GroundStationRecorder", "__call__"),
    ("logging", "swarmhive.logs.flight_log", "FlightLog", "log_camera_frame"),
]


def timed_campaign(workers: int, trials: int, dask: bool) -> tuple[float, float, int]:
    """(wall s, simulated s, trials) of the paper campaign without trajectory figures."""
    from swarmhive.config import load_scenario
    from swarmhive.experiments.campaign import run_campaign

    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        document = run_campaign(load_scenario(), ["paper"], SPEEDS, trials, 0, Path(folder),
                                workers=workers, dask="local" if dask else None,
                                trajectories=False)
        wall = time.perf_counter() - start
    return wall, sum(t["sim_time_s"] for t in document["trials"]), len(document["trials"])


def trial_breakdown(method: str, seed: int) -> dict[str, float]:
    """Seconds per part of one trial flown as `swarmhive fly` flies it (with its flight log),
    by wrapping the methods of TIMED with a timer in this process only."""
    import importlib

    from swarmhive.config import load_scenario
    from swarmhive.experiments.campaign import scenario_for_speed
    from swarmhive.experiments.fly import CAMERA_LOG_EVERY
    from swarmhive.experiments.trial import run_trial
    from swarmhive.logs.flight_log import FlightLog

    spent: dict[str, float] = defaultdict(float)
    stack: list[float] = []  # time already counted by inner parts, one entry per open call

    def wrap(part, original):
        def timed(*args, **kwargs):
            stack.append(0.0)
            start = clock()
            try:
                return original(*args, **kwargs)
            finally:
                total = clock() - start
                inner = stack.pop()
                spent[part] += total - inner
                if stack:
                    stack[-1] += total
        return timed

    originals = []
    for part, module, cls_name, method_name in TIMED:
        cls = getattr(importlib.import_module(module), cls_name)
        originals.append((cls, method_name, getattr(cls, method_name)))
        setattr(cls, method_name, wrap(part, getattr(cls, method_name)))
    try:
        scenario = scenario_for_speed(load_scenario(), BREAKDOWN_SPEED_MPS)
        with tempfile.TemporaryDirectory() as folder:
            names = [d.name for d in scenario.drones]
            start = clock()
            with FlightLog(Path(folder) / "flight.mcap", names,
                           camera_every_n=CAMERA_LOG_EVERY) as log:
                record = run_trial(scenario, method, seed, flight_log=log)
            wall = clock() - start
    finally:
        for cls, method_name, original in originals:
            setattr(cls, method_name, original)
    parts = dict(spent)
    parts["other"] = wall - sum(spent.values())
    parts["_wall"], parts["_sim"] = wall, record["sim_time_s"]
    return parts


def measure(trials: int, workers: int, dask: bool, campaigns: bool = True) -> dict:
    figures: dict = {"breakdown": {m: trial_breakdown(m, 0) for m in ("paper", "predictive")}}
    runs = [("1 worker", 1, False), (f"{workers} workers", workers, False)] if campaigns else []
    if dask and campaigns:
        runs.append((f"Dask LocalCluster, {workers} workers", workers, True))
    for label, count, on_dask in runs:
        wall, sim, n = timed_campaign(count, trials, on_dask)
        figures[label] = {"wall_s": wall, "sim_s": sim, "trials": n}
    return figures


def report(figures: dict, reference: dict | None) -> None:
    def ratio(key, value, ref_value):
        return f"  ({ref_value / value:4.2f}x faster than the reference)" if reference else ""

    for method, parts in figures["breakdown"].items():
        wall, sim = parts["_wall"], parts["_sim"]
        ref = reference["breakdown"][method] if reference else None
        kind = "CPU" if clock is time.process_time else "wall"
        print(f"one {method} trial at {BREAKDOWN_SPEED_MPS} m/s, seed 0: {wall:.2f} s {kind} for "
              f"{sim:.2f} s simulated ({sim / wall:.1f}x real time)"
              + (f", reference {ref['_wall']:.2f} s: {ref['_wall'] / wall:.2f}x" if ref else ""))
        for part in ("render", "detect", "ground station", "physics", "logging", "other"):
            value = parts.get(part, 0.0)
            line = f"  {part:<15}{value:6.2f} s {100 * value / wall:4.0f} %"
            if ref:
                line += f"   reference {ref.get(part, 0.0):6.2f} s"
            print(line)
    for label, run in figures.items():
        if label == "breakdown":
            continue
        wall, sim, n = run["wall_s"], run["sim_s"], run["trials"]
        line = (f"paper campaign, {label:<30}: {n} trials in {wall:6.1f} s, {n / wall:5.2f} "
                f"trials/s, {sim / wall:5.1f}x real time")
        if reference and label in reference:
            line += ratio(label, wall, reference[label]["wall_s"])
        print(line)
    if "1 worker" not in figures:
        return
    one, many = figures["1 worker"]["wall_s"], [r for k, r in figures.items()
                                                if k.endswith(" workers")][0]["wall_s"]
    print(f"speed-up of the workers over 1 worker: {one / many:.2f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=10, help="per speed")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--no-dask", action="store_true", help="skip the Dask LocalCluster run")
    parser.add_argument("--against", type=Path, help="a package source folder to compare with")
    parser.add_argument("--cpu", action="store_true", help="the breakdown in CPU time")
    parser.add_argument("--breakdown-only", action="store_true", help="no campaign runs")
    parser.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    global clock
    if args.cpu:
        clock = time.process_time
    flags = ([f for f, on in (("--no-dask", args.no_dask), ("--cpu", args.cpu),
                              ("--breakdown-only", args.breakdown_only)) if on])
    reference = None
    if args.against is not None:
        command = [sys.executable, __file__, "--json", "--trials", str(args.trials),
                   "--workers", str(args.workers), *flags]
        env = dict(os.environ, PYTHONPATH=str(args.against.resolve()))
        done = subprocess.run(command, env=env, check=True, capture_output=True, text=True)
        reference = json.loads(done.stdout.splitlines()[-1])
        print(f"reference: the package at {args.against}, measured first in this run")
    figures = measure(args.trials, args.workers, not args.no_dask, not args.breakdown_only)
    if args.json:
        print(json.dumps(figures))
        return
    report(figures, reference)


if __name__ == "__main__":
    main()
