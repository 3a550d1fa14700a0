"""One trial's CPU time beside another source tree's, and whether both give the same trial.json.

Run: .venv/bin/python benchmarks/bench_trial.py --against SRC [--rounds 2]
        [--cases paper:paper:1.0:0,1,2 paper:predictive:1.5:0,1,3 swarm10:paper:1.0:0,1]

Each case is SCENARIO:METHOD:SPEED:SEEDS (the robot at SPEED m/s, as `--speed` and a
campaign's speeds set it), flown as `swarmhive campaign` flies a trial (`run_trial`, no
flight log, no figure). The trials of every case are flown by
this code and by the package at SRC (e.g. the previous commit's `src`, from `git archive`) in
alternating fresh processes, `--rounds` times each; the CPU time (time.process_time) of each
trial is its smallest over the rounds, and the records (trial.json's fields) are compared
whole, but for wall_time_s: the same results is the bar a speed-up must meet. On a machine
shared with other jobs the CPU time is the steadier figure; the ratio is what to read.
The last line says whether every record was identical; the exit status is 1 when one was not.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

OWN_SRC = Path(__file__).resolve().parents[1] / "src"
DEFAULT_CASES = ["paper:paper:1.0:0,1,2", "paper:predictive:1.5:0,1,3", "swarm10:paper:1.0:0,1"]
WALL_FIELDS = ("wall_time_s",)


def fly_case(scenario_name: str, method: str, speed_mps: float, seeds: list[int]) -> dict:
    """{seed: {"record": trial.json's fields less wall time, "cpu_s": CPU time}}."""
    from swarmhive.config import load_scenario
    from swarmhive.experiments.campaign import scenario_for_speed
    from swarmhive.experiments.trial import run_trial

    scenario = scenario_for_speed(load_scenario(scenario_name), speed_mps)
    out = {}
    for seed in seeds:
        start = time.process_time()
        record = run_trial(scenario, method, seed)
        cpu = time.process_time() - start
        out[str(seed)] = {"record": {k: v for k, v in record.items() if k not in WALL_FIELDS},
                          "cpu_s": cpu}
    return out


def _case_in_subprocess(src: Path, case: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src.resolve()))
    done = subprocess.run([sys.executable, __file__, "--json", case], env=env, check=True,
                          capture_output=True, text=True)
    return json.loads(done.stdout.splitlines()[-1])


def compare(against: Path, cases: list[str], rounds: int) -> bool:
    print(f"reference: the package at {against}; {rounds} rounds, alternating processes, "
          "each trial's smallest CPU time")
    print(f"{'case':<28} {'this code':>10} {'reference':>10} {'ratio':>7}  trial.json")
    identical_all = True
    totals = [0.0, 0.0]
    for case in cases:
        ours: dict = {}
        theirs: dict = {}
        for _ in range(rounds):
            for store, src in ((theirs, against), (ours, OWN_SRC)):
                for seed, trial in _case_in_subprocess(src, case).items():
                    best = store.setdefault(seed, trial)
                    best["cpu_s"] = min(best["cpu_s"], trial["cpu_s"])
                    if best["record"] != trial["record"]:
                        raise SystemExit(f"{case} seed {seed}: not the same record twice in "
                                         f"one code ({src})")
        new = sum(t["cpu_s"] for t in ours.values())
        old = sum(t["cpu_s"] for t in theirs.values())
        totals[0] += new
        totals[1] += old
        same = all(ours[s]["record"] == theirs[s]["record"] for s in ours)
        identical_all &= same
        print(f"{case:<28} {new:>8.2f} s {old:>8.2f} s {old / new:>6.2f}x  "
              f"{'identical' if same else 'DIFFERENT'}")
        if not same:
            for seed in ours:
                for key, value in ours[seed]["record"].items():
                    if theirs[seed]["record"].get(key) != value:
                        print(f"  seed {seed}: {key} differs")
    print(f"{'all':<28} {totals[0]:>8.2f} s {totals[1]:>8.2f} s "
          f"{totals[1] / totals[0]:>6.2f}x  "
          f"{'every record identical' if identical_all else 'SOME RECORDS DIFFER'}")
    return identical_all


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", type=Path, help="a package source folder to compare with")
    parser.add_argument("--rounds", type=int, default=2, help="runs of each code")
    parser.add_argument("--cases", nargs="+", default=DEFAULT_CASES,
                        help="SCENARIO:METHOD:SPEED:SEED,SEED,...")
    parser.add_argument("--json", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.json is not None:
        scenario, method, speed, seeds = args.json.split(":")
        print(json.dumps(fly_case(scenario, method, float(speed),
                                  [int(s) for s in seeds.split(",")]), default=str))
        return
    if args.against is None:
        parser.error("--against SRC is required: the reference to compare with")
    sys.exit(0 if compare(args.against, args.cases, args.rounds) else 1)


if __name__ == "__main__":
    main()
