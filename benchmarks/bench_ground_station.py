"""The ground station's tick alone, this code beside another source tree's, on the same recorded
observations, with every command compared bit for bit.

Run: .venv/bin/python benchmarks/bench_ground_station.py --against SRC [--rounds 8]
        [--cases paper:1.0:0 paper:1.0:1 predictive:1.5:1]

Each case is METHOD:SPEED:SEED on the paper's scenario. Its trial is flown once by this code
(`run_trial`, vision in the loop) while every `Observations` the ground station receives is
recorded; then fresh processes of each code, alternating, `--rounds` times (the order swapped
every round), feed the recorded observations to a new `GroundStation` three times over and
time each `tick` in CPU time. Printed per case: each code's smallest median tick, the ratio of
those, and the median and range of the per-round ratios: on a machine shared with other jobs
a single round's ratio is noise, the spread says how much. The commands (modes, setpoints,
yaws) and phase changes of both codes are hashed: the last line says whether they were
identical, the exit status is 1 when not. Both codes must read the recorded observations (the
mission interface's dataclasses and the scenario's config unchanged between them).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import pickle
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

OWN_SRC = Path(__file__).resolve().parents[1] / "src"
DEFAULT_CASES = ["paper:1.0:0", "paper:1.0:1", "predictive:1.5:1"]
PASSES = 3  # replays of a case in one process; its smallest median tick counts


def record(cases: list[str], path: Path) -> None:
    """Fly each case once, recording the ground station's observations, into `path`."""
    import copy

    from swarmhive.config import load_scenario
    from swarmhive.experiments.campaign import scenario_for_speed
    from swarmhive.experiments.trial import run_trial
    from swarmhive.mission.ground_station import GroundStation

    recorded = []
    original = GroundStation.tick
    for case in cases:
        method, speed, seed = case.split(":")
        observations: list = []

        def recording(self, obs, observations=observations):
            observations.append(copy.deepcopy(obs))
            return original(self, obs)

        scenario = scenario_for_speed(load_scenario(), float(speed))
        GroundStation.tick = recording  # type: ignore[method-assign]
        try:
            run_trial(scenario, method, int(seed))
        finally:
            GroundStation.tick = original  # type: ignore[method-assign]
        recorded.append((case, method, scenario.ground_station, observations))
    path.write_bytes(pickle.dumps(recorded))


def replay(path: Path) -> dict:
    """{case: smallest median tick s}, and "digest": the hash of every command and phase."""
    import numpy as np

    from swarmhive.mission.ground_station import GroundStation

    digest = hashlib.sha256()
    figures: dict[str, object] = {}
    for case, method, config, observations in pickle.loads(path.read_bytes()):
        best = float("inf")
        for _ in range(PASSES):
            gs, times, commands = GroundStation(config, method), [], []
            for obs in observations:
                start = time.process_time()
                commands.append(gs.tick(obs))
                times.append(time.process_time() - start)
            best = min(best, float(np.median(times)))
        for c in commands:
            for a in (c.modes, c.positions, c.velocities, c.accelerations, c.yaws):
                digest.update(np.ascontiguousarray(a).tobytes())
        digest.update(repr([(p.t, p.phase, p.reason) for p in gs.log.phases]).encode())
        figures[case] = best
    figures["digest"] = digest.hexdigest()
    return figures


def _in_subprocess(src: Path, *args: str) -> str:
    env = dict(os.environ, PYTHONPATH=str(src.resolve()))
    done = subprocess.run([sys.executable, __file__, *args], env=env, check=True,
                          capture_output=True, text=True)
    return done.stdout.splitlines()[-1] if done.stdout else ""


def compare(against: Path, rounds: int, cases: list[str]) -> bool:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "observations.pkl"
        _in_subprocess(OWN_SRC, "--record", str(path), "--cases", *cases)
        runs: dict[str, list[dict]] = {"ours": [], "theirs": []}
        for round_ in range(rounds):
            order = [("theirs", against), ("ours", OWN_SRC)]
            for label, src in order[::-1] if round_ % 2 else order:
                runs[label].append(json.loads(_in_subprocess(src, "--replay", str(path))))
    print(f"reference: the package at {against}; {rounds} rounds, alternating processes, "
          f"CPU time; the observations recorded by this code")
    print(f"{'case':>18} {'this code':>12} {'reference':>12} {'ratio':>7} {'per round':>18}")
    for case in cases:
        ours = [r[case] for r in runs["ours"]]
        theirs = [r[case] for r in runs["theirs"]]
        each = [t / o for t, o in zip(theirs, ours, strict=True)]
        print(f"{case:>18} {min(ours) * 1e3:>9.3f} ms {min(theirs) * 1e3:>9.3f} ms "
              f"{min(theirs) / min(ours):>6.2f}x {statistics.median(each):>6.2f}x "
              f"({min(each):.2f}-{max(each):.2f})")
    same = len({r["digest"] for r in runs["ours"] + runs["theirs"]}) == 1
    print("every command and phase identical" if same else "COMMANDS DIFFER between the codes")
    return same


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", type=Path, help="a package source folder to compare with")
    parser.add_argument("--rounds", type=int, default=8, help="runs of each code")
    parser.add_argument("--cases", nargs="+", default=DEFAULT_CASES,
                        help="METHOD:SPEED:SEED, the paper's scenario")
    parser.add_argument("--record", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--replay", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.record is not None:
        record(args.cases, args.record)
    elif args.replay is not None:
        print(json.dumps(replay(args.replay)))
    elif args.against is None:
        parser.error("--against SRC is required: the ratio is the figure")
    else:
        sys.exit(0 if compare(args.against, args.rounds, args.cases) else 1)


if __name__ == "__main__":
    main()
