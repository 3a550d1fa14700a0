"""Ground effect over the pad (sim/world.py): a drone hovering just above the robot's pad feels
the pad as its ground, not the floor 0.7 m below."""

from __future__ import annotations

import numpy as np

from swarmhive.config import load_scenario
from swarmhive.mission.interface import Mode
from swarmhive.sim.world import DroneStatus, World

START = np.array([[-3.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [-1.0, 1.5, 0.0]])
PAD_Z_M = 0.70


def _hover_speeds(ground_effect: bool) -> np.ndarray:
    """Mean rotor speed (N,) rad/s: follower 1 hovering 4 cm over the pad's centre, follower 2
    at the same height 1.5 m to its side (over the floor), the leader far off."""
    scenario = load_scenario().with_overrides(**{"sim.ground_effect": ground_effect})
    world = World(scenario, np.random.default_rng(0), START, np.zeros(3))

    def hold(x: float, z: float) -> None:
        targets = np.array([[-3.0, 0.0, 1.0], [x, 0.0, z], [x, 1.5, z]])
        world.set_setpoints(np.full(3, int(Mode.POSITION)), targets, np.zeros((3, 3)),
                            np.zeros((3, 3)), np.zeros(3))

    hold(-1.0, 1.1)  # up beside the robot, then over it clear of the pad's rim, then down
    world.step_to(2.0)
    hold(0.0, 1.1)
    world.step_to(4.0)
    hold(0.0, PAD_Z_M + 0.04)
    world.step_to(8.0)
    assert np.all(world.status == DroneStatus.FLYING)
    assert abs(world.positions[1, 2] - (PAD_Z_M + 0.04)) < 0.02
    return world.rotor_speeds.mean(axis=1)


def test_hovering_just_over_the_pad_needs_less_rotor_speed_than_over_the_floor():
    with_effect = _hover_speeds(True)
    assert with_effect[1] < 0.998 * with_effect[2]  # same airframe: the pad lifts it (~0.4 %)
    without = _hover_speeds(False)
    assert abs(without[1] / without[2] - 1.0) < 0.0005, without  # the same without ground effect
