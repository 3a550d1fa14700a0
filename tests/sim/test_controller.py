"""The onboard controller: hover, step and yaw responses, limits, arming and motor cut.

Step-response targets come from the Crazyflie firmware's default PID gains
(position_controller_pid.c: position kp 2 /s, velocity kp 25 deg/(m/s) ~ 4.6 /s, xyVelMax 1 m/s):
linearised, that cascade is a second-order loop with omega_n ~ 3 rad/s and damping ~ 0.75
(< 5 % overshoot), and the 1 m/s velocity limit makes a 1 m step take about a second, which is
what logged Crazyflie steps with the PID controller show (rise ~ 1 s, settled in ~2 s).
The tests fly the firmware defaults (`ControllerGains()`), whatever a scenario file tunes.
"""

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.geometry import yaw_of
from swarmhive.mission.interface import Mode
from swarmhive.sim.world import DroneStatus, World

START = np.array([[0.0, 0.0, 0.0], [-1.0, 1.0, 0.0], [-1.0, -1.0, 0.0]])
AWAY = np.array([-4.0, 0.0, 0.0])  # the robot stands at the origin: keep clear of it


def firmware_defaults():
    return load_scenario().with_overrides(**{"robot.path.kind": "stationary", "controllers": {}})


def airborne_world(height=1.5, scenario=None, seed=0) -> World:
    scenario = scenario or firmware_defaults()
    world = World(scenario, np.random.default_rng(seed), START + AWAY, np.zeros(3))
    hold(world, Mode.POSITION, START + AWAY + [0.0, 0.0, height])
    world.step_to(4.0)
    assert (world.status == DroneStatus.FLYING).all()
    return world


def hold(world: World, mode: int, positions: np.ndarray, yaws=None, velocities=None) -> None:
    n = world.n
    world.set_setpoints(np.full(n, int(mode)), positions,
                        np.zeros((n, 3)) if velocities is None else velocities,
                        np.zeros((n, 3)), np.zeros(n) if yaws is None else yaws)


def record(world: World, seconds: float, what) -> tuple[np.ndarray, np.ndarray]:
    times, values = [], []
    t_end = world.t + seconds
    while world.t < t_end - 1e-9:
        world.step_to(world.t + world.dt)
        times.append(world.t)
        values.append(np.array(what(world), dtype=float))
    return np.array(times), np.array(values)


def test_hover_holds_within_1_cm_for_10_s():
    world = airborne_world()
    target = START + AWAY + [0.0, 0.0, 1.5]
    _, positions = record(world, 10.0, lambda w: w.positions.copy())
    deviation = np.linalg.norm(positions - target, axis=2)
    assert deviation.max() < 0.01


def test_one_metre_step_settles_like_a_crazyflie():
    world = airborne_world()
    target = START + AWAY + [1.0, 0.0, 1.5]
    x0 = world.positions[:, 0].copy()
    hold(world, Mode.POSITION, target)
    t, x = record(world, 4.0, lambda w: w.positions[:, 0].copy())
    t = t - t[0]
    progress = (x - x0) / 1.0
    for i in range(world.n):  # leader and both followers
        rise = t[np.argmax(progress[:, i] >= 0.9)] - t[np.argmax(progress[:, i] >= 0.1)]
        # docs/simulation.md: rises in 0.9 s, under 1 % overshoot, within 2 % in 1.4-1.5 s
        # (measured 0.86-0.88 s, 0.13-0.19 %, 1.43-1.48 s)
        assert 0.8 < rise < 1.0
        assert progress[:, i].max() < 1.01
        outside = np.flatnonzero(np.abs(progress[:, i] - 1.0) > 0.02)
        assert t[outside[-1]] < 1.6
        assert abs(progress[-1, i] - 1.0) < 0.005


def test_yaw_step_of_90_degrees_turns_without_drifting():
    world = airborne_world()
    target = START + AWAY + [0.0, 0.0, 1.5]
    hold(world, Mode.POSITION, target, yaws=np.full(3, np.pi / 2))
    t, data = record(world, 2.5, lambda w: np.concatenate([yaw_of(w.quaternions),
                                                           w.positions.ravel()]))
    yaw, positions = data[:, :3], data[:, 3:].reshape(-1, 3, 3)
    assert np.abs(yaw[-1] - np.pi / 2).max() < np.deg2rad(1.0)
    assert yaw.max() < np.pi / 2 * 1.05  # < 5 % overshoot
    reached = t[np.argmax(np.all(np.abs(yaw - np.pi / 2) < np.deg2rad(5), axis=1))] - t[0]
    assert reached < 1.5
    assert np.linalg.norm(positions - target, axis=2).max() < 0.02


