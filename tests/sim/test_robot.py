"""Robot kinematics: speed and acceleration limits, path geometry, determinism."""

import numpy as np
import pytest

from swarmhive.config import PadSpec, RobotPath, RobotSpec
from swarmhive.sim.robot import Robot


def robot(brake_at_s=None, **path) -> Robot:
    return Robot(RobotSpec(path=RobotPath(**path)), PadSpec(), brake_at_s)


def sample(r: Robot, t_end: float, dt: float = 0.01):
    times = np.arange(0.0, t_end, dt)
    states = [r.state(t) for t in times]
    pos = np.array([s.position for s in states])
    vel = np.array([s.velocity for s in states])
    yaw = np.array([s.yaw for s in states])
    yaw_rate = np.array([s.yaw_rate for s in states])
    return times, pos, vel, yaw, yaw_rate


def test_line_reaches_its_speed_under_the_acceleration_limit():
    r = robot(kind="line", speed_mps=1.5, accel_mps2=0.5)
    t, pos, vel, yaw, _ = sample(r, 10.0)
    speed = np.linalg.norm(vel, axis=1)
    np.testing.assert_allclose(speed, np.minimum(0.5 * t, 1.5), atol=1e-12)
    assert np.abs(np.diff(speed) / 0.01).max() <= 0.5 + 1e-9
    # Distance is the integral of speed: ramp 2.25 m in 3 s, then 1.5 m/s.
    assert r.state(10.0).position[0] == pytest.approx(2.25 + 1.5 * 7.0)
    np.testing.assert_allclose(pos[:, 1], 0.0)
    np.testing.assert_allclose(pos[:, 2], 0.70)  # the pad surface (paper: 0.70 m)
    np.testing.assert_allclose(yaw, 0.0)  # starts at the origin heading +x


def test_velocity_is_the_derivative_of_position_on_every_path():
    for kind in ("line", "arc", "circle", "s_curve", "stop_and_go"):
        r = robot(kind=kind, speed_mps=1.0, accel_mps2=0.8, radius_m=1.5, stop_period_s=2.0)
        t, pos, vel, yaw, yaw_rate = sample(r, 12.0, dt=0.001)
        np.testing.assert_allclose(np.gradient(pos, t, axis=0)[1:-1], vel[1:-1], atol=2e-3,
                                   err_msg=kind)
        # Yaw is the integral of the yaw rate (which may step, where an arc ends).
        turned = np.concatenate([[0.0], np.cumsum(0.5 * (yaw_rate[1:] + yaw_rate[:-1]) * 0.001)])
        np.testing.assert_allclose(np.unwrap(yaw) - yaw[0], turned, atol=2e-3, err_msg=kind)
        # A differential drive moves along its heading, never sideways.
        lateral = -np.sin(yaw) * vel[:, 0] + np.cos(yaw) * vel[:, 1]
        np.testing.assert_allclose(lateral, 0.0, atol=1e-9, err_msg=kind)
        speed = np.linalg.norm(vel, axis=1)
        assert speed.max() <= 1.0 + 1e-9
        assert np.abs(np.diff(speed) / 0.001).max() <= 0.8 + 1e-6


def test_circle_keeps_its_radius_and_turns_at_speed_over_radius():
    r = robot(kind="circle", speed_mps=1.0, accel_mps2=1.0, radius_m=2.0)
    _, pos, _, _, yaw_rate = sample(r, 20.0)
    radius = np.hypot(pos[:, 0], pos[:, 1] - 2.0)  # centre on the left of the start
    np.testing.assert_allclose(radius, 2.0, atol=1e-12)
    assert yaw_rate[-1] == pytest.approx(1.0 / 2.0)


def test_arc_turns_by_its_angle_then_drives_straight():
    r = robot(kind="arc", speed_mps=1.0, accel_mps2=1.0, radius_m=1.0, arc_angle_rad=np.pi / 2)
    end = r.state(20.0)
    assert end.yaw == pytest.approx(np.pi / 2)
    assert end.yaw_rate == 0.0
    assert end.position[0] == pytest.approx(1.0)  # straight up the y axis after the turn


def test_stop_and_go_stands_still_in_its_stop_phases():
    r = robot(kind="stop_and_go", speed_mps=1.0, accel_mps2=1.0, stop_period_s=3.0)
    for t in (3.5, 5.9, 9.2, 11.5):
        assert np.linalg.norm(r.state(t).velocity) == 0.0
    assert np.linalg.norm(r.state(1.5).velocity) == pytest.approx(1.0)
    # Each drive: 1 s ramp up, 1 s at 1 m/s, 1 s ramp down = 2 m.
    assert r.state(6.0).position[0] == pytest.approx(2.0)
    assert r.state(12.0).position[0] == pytest.approx(4.0)


def test_stationary_robot_never_moves():
    r = robot(kind="stationary", speed_mps=1.0)
    for t in (0.0, 5.0, 50.0):
        s = r.state(t)
        np.testing.assert_allclose(s.position, [0.0, 0.0, 0.70])
        assert np.linalg.norm(s.velocity) == 0.0


def test_brake_fault_stops_the_robot_at_its_deceleration_limit():
    r = robot(brake_at_s=5.0, kind="line", speed_mps=1.0, accel_mps2=0.5)
    assert np.linalg.norm(r.state(6.0).velocity) == pytest.approx(0.5)
    assert np.linalg.norm(r.state(8.0).velocity) == 0.0
    assert r.state(8.0).position[0] == pytest.approx(r.state(30.0).position[0])


def test_state_is_a_deterministic_function_of_time():
    a = robot(kind="s_curve", speed_mps=1.0)
    b = robot(kind="s_curve", speed_mps=1.0)
    for t in (0.3, 7.7, 19.1):
        np.testing.assert_array_equal(a.state(t).position, b.state(t).position)
    assert a.state(7.7).position[0] == a.state(7.7).position[0]
