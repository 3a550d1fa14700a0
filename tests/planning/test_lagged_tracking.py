"""The planner against drones that do not follow instantly.

A real drone flies the velocity v_sp + kp_pos (p_sp - p) its position loop aims at, and reaches
it only after a response time. These agents do exactly that (first-order velocity lag, 0.2 s),
so the braking cap's allowances (the response time, the modelled point's pull, the measured
closing speed) are tested against the lag they exist for.
"""

from __future__ import annotations

import numpy as np
import pytest

from swarmhive.config import PlannerSpec
from swarmhive.planning import ApfPlanner
from swarmhive.planning.failure_modes import braking_speed_limit

RADII = np.array([0.12, 0.07])  # the paper profile's leader and a Crazyflie
TAU_S = 0.2  # velocity response of the simulated Crazyflie (kp_vel 4.6 1/s behind the motors)
KP_POS = 2.0  # ControllerGains.kp_pos


def fly_lagged(start, goals, goal_velocity, spec, yield_weights=None, measured=True,
               duration_s=4.0, dt=0.02, substeps=10):
    """(min clearance over the flight m, leader's largest sideways deviation m, final errors)."""
    planner = ApfPlanner(spec, RADII, yield_weights=yield_weights)
    p = np.array(start, float)
    v = np.zeros_like(p)
    g = np.array(goals, float)
    gv = np.tile(goal_velocity, (len(p), 1))
    worst, leader_y = np.inf, 0.0
    for _ in range(int(round(duration_s / dt))):
        out = planner.step(p, g, dt, goal_velocities=gv,
                           measured_velocities=v if measured else None)
        h = dt / substeps
        for _ in range(substeps):
            aim = out.velocity + KP_POS * (out.position - p)
            v = v + (aim - v) * (h / TAU_S)
            p = p + v * h
        g = g + gv * dt
        worst = min(worst, np.linalg.norm(p[0] - p[1]) - RADII.sum())
        leader_y = max(leader_y, abs(p[0, 1]))
    return worst, leader_y, np.linalg.norm(p - g, axis=1)


# The leader flies straight along x; the follower starts level with it on its left and must
# cross to the right-hand slot while both chase a goal moving at 1 m/s: the circle's geometry.
CROSSING = dict(start=[[0.0, 0.0, 1.0], [0.0, 0.25, 1.0]],
                goals=[[2.0, 0.0, 1.0], [2.0, -0.28, 1.0]], goal_velocity=[1.0, 0.0, 0.0])


def test_an_instant_response_cap_lets_lagging_drones_touch_and_the_lag_aware_one_does_not():
    instant = PlannerSpec(max_velocity_mps=2.0, response_time_s=0.0, tracking_gain_per_s=0.0)
    touched, _, _ = fly_lagged(**CROSSING, spec=instant, measured=False)
    assert touched < 0.0  # the bodies overlapped
    clear, _, errors = fly_lagged(**CROSSING, spec=PlannerSpec(max_velocity_mps=2.0))
    assert clear > 0.02
    assert errors[0] < 0.2  # and the formation still forms


def test_a_leader_with_right_of_way_keeps_its_track_while_a_follower_crosses():
    spec = PlannerSpec(max_velocity_mps=2.0)
    _, pushed, _ = fly_lagged(**CROSSING, spec=spec)
    clear, kept, errors = fly_lagged(**CROSSING, spec=spec, yield_weights=np.array([0.0, 1.0]))
    assert pushed > 0.05  # with the paper's equal split the follower shoves the leader aside
    assert kept < 0.01
    assert clear > 0.0
    assert errors[0] < 0.06  # the leader's only error is its own tracking lag


def test_braking_limit_allows_for_the_response_time_and_opens_a_violated_gap():
    a, tau = 1.5, 0.15
    gap = np.array([0.01, 0.05, 0.2])
    v = braking_speed_limit(gap, a, dt=1e-3, response_time_s=tau)
    # The pair closes at v for tau, then both brake at a: it stops exactly at the margin.
    np.testing.assert_allclose(v * tau + v**2 / (4 * a), gap, rtol=1e-9)
    assert np.all(v < 2 * np.sqrt(a * gap))  # tighter than the instant-response limit
    opening = braking_speed_limit(np.array([-0.03]), a, dt=0.02, response_time_s=tau)
    assert opening[0] == pytest.approx(-0.2)  # 3 cm inside the margin: open at gap / tau


def test_a_pair_already_closing_is_told_to_open_even_when_its_setpoints_are_at_rest():
    spec = PlannerSpec(max_velocity_mps=2.0)
    positions = np.array([[0.0, 0.0, 1.0], [0.30, 0.0, 1.0]])  # 11 cm clearance
    at_rest = ApfPlanner(spec, RADII).step(positions, positions, 0.02,
                                           measured_velocities=np.zeros((2, 3)))
    closing = np.array([[0.8, 0.0, 0.0], [-0.8, 0.0, 0.0]])  # 1.6 m/s towards each other
    braking = ApfPlanner(spec, RADII).step(positions, positions, 0.02,
                                           measured_velocities=closing)
    assert np.allclose(at_rest.velocity, 0.0, atol=1e-9)
    assert braking.velocity[0, 0] < -0.05 and braking.velocity[1, 0] > 0.05


def test_no_setpoint_is_pushed_below_the_floor():
    # A follower just under the leader is pushed straight down by the field; the floor (the
    # pad's height plus a margin, from the ground station) stops it there.
    spec = PlannerSpec(max_velocity_mps=2.0)
    planner = ApfPlanner(spec, RADII, yield_weights=np.array([0.0, 1.0]))
    positions = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 0.8]])
    floor = 0.8
    for _ in range(50):
        out = planner.step(positions, positions, 0.02, floor_z=floor)
        assert out.position[1, 2] >= floor - 1e-9
        assert out.velocity[1, 2] >= 0.0
    free = ApfPlanner(spec, RADII, yield_weights=np.array([0.0, 1.0])).step(
        positions, positions, 0.02)
    assert free.velocity[1, 2] < 0.0  # without the floor it would sink