def test_velocity_and_tilt_limits_hold_on_a_long_step():
    world = airborne_world()
    gains = world.scenario.controller_for("crazyflie21")
    hold(world, Mode.POSITION, START + AWAY + [4.0, 0.0, 1.5])

    def speed_and_tilt(w):
        z_body_z = 1.0 - 2.0 * (w.quaternions[:, 0] ** 2 + w.quaternions[:, 1] ** 2)
        return np.concatenate([np.hypot(w.velocities[:, 0], w.velocities[:, 1]),
                               np.arccos(np.clip(z_body_z, -1, 1))])

    _, data = record(world, 6.0, speed_and_tilt)
    # The limit bounds the velocity command; the velocity loop overshoots it by a few %.
    assert data[:, :3].max() < gains.max_velocity_mps * 1.08
    assert data[:, :3].max() > gains.max_velocity_mps * 0.9  # the limit, not the gains, bound it
    assert data[:, 3:].max() < gains.max_tilt_rad + 0.02


def test_full_state_feedforward_tracks_a_moving_setpoint_better_than_position_only():
    errors = {}
    for mode in (Mode.POSITION, Mode.FULL_STATE):
        world = airborne_world()
        base = START + AWAY + [0.0, 0.0, 1.5]
        worst = 0.0
        for k in range(150):  # 3 s of a 0.8 m/s ramp, streamed at 50 Hz
            t = 0.02 * k
            target = base + [0.8 * t, 0.0, 0.0]
            velocity = np.tile([0.8, 0.0, 0.0], (3, 1))
            hold(world, mode, target, velocities=velocity)
            world.step_to(world.t + 0.02)
            if t > 2.0:
                lag = world.positions[:, 0] - (target[:, 0] + 0.8 * 0.02)  # vs. the moving goal
                worst = max(worst, float(np.abs(lag).max()))
        errors[mode] = worst
    assert errors[Mode.FULL_STATE] < 0.03
    assert errors[Mode.FULL_STATE] < 0.25 * errors[Mode.POSITION]


def test_motor_cut_stops_the_rotors_at_once_and_stays_latched():
    world = airborne_world(height=3.0)
    positions = world.positions.copy()
    hold(world, Mode.CUT, positions)
    world.step_to(world.t + world.dt)
    assert np.all(world.controller.rotor_commands == 0.0)
    world.step_to(world.t + 0.3)
    # Falling: after 0.3 s nearly free fall (the spinning-down rotors give a little thrust).
    assert np.all(world.velocities[:, 2] < -0.8 * 9.81 * 0.3)
    hold(world, Mode.POSITION, positions)  # a position setpoint does not re-arm a cut drone
    world.step_to(world.t + 0.1)
    assert np.all(world.controller.rotor_commands == 0.0)
    hold(world, Mode.IDLE, positions)  # IDLE resets the latch; then it arms again
    hold(world, Mode.POSITION, positions)
    world.step_to(world.t + 0.1)
    assert np.all(world.controller.rotor_commands > 0.0)


def test_high_level_takeoff_goto_land_and_stop():
    world = World(firmware_defaults(), np.random.default_rng(0), START + AWAY, np.zeros(3))
    world.high_level(1, "takeoff", np.array([1.0]), 0.0, 2.0)
    world.step_to(3.0)
    assert world.positions[1, 2] == pytest.approx(1.0, abs=0.02)
    assert world.status[0] == DroneStatus.IDLE  # the others stayed on the floor
    goal = world.positions[1] + [0.5, 0.5, 0.0]
    world.high_level(1, "goto", goal, np.pi / 4, 2.0)
    world.step_to(6.0)
    np.testing.assert_allclose(world.positions[1], goal, atol=0.02)
    assert yaw_of(world.quaternions[1]) == pytest.approx(np.pi / 4, abs=0.02)
    world.high_level(1, "land", np.array([0.03]), np.pi / 4, 2.0)
    world.step_to(9.0)
    assert world.positions[1, 2] < 0.05
    world.high_level(1, "stop", None, 0.0, 0.0)
    world.step_to(10.0)
    assert world.status[1] == DroneStatus.LANDED_FLOOR
    assert not world.controller.armed[1]
