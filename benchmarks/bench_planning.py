"""One planner tick (formation goals + APF step) for N = 3, 10, 100, 1000 drones, each beside a
plain-Python loop over pairs computing the same field, measured in the same run.

Run: .venv/bin/python benchmarks/bench_planning.py [--against SRC] [--rounds 3] [--cpu]
Targets (issues 4 and 17): N = 100 <= 0.5 ms, N = 1000 <= 20 ms per tick; and the ground
station's whole tick at N = 3 (the paper's swarm, one trial with vision in the loop) <= 0.25 ms.

--against SRC measures the same ticks with the package at SRC (another checkout's `src` folder,
e.g. the previous commit's from `git archive HEAD src`) in alternating subprocesses of this
command, `--rounds` times each, and prints each code's smallest median tick and the ratio: the
reference measured in the same run, on the same (possibly loaded) machine. --cpu times each tick
in the process's CPU time (time.process_time) instead of wall time: on a machine shared with
other jobs, the wall time also counts the waits for a core.

The swarm flies from a lattice toward a disc formation (slots 0.22 m apart, so at the end nearly
every neighbour is inside the radius of influence); see `measure`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from swarmhive.config import PlannerSpec
from swarmhive.planning import ApfPlanner, formation_goals, pad_slots

SIZES = (3, 10, 100, 1000)
OWN_SRC = Path(__file__).resolve().parents[1] / "src"
clock = time.perf_counter  # --cpu: time.process_time
TICKS = 150  # 3 s of flight at 50 Hz


def python_loop_force(positions, goals, radii, spec: PlannerSpec) -> list:
    """The reference: eq. 5 pair by pair in plain Python (spherical metric, one d0)."""
    n = len(positions)
    force = [[-2 * spec.xi * (positions[i][k] - goals[i][k]) for k in range(3)] for i in range(n)]
    for i in range(n):
        for j in range(i + 1, n):
            d = [positions[i][k] - positions[j][k] for k in range(3)]
            dist = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
            rho = max(dist - radii[i] - radii[j], 1e-3)
            if rho <= spec.d0_m:
                mag = spec.eta * (1 / rho - 1 / spec.d0_m) / rho**2 / dist
                for k in range(3):
                    force[i][k] += mag * d[k]
                    force[j][k] -= mag * d[k]
    return force


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def measure(n: int, spec: PlannerSpec, rng: np.random.Generator,
            loop: bool = True) -> tuple[int, float, float]:
    """(pairs within d0 at the end, median planner tick s, Python-loop force s; nan without
    `loop`) for n drones.

    The swarm starts as a jittered lattice (0.5 m) 1.5 m behind its formation and flies in as
    ideal points for `TICKS` ticks at 50 Hz; every tick (formation goals + planner step) is
    timed, and the Python loop is timed on the final, most crowded state."""
    radii = np.full(n, 0.07)
    radii[0] = 0.12
    slots = pad_slots(n, "delta" if n == 3 else "disc", 0.22, 100.0, radii)
    leader_goal, heading, dt = np.array([0.0, 0.0, 1.0]), 0.3, 0.02
    side = int(np.ceil(n ** (1 / 3)))
    lattice = np.stack(np.meshgrid(*[np.arange(side)] * 3, indexing="ij"), -1).reshape(-1, 3)
    positions = lattice[:n] * 0.5 + rng.uniform(-0.05, 0.05, (n, 3))
    positions += leader_goal - [1.5 + positions[:, 0].max(), positions[:, 1].mean(), 0.0]
    planner = ApfPlanner(spec, radii)
    times = []
    for _ in range(TICKS):
        start = clock()
        goals = formation_goals(leader_goal, heading, slots, 0)
        out = planner.step(positions, goals, dt)
        times.append(clock() - start)
        positions = positions + out.velocity * dt
    args = (positions.tolist(), goals.tolist(), radii.tolist(), spec)
    t_loop = (_median_time(lambda: python_loop_force(*args), 10 if n <= 100 else 1) if loop
              else math.nan)
    d = np.linalg.norm(positions[:, None] - positions[None], axis=2) - radii[:, None] - radii
    return int(np.triu(d <= spec.d0_m, 1).sum()), float(np.median(times[5:])), t_loop


def ground_station_tick(method: str = "paper", speed_mps: float = 1.0, seed: int = 0) -> float:
    """Median s of GroundStation.tick (ingest, estimator, phases, planner) over one trial of
    the paper's scenario (N = 3), vision in the loop, flown without a flight log."""
    from swarmhive.config import load_scenario
    from swarmhive.experiments.campaign import scenario_for_speed
    from swarmhive.experiments.trial import run_trial
    from swarmhive.mission.ground_station import GroundStation

    times: list[float] = []
    original = GroundStation.tick

    def timed(self, obs):
        start = clock()
        try:
            return original(self, obs)
        finally:
            times.append(clock() - start)

    GroundStation.tick = timed  # type: ignore[method-assign]
    try:
        run_trial(scenario_for_speed(load_scenario(), speed_mps), method, seed)
    finally:
        GroundStation.tick = original  # type: ignore[method-assign]
    return float(np.median(times))


