"""Our rigid-body model against rotorpy's Multirotor, fed the same rotor-speed commands.

rotorpy is configured with our Crazyflie parameters, its aerodynamic extras (parasitic drag,
rotor drag, flapping, translational lift) off (`aero=False`) and ground contact off; ours runs
without drag and ground effect. rotorpy integrates each step with solve_ivp (RK45, tolerances
tightened here), ours with RK4 at 500 Hz and the exact motor-lag solution. Rotor order: ours are
at 45, 135, 225, 315 degrees; rotorpy's r1..r4 at 45, -45, -135, 135 degrees.
"""

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.sim.dynamics import RigidBodies, VehicleArrays

multirotor = pytest.importorskip("rotorpy.vehicles.multirotor")

DT = 1.0 / 500.0
OURS_TO_ROTORPY = [0, 3, 2, 1]  # rotorpy rotor k is our rotor OURS_TO_ROTORPY[k]


def rotorpy_params(vehicle) -> dict:
    d = vehicle.arm_length_m / np.sqrt(2.0)
    ixx, iyy, izz = vehicle.inertia_kgm2
    return {
        "mass": vehicle.mass_kg, "Ixx": ixx, "Iyy": iyy, "Izz": izz,
        "Ixy": 0.0, "Iyz": 0.0, "Ixz": 0.0, "num_rotors": 4,
        "rotor_pos": {"r1": np.array([d, d, 0.0]), "r2": np.array([d, -d, 0.0]),
                      "r3": np.array([-d, -d, 0.0]), "r4": np.array([-d, d, 0.0])},
        "rotor_directions": np.array([1, -1, 1, -1]), "rI": np.zeros(3),
        "c_Dx": 0.0, "c_Dy": 0.0, "c_Dz": 0.0,
        "k_eta": vehicle.thrust_coeff, "k_m": vehicle.torque_coeff,
        "k_d": 0.0, "k_z": 0.0, "k_h": 0.0, "k_flap": 0.0,
        "tau_m": vehicle.motor_time_constant_s,
        "rotor_speed_min": vehicle.rotor_speed_min_rad_s,
        "rotor_speed_max": vehicle.rotor_speed_max_rad_s, "motor_noise_std": 0.0,
        "k_w": 1.0, "k_v": 10.0, "kp_att": 300.0, "kd_att": 50.0,
    }


def test_same_rotor_inputs_give_the_same_trajectory_as_rotorpy():
    vehicle = load_scenario().vehicles["crazyflie21"].model_copy(
        update={"drag_coeff": (0.0, 0.0, 0.0)})
    params = VehicleArrays.from_types([vehicle])
    ours = RigidBodies(params, DT)
    hover = float(params.hover_rotor_speed()[0])
    ours.positions[:] = [0.0, 0.0, 1.0]
    ours.rotor_speeds[:] = hover
    reference = multirotor.Multirotor(
        rotorpy_params(vehicle), control_abstraction="cmd_motor_speeds", aero=False,
        enable_ground=False, integrator_kwargs={"method": "RK45", "rtol": 1e-10, "atol": 1e-10},
        initial_state={"x": np.array([0.0, 0.0, 1.0]), "v": np.zeros(3),
                       "q": np.array([0.0, 0.0, 0.0, 1.0]), "w": np.zeros(3),
                       "wind": np.zeros(3), "rotor_speeds": np.full(4, hover)})
    state = dict(reference.initial_state)
    t = np.arange(400) * DT
    # Rich excitation: climb, roll, pitch and yaw at once, with rotor speeds that differ.
    commands = hover * (1.0 + np.column_stack([
        0.05 + 0.02 * np.sin(7 * t), 0.03 * np.sin(5 * t + 1), 0.04 * np.cos(3 * t),
        -0.02 * np.sin(11 * t)]))
    for cmd in commands:
        ours.step(cmd[:, None])
        state = reference.step(state, {"cmd_motor_speeds": cmd[OURS_TO_ROTORPY]}, DT)
    # After 0.8 s the drone has turned ~110 degrees and moved over a metre. Measured agreement
    # is ~2e-9 in every state; tolerances: 1 um, 1 um/s, 1e-7 in the quaternion, 1e-6 rad/s.
    assert np.linalg.norm(ours.positions[0] - [0.0, 0.0, 1.0]) > 1.0  # it really moved
    np.testing.assert_allclose(ours.positions[0], state["x"], atol=1e-6)
    np.testing.assert_allclose(ours.velocities[0], state["v"], atol=1e-6)
    q_ours, q_ref = ours.quaternions[0], state["q"] / np.linalg.norm(state["q"])
    assert min(np.abs(q_ours - q_ref).max(), np.abs(q_ours + q_ref).max()) < 1e-7
    np.testing.assert_allclose(ours.body_rates[0], state["w"], atol=1e-6)
    np.testing.assert_allclose(ours.rotor_speeds[0], state["rotor_speeds"][OURS_TO_ROTORPY],
                               rtol=1e-6)
