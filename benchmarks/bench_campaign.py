"""The full paper campaign (4 speeds x 10 trials, vision in the loop): wall time on 1 and on 2
worker processes, measured in the same run, and the speed-up between them.

    .venv/bin/python benchmarks/bench_campaign.py [--trials 10] [--workers 2]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from swarmhive.config import load_scenario
from swarmhive.experiments.campaign import run_campaign

SPEEDS = [0.0, 0.5, 1.0, 1.5]


def timed(workers: int, trials: int) -> tuple[float, float]:
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        document = run_campaign(load_scenario(), ["paper"], SPEEDS, trials, 0, Path(folder),
                                workers=workers, trajectories=False)
        wall = time.perf_counter() - start
    sim = sum(t["sim_time_s"] for t in document["trials"])
    return wall, sim


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    n = len(SPEEDS) * args.trials
    one, sim = timed(1, args.trials)
    many, _ = timed(args.workers, args.trials)
    print(f"paper campaign, {n} trials, {sim:.0f} s simulated in all")
    print(f"  1 worker : {one:6.1f} s wall ({sim / one:5.1f}x real time)")
    print(f"  {args.workers} workers: {many:6.1f} s wall ({sim / many:5.1f}x real time)")
    print(f"  speed-up : {one / many:.2f}x")


if __name__ == "__main__":
    main()