GROUND_STATION = "ground station, N = 3"


def _ticks_in_subprocess(src: Path, cpu: bool) -> dict:
    """{N: median tick s} of `measure`, in a fresh process importing the package at src."""
    env = dict(os.environ, PYTHONPATH=str(src.resolve()))
    command = [sys.executable, __file__, "--json"] + (["--cpu"] if cpu else [])
    done = subprocess.run(command, env=env, check=True,
                          capture_output=True, text=True)
    return {(n if n == GROUND_STATION else int(n)): t
            for n, t in json.loads(done.stdout.splitlines()[-1]).items()}


def compare(against: Path, rounds: int, cpu: bool) -> None:
    """This code's ticks beside the package's at `against`, alternating processes."""
    rows: list[int | str] = [*SIZES, GROUND_STATION]
    ours: dict[int | str, list[float]] = {n: [] for n in rows}
    theirs: dict[int | str, list[float]] = {n: [] for n in rows}
    for _ in range(rounds):
        for store, src in ((theirs, against), (ours, OWN_SRC)):
            for n, t in _ticks_in_subprocess(src, cpu).items():
                store[n].append(t)
    print(f"reference: the package at {against}; {rounds} rounds, alternating processes, "
          f"the smallest median tick of each ({'CPU' if cpu else 'wall'} time)")
    print(f"{'planner tick':>21} {'this code':>12} {'reference':>12} {'ratio':>7}")
    for n in rows:
        new, old = min(ours[n]), min(theirs[n])
        label = n if n == GROUND_STATION else f"N = {n}"
        print(f"{label:>21} {new * 1e3:>9.3f} ms {old * 1e3:>9.3f} ms {old / new:>6.2f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", type=Path, help="a package source folder to compare with")
    parser.add_argument("--rounds", type=int, default=3, help="with --against: runs of each")
    parser.add_argument("--cpu", action="store_true", help="time ticks in CPU time, not wall")
    parser.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    global clock
    if args.cpu:
        clock = time.process_time
    if args.against is not None:
        compare(args.against, args.rounds, args.cpu)
        return
    spec = PlannerSpec()
    rng = np.random.default_rng(0)
    if args.json:
        figures: dict[int | str, float] = {n: measure(n, spec, rng, loop=False)[1] for n in SIZES}
        figures[GROUND_STATION] = ground_station_tick()
        print(json.dumps(figures))
        return
    print(f"{'N':>5} {'pairs in d0':>11} {'planner tick':>13} {'python loop':>12} {'speed-up':>9}")
    for n in SIZES:
        close, t_tick, t_loop = measure(n, spec, rng)
        print(f"{n:>5} {close:>11} {t_tick * 1e3:>10.3f} ms {t_loop * 1e3:>9.3f} ms "
              f"{t_loop / t_tick:>8.1f}x")
    print(f"{GROUND_STATION}: {ground_station_tick() * 1e3:.3f} ms per tick (paper, 1 m/s, seed 0)")


if __name__ == "__main__":
    main()
