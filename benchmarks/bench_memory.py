"""Resident memory of a long fault campaign: does it stay flat over 1000 trials?

Runs `swarmhive campaign --faults mixed` as a subprocess and samples the resident set size
(RSS, from /proc via psutil) of the campaign process and of each worker every second. Prints the
RSS of each process once the first `--reference` trials are done (the reference, same run)
beside its RSS at the end and at its peak, and the growth per 100 trials of a least-squares fit
after the reference point. Also prints the campaign's fault table (faults.md).

    .venv/bin/python benchmarks/bench_memory.py --trials 1000 --workers 2 --out /tmp/mem1000
    .venv/bin/python benchmarks/bench_memory.py --trials 1000 --methods paper,predictive ...
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil


def _lines(path: Path) -> int:
    try:
        return sum(1 for _ in path.open())
    except FileNotFoundError:
        return 0


def _role(process: psutil.Process) -> str:
    try:
        command = " ".join(process.cmdline())
    except psutil.Error:
        return "worker"
    if "resource_tracker" in command:
        return "tracker"
    if "forkserver import main" in command and process.children():
        return "forkserver"
    return "worker"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=1000, help="total trials (4 speeds)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--reference", type=int, default=50, help="trials before the reference")
    parser.add_argument("--methods", default="paper", help="comma-separated, as the campaign's")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    methods = [m for m in args.methods.split(",") if m]
    per_speed = max(1, args.trials // (4 * len(methods)))
    command = [sys.executable, "-m", "swarmhive.cli", "campaign", "--faults", "mixed",
               "--methods", ",".join(methods),
               "--speeds", "0,0.5,1.0,1.5", "--trials", str(per_speed), "--workers",
               str(args.workers), "--seed", str(args.seed), "--quiet", "--out", str(args.out)]
    started = time.perf_counter()
    campaign = subprocess.Popen(command)
    parent = psutil.Process(campaign.pid)
    samples = []  # (t, trials done, pid, role, rss MiB)
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "memory.csv", "w", newline="") as stream:  # written as it goes
        writer = csv.writer(stream)
        writer.writerow(["t_s", "trials_done", "pid", "role", "rss_mib"])
        while campaign.poll() is None:
            done = _lines(args.out / "trials.jsonl")
            try:
                # Pool workers are children of the forkserver, which is the campaign's child:
                # every descendant counts; the forkserver and resource tracker are labelled.
                processes = [(parent, "campaign")] + [
                    (c, _role(c)) for c in parent.children(recursive=True)]
                for process, role in processes:
                    row = (round(time.perf_counter() - started, 1), done, process.pid, role,
                           round(process.memory_info().rss / 2**20, 2))
                    samples.append(row)
                    writer.writerow(row)
            except psutil.Error:
                pass
            stream.flush()
            time.sleep(1.0)
    wall = time.perf_counter() - started
    results = json.loads((args.out / "results.json").read_text())
    trials = results["trials"]
    print(f"{len(trials)} trials in {wall:.0f} s wall on {args.workers} workers "
          f"(exit code {campaign.returncode})")
    print("process   pid      RSS at reference (MiB)  RSS at end  peak   growth per 100 trials")
    for pid in sorted({s[2] for s in samples}):
        rows = np.array([(s[1], s[4]) for s in samples if s[2] == pid])
        role = next(s[3] for s in samples if s[2] == pid)
        after = rows[rows[:, 0] >= args.reference]
        if len(after) < 2:
            continue
        slope = np.polyfit(after[:, 0], after[:, 1], 1)[0] * 100 if np.ptp(after[:, 0]) else 0.0
        print(f"{role:9s} {pid:<8d} {after[0, 1]:10.1f} (at {int(after[0, 0])} trials)"
              f"   {after[-1, 1]:8.1f}  {rows[:, 1].max():6.1f}   {slope:+.2f} MiB")
    print((args.out / "faults.md").read_text())
    return campaign.returncode


if __name__ == "__main__":
    sys.exit(main())
