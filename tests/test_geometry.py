"""Attitude helpers against the simulator's physics and scipy's rotations."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from swarmhive.config import load_scenario
from swarmhive.geometry import STANDARD_GRAVITY_MPS2, tilt_accelerations
from swarmhive.mission.interface import Mode
from swarmhive.sim.world import DroneStatus, World


def test_tilt_acceleration_is_g_tan_tilt_along_the_lean_and_nothing_when_level_or_upset():
    lean = Rotation.from_euler("ZYX", [0.5, 0.3, 0.0])  # yawed 0.5 rad, pitched 0.3 nose down
    level, upside_down = [0.0, 0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 0.0]
    out = tilt_accelerations(np.array([lean.as_quat(), level, upside_down]))
    expected = STANDARD_GRAVITY_MPS2 * np.tan(0.3) * np.array([np.cos(0.5), np.sin(0.5)])
    np.testing.assert_allclose(out[0, :2], expected, rtol=1e-12)
    assert out[0, 2] == 0.0
    assert np.all(out[1:] == 0.0)  # level: no push; upside down: no thrust to count


def test_a_drone_held_at_a_tilt_accelerates_as_its_attitude_says():
    # The simulator's physics (rotors, attitude loop, no drag) flying a tilt setpoint at a
    # held height: the velocity it gains is what the attitude, as motion capture sees it, says.
    scenario = load_scenario().with_overrides(**{
        "robot.path.kind": "stationary", "wind": {},
        "vehicles.crazyflie21.drag_coeff": [0.0, 0.0, 0.0],
        "vehicles.leader262.drag_coeff": [0.0, 0.0, 0.0]})
    start = np.array([[-4.0, 0.0, 0.0], [-5.0, 1.0, 0.0], [-5.0, -1.0, 0.0]])
    world = World(scenario, np.random.default_rng(0), start, np.zeros(3))
    n = world.n
    hold = start + [0.0, 0.0, 1.0]
    world.set_setpoints(np.full(n, int(Mode.POSITION)), hold, np.zeros((n, 3)),
                        np.zeros((n, 3)), np.zeros(n))
    world.step_to(4.0)
    assert (world.status == DroneStatus.FLYING).all()
    tilt = np.array([[1.2, -0.7, 0.0], [-2.0, 0.5, 0.0], [0.4, 1.5, 0.0]])
    world.set_setpoints(np.full(n, int(Mode.ATTITUDE)), hold, np.zeros((n, 3)), tilt,
                        np.zeros(n))
    world.step_to(4.5)  # the attitude settled
    v0, read = world.velocities.copy(), tilt_accelerations(world.quaternions)
    world.step_to(4.7)
    gained = (world.velocities - v0)[:, :2] / 0.2
    np.testing.assert_allclose(read[:, :2], tilt[:, :2], atol=0.08)
    np.testing.assert_allclose(gained, read[:, :2], atol=0.1)
    assert pytest.approx(0.0, abs=1e-12) == float(np.abs(read[:, 2]).max())
