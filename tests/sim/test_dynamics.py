"""Rigid-body dynamics: free fall, energy and momentum, thrust and torque, ground effect."""

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.sim.dynamics import GRAVITY, RigidBodies, VehicleArrays, ground_effect_factor

DT = 1.0 / 500.0


def bodies(names=("crazyflie21",), drag=True) -> RigidBodies:
    scenario = load_scenario()
    vehicles = [scenario.vehicles[n] for n in names]
    if not drag:
        vehicles = [v.model_copy(update={"drag_coeff": (0.0, 0.0, 0.0)}) for v in vehicles]
    return RigidBodies(VehicleArrays.from_types(vehicles), DT)


def run(b: RigidBodies, commands: np.ndarray, seconds: float) -> None:
    """Hold rotor commands (4, N) rad/s for `seconds`."""
    for _ in range(int(round(seconds / DT))):
        b.step(commands)


def test_free_fall_follows_gravity_exactly():
    b = bodies(drag=False)
    b.positions[:] = [0.0, 0.0, 10.0]
    run(b, np.zeros((4, 1)), 1.0)
    # RK4 is exact for constant acceleration: only round-off remains.
    assert b.positions[0, 2] == pytest.approx(10.0 - 0.5 * GRAVITY, abs=1e-9)
    assert b.velocities[0, 2] == pytest.approx(-GRAVITY, abs=1e-9)
    np.testing.assert_allclose(b.positions[0, :2], 0.0, atol=1e-12)


def test_energy_and_angular_momentum_conserved_with_motors_off_and_no_drag():
    b = bodies(("leader262",), drag=False)
    b.positions[:] = [0.0, 0.0, 50.0]
    b.velocities[:] = [1.0, -0.5, 2.0]
    b.body_rates[:] = [3.0, -2.0, 5.0]  # a tumbling body: the gyroscopic terms matter
    inertia = b.params.inertia[0]

    def energy() -> float:
        v, w = b.velocities[0], b.body_rates[0]
        return 0.5 * b.params.mass[0] * v @ v + 0.5 * w @ (inertia * w) + \
            b.params.mass[0] * GRAVITY * b.positions[0, 2]

    def world_momentum() -> np.ndarray:
        from scipy.spatial.transform import Rotation
        return Rotation.from_quat(b.quaternions[0]).apply(inertia * b.body_rates[0])

    e0, l0 = energy(), world_momentum()
    run(b, np.zeros((4, 1)), 2.0)
    assert energy() == pytest.approx(e0, rel=1e-8)
    np.testing.assert_allclose(world_momentum(), l0, rtol=0, atol=1e-8 * np.linalg.norm(l0))
    assert np.linalg.norm(b.quaternions[0]) == pytest.approx(1.0, abs=1e-9)


def test_hover_rotor_speed_balances_weight():
    b = bodies(("crazyflie21", "leader262"))
    hover = np.repeat(b.params.hover_rotor_speed()[:, None], 4, axis=1)
    b.rotor_speeds[:] = hover
    b.positions[:, 2] = 1.0
    run(b, hover.T, 1.0)
    np.testing.assert_allclose(b.positions[:, 2], 1.0, atol=1e-9)


def test_motor_lag_is_first_order_with_its_time_constant():
    b = bodies()
    b.positions[:] = [0.0, 0.0, 100.0]
    tau = b.params.motor_tau[0]
    run(b, np.full((4, 1), 2000.0), tau)
    # After one time constant a first-order lag covers 1 - 1/e of the step.
    np.testing.assert_allclose(b.rotor_speeds, 2000.0 * (1 - np.exp(-1.0)), rtol=1e-3)


def test_yaw_torque_from_spin_direction_gives_expected_yaw_acceleration():
    b = bodies(drag=False)
    w_hi, w_lo = 2000.0, 1800.0
    speeds = np.array([[w_hi, w_lo, w_hi, w_lo]])  # rotors 0 and 2 spin the +z-torque way
    b.rotor_speeds[:] = speeds
    b.positions[:, 2] = 10.0
    run(b, speeds.T, 0.1)
    p = b.params
    yaw_acc = 2 * p.torque_coeff[0] * (w_hi**2 - w_lo**2) / p.inertia[0, 2]
    assert b.body_rates[0, 2] == pytest.approx(yaw_acc * 0.1, rel=1e-6)
    np.testing.assert_allclose(b.body_rates[0, :2], 0.0, atol=1e-9)


def test_mixed_types_in_one_swarm_match_each_type_alone():
    names = ("leader262", "crazyflie21", "crazyflie21")
    swarm = bodies(names)
    alone = [bodies((n,)) for n in names]
    rng = np.random.default_rng(3)
    for _ in range(200):
        cmd = np.repeat(swarm.params.hover_rotor_speed()[:, None], 4, 1) * (
            1 + 0.05 * rng.standard_normal((3, 4)))
        swarm.step(cmd.T)
        for i, single in enumerate(alone):
            single.step(cmd[i:i + 1].T)
    for i, single in enumerate(alone):
        np.testing.assert_allclose(swarm.state[:, i], single.state[:, 0], atol=1e-12)


def test_ground_effect_increases_thrust_near_the_surface_and_vanishes_far_away():
    radius = np.array([0.0225])
    heights = np.array([0.01, 0.02, 0.05, 0.1, 0.5, 2.0])
    factors = np.array([ground_effect_factor(np.array([h]), radius)[0] for h in heights])
    assert np.all(np.diff(factors) <= 0)  # more thrust the closer the surface
    assert factors[0] <= 1.6  # clipped where the formula diverges
    assert factors[2] == pytest.approx(1.0 / (1.0 - (0.0225 / 0.2) ** 2))  # Cheeseman-Bennett
    assert factors[-1] == pytest.approx(1.0, abs=1e-4)
    assert factors[1] > 1.05
