"""Simulator throughput: drone-steps per second at 500 Hz with the onboard controller.

Prints, for N = 3 (the paper's swarm), 10 and 100 drones hovering in the World (controller,
RK4 dynamics, contact checks, pair distances, 100 Hz mocap), the drone-steps per second, the
real-time factor, and the ratio to rotorpy's single-drone Multirotor + SE3Control measured in
the same run (absolute times drift on shared machines; the ratio is the figure to compare).
Each figure is the best of three runs.

    .venv/bin/python benchmarks/bench_sim.py [--seconds 10]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from swarmhive.config import load_scenario, parse_scenario
from swarmhive.mission.interface import Mode
from swarmhive.sim.world import World


def scenario_with(n: int):
    base = load_scenario()
    if n == len(base.drones):
        return base
    document = base.model_dump(mode="python")
    document["drones"] = [{"name": "leader", "role": "leader", "vehicle": "leader262"}] + [
        {"name": f"follower_{k}", "role": "follower", "vehicle": "crazyflie21"}
        for k in range(1, n)]
    # A pad with a slot for every drone (the drones hover far from it: timing is unaffected).
    side = int(np.ceil(np.sqrt(n)))
    document["pad"]["slots_xy"] = [(0.3 * (k // side), 0.3 * (k % side)) for k in range(n)]
    document["pad"]["radius_m"] = 0.3 * side * 1.5 + 0.5
    document["robot"]["body_radius_m"] = document["pad"]["radius_m"]
    return parse_scenario(document)


def world_steps_per_second(n: int, sim_seconds: float) -> float:
    scenario = scenario_with(n)
    side = int(np.ceil(np.sqrt(n)))
    grid = np.array([[-3.0 - 0.5 * (k // side), 0.5 * (k % side), 0.0] for k in range(n)])
    world = World(scenario, np.random.default_rng(0), grid, np.zeros(n))
    world.set_setpoints(np.full(n, int(Mode.POSITION)), grid + [0.0, 0.0, 1.5],
                        np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n))
    world.step_to(3.0)  # take off first: the timed part is flight
    steps = int(round(sim_seconds / world.dt))
    start = time.perf_counter()
    world.step_to(world.t + sim_seconds)
    elapsed = time.perf_counter() - start
    world.pop_mocap()
    return steps / elapsed


def rotorpy_steps_per_second(steps: int) -> float:
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor

    vehicle = Multirotor(quad_params)
    controller = SE3Control(quad_params)
    state = dict(vehicle.initial_state)
    flat = {"x": np.array([0.0, 0.0, 0.0]), "x_dot": np.zeros(3), "x_ddot": np.zeros(3),
            "x_dddot": np.zeros(3), "x_ddddot": np.zeros(3), "yaw": 0.0, "yaw_dot": 0.0,
            "yaw_ddot": 0.0}
    dt = 1.0 / 500.0
    start = time.perf_counter()
    for k in range(steps):
        control = controller.update(k * dt, state, flat)
        state = vehicle.step(state, control, dt)
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds timed")
    parser.add_argument("--rotorpy-steps", type=int, default=2000)
    args = parser.parse_args()
    # Best of three runs each: the machine is shared, the best run is the least disturbed one.
    reference = max(rotorpy_steps_per_second(args.rotorpy_steps) for _ in range(3))
    print(f"rotorpy Multirotor + SE3Control, 1 drone: {reference:10.0f} drone-steps/s "
          f"({reference / 500.0:.2f}x real time)")
    for n in (3, 10, 100):
        seconds = args.seconds if n < 100 else args.seconds / 2
        steps = max(world_steps_per_second(n, seconds) for _ in range(3))
        print(f"World N={n:3d}: {steps:8.0f} steps/s = {steps * n:10.0f} drone-steps/s, "
              f"{steps / 500.0:6.1f}x real time, {1e6 / steps:6.1f} us/step, "
              f"{steps * n / reference:7.1f}x rotorpy")


if __name__ == "__main__":
    main()
