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


def test_a_pair_leaning_toward_each_other_is_told_to_part_before_it_closes():
    # At rest 17 cm apart, each drone's thrust tilted to accelerate it at 3 m/s^2 toward the
    # other: over the 0.3 s response time they close 27 cm whatever is commanded now.
    spec = PlannerSpec(max_velocity_mps=2.0)
    positions = np.array([[0.0, 0.0, 1.0], [0.36, 0.0, 1.0]])
    still = np.zeros((2, 3))
    toward = np.array([[3.0, 0.0, 0.0], [-3.0, 0.0, 0.0]])

    def aimed(accelerations):
        return ApfPlanner(spec, RADII).step(positions, positions, 0.02,
                                            measured_velocities=still,
                                            measured_accelerations=accelerations).velocity

    assert np.allclose(aimed(None), 0.0, atol=1e-9)
    parting = aimed(toward)
    assert parting[0, 0] < -0.1 and parting[1, 0] > 0.1
    # Leaning apart, or the same lean (a common push, as a steady wind), changes nothing.
    for accelerations in (-toward, np.tile([2.0, 1.0, 0.0], (2, 1))):
        np.testing.assert_array_equal(aimed(accelerations), aimed(None))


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


def fly_gusted(lag_margin, gust_mps2=4.0, thrust_mps2=4.0, dt=0.02, substeps=10,
               yield_floor=1.0, steady_s=0.0):
    """Leader and follower side by side at 1.5 m/s, 6-11 cm apart; for a second a gust pushes
    the follower toward the leader at gust_mps2, while its thrust can accelerate it at
    thrust_mps2 at most: it trails its setpoint by the planner's whole leash (max_lead_m), as
    the followers of the random scenario's gust collisions did. The leader has right of way
    (yield weight 0.1). (min clearance m, largest lag m, the leader's largest sideways move m)."""
    spec = PlannerSpec(max_velocity_mps=2.0)
    planner = ApfPlanner(spec, RADII, yield_weights=np.array([0.1, 1.0]),
                         lag_margin=lag_margin, lag_deadband_m=0.075,
                         lag_yield_floor=yield_floor, lag_steady_s=steady_s)
    p = np.array([[0.0, 0.0, 1.0], [0.0, -0.30, 1.0]])
    v = np.tile([1.5, 0.0, 0.0], (2, 1))
    g, gv = p.copy(), v.copy()
    worst, lag, leader_moved = np.inf, 0.0, 0.0
    for tick in range(150):
        out = planner.step(p, g, dt, goal_velocities=gv, measured_velocities=v)
        lag = max(lag, float(np.linalg.norm(out.position[1, :2] - p[1, :2])))
        gust = np.zeros((2, 3))
        if 0.5 < tick * dt < 1.5:
            gust[1, 1] = gust_mps2
        h = dt / substeps
        for _ in range(substeps):
            accel = (out.velocity + KP_POS * (out.position - p) - v) / TAU_S
            norm = np.linalg.norm(accel, axis=1, keepdims=True)
            accel *= np.minimum(1.0, thrust_mps2 / np.maximum(norm, 1e-9))
            v = v + (accel + gust) * h
            p = p + v * h
        g = g + gv * dt
        worst = min(worst, float(np.linalg.norm(p[0] - p[1]) - RADII.sum()))
        leader_moved = max(leader_moved, abs(float(p[0, 1])))
    return worst, lag, leader_moved


@pytest.mark.parametrize("steady_s", [0.0, 5.0])
def test_a_follower_saturated_in_a_gust_touches_unless_the_cap_counts_its_lag(steady_s):
    touched, lag, _ = fly_gusted(lag_margin=0.0)
    assert lag > 0.14  # held at the 15 cm leash: the follower cannot do what it is told
    assert touched < 0.0
    # The gust saturates the follower within a second, faster than a 5 s average of its
    # offset follows, and pins it at the leash: the margin still counts it.
    clear, _, _ = fly_gusted(lag_margin=3.0, steady_s=steady_s)
    assert clear > 0.05


def fly_in_steady_wind(steady_s, wind_mps2=1.0, duration_s=20.0, dt=0.02, substeps=10,
                       goal_speed_mps=0.0, start_spacing_m=0.5, lag_opens_pairs=True):
    """Leader and follower close from 0.5 m to their slots 0.28 m apart (the pad's spacing)
    in a steady head wind that the position loop holds them against only from an offset
    (first order, no integral: TAU_S x wind / KP_POS, 10 cm behind their setpoints at
    1 m/s^2, the 8-13 cm the simulated Crazyflies trail by in 3 m/s of wind). The slots move
    along x at goal_speed_mps. (Final spacing m, the larger final offset from a setpoint m.)
    start_spacing_m: how far apart they start (0.28: at their slots)."""
    planner = ApfPlanner(PlannerSpec(), RADII, yield_weights=np.array([0.1, 1.0]),
                         lag_margin=3.0, lag_deadband_m=0.075, lag_yield_floor=0.1,
                         lag_steady_s=steady_s)
    half = 0.5 * start_spacing_m
    p = np.array([[0.0, half, 1.0], [0.0, -half, 1.0]])
    goals = np.array([[0.0, 0.14, 1.0], [0.0, -0.14, 1.0]])
    v = np.zeros((2, 3))
    wind = np.array([-wind_mps2, 0.0, 0.0])
    goal_velocity = np.tile([goal_speed_mps, 0.0, 0.0], (2, 1))
    for _ in range(int(round(duration_s / dt))):
        out = planner.step(p, goals, dt, goal_velocities=goal_velocity, measured_velocities=v,
                           lag_opens_pairs=lag_opens_pairs)
        goals = goals + goal_velocity * dt
        h = dt / substeps
        for _ in range(substeps):
            v = v + ((out.velocity + KP_POS * (out.position - p) - v) / TAU_S + wind) * h
            p = p + v * h
    return (float(np.linalg.norm(p[0, :2] - p[1, :2])),
            float(np.linalg.norm((out.position - p)[:, :2], axis=1).max()))


def test_a_steady_offset_in_wind_is_not_counted_as_lag_beyond_its_average():
    # Counting the whole offset, the margin keeps the pair from closing to its slots: the
    # steady wind offset reads as a drone that cannot follow.
    held_apart, offset = fly_in_steady_wind(steady_s=0.0)
    assert offset > 0.09
    assert held_apart > 0.33
    # Counting the offset beyond its 5 s average, the pair closes to its slots' 28 cm.
    closed, offset = fly_in_steady_wind(steady_s=5.0)
    assert offset > 0.09  # the drones still trail by the same offset
    assert closed == pytest.approx(0.28, abs=0.01)
    # Moving with their slots below the 1 m/s speed cap, the same.
    closed, _ = fly_in_steady_wind(steady_s=5.0, goal_speed_mps=0.8)
    assert closed == pytest.approx(0.28, abs=0.01)


def test_a_drone_at_the_speed_cap_counts_its_whole_offset_whatever_its_average():
    # Slots moving at the planner's 1 m/s cap: no faster setpoint can close the offset, so the
    # drones are saturated and the margin holds the pair open as with the whole offset counted
    # (offset beyond the average alone, it closed to 25.5 cm, inside its slots' 28).
    whole, _ = fly_in_steady_wind(steady_s=0.0, goal_speed_mps=1.0)
    averaged, offset = fly_in_steady_wind(steady_s=5.0, goal_speed_mps=1.0)
    assert offset > 0.09
    assert whole > 0.38 and averaged > 0.38


def test_at_the_pad_a_lag_holds_a_pair_but_never_pushes_it_off_its_slots():
    # The whole 10 cm wind offset counted as lag, a pair standing at its slots (the pad's
    # 28 cm) is asked to open: each drone is pushed outward, at the pad off its edge.
    opened, _ = fly_in_steady_wind(steady_s=0.0, start_spacing_m=0.28)
    assert opened > 0.33
    # Told not to open for a lag (the descent), the pair stays at its slots...
    held, offset = fly_in_steady_wind(steady_s=0.0, start_spacing_m=0.28,
                                      lag_opens_pairs=False)
    assert offset > 0.09
    assert held == pytest.approx(0.28, abs=0.01)
    # ...and a pair still closing on its slots is held where the lag stops it, not opened.
    closing, _ = fly_in_steady_wind(steady_s=0.0, lag_opens_pairs=False)
    assert 0.29 < closing < 0.5


def test_the_leader_takes_the_avoidance_a_saturated_follower_cannot_fly():
    # With its right of way the leader holds its track and the saturated follower is told to
    # give way, which it cannot: the pair closes to the margin's 8 cm. Its lag takes the
    # follower's share of the yield down to the floor, so the leader, which can follow its
    # setpoints, moves aside and the gap stays wider.
    kept, _, held = fly_gusted(lag_margin=3.0)
    wider, _, moved = fly_gusted(lag_margin=3.0, yield_floor=0.1)
    assert held < 0.04 and moved > 0.08
    assert wider > kept + 0.02
    # Pinned at the leash, the follower counts its whole lag whatever its average offset: the
    # same avoidance with lag_steady_s (the offset beyond a 5 s average alone left 8.4 cm).
    steady, _, _ = fly_gusted(lag_margin=3.0, yield_floor=0.1, steady_s=5.0)
    assert steady == pytest.approx(wider, abs=0.005)
    # The yield shift alone does not replace the margin: the cap still reads the setpoints'
    # gaps, which the saturated follower does not keep.
    touched, _, _ = fly_gusted(lag_margin=0.0, yield_floor=0.1)
    assert touched < 0.0


def test_drones_that_follow_within_the_deadband_fly_the_lag_blind_setpoints():
    spec = PlannerSpec(max_velocity_mps=2.0)
    blind = ApfPlanner(spec, RADII)
    counting = ApfPlanner(spec, RADII, lag_margin=3.0, lag_deadband_m=0.075, lag_yield_floor=0.1)
    p = np.array([[0.0, 0.0, 1.0], [0.0, -0.25, 1.0]])
    goals = np.array([[1.0, 0.0, 1.0], [1.0, -0.20, 1.0]])  # closing on each other
    for _ in range(40):
        a, b = (planner.step(p, goals, 0.02, measured_velocities=np.zeros((2, 3)))
                for planner in (blind, counting))
        np.testing.assert_array_equal(a.velocity, b.velocity)
        np.testing.assert_array_equal(a.position, b.position)
        # the drones trail their setpoints by 3 cm, inside the deadband
        p = a.position - 0.03 * np.array([1.0, 0.0, 0.0])


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf")])
def test_lag_settings_must_be_finite_and_non_negative(bad):
    with pytest.raises(ValueError, match="lag_margin"):
        ApfPlanner(PlannerSpec(), RADII, lag_margin=bad)
    with pytest.raises(ValueError, match="lag_deadband_m"):
        ApfPlanner(PlannerSpec(), RADII, lag_deadband_m=bad)
    with pytest.raises(ValueError, match="lag_yield_floor"):
        ApfPlanner(PlannerSpec(), RADII, lag_deadband_m=0.075, lag_yield_floor=bad)
    with pytest.raises(ValueError, match="lag_steady_s"):
        ApfPlanner(PlannerSpec(), RADII, lag_steady_s=bad)


def test_a_lag_yield_needs_a_deadband_to_fall_over():
    with pytest.raises(ValueError, match="lag_deadband_m > 0"):
        ApfPlanner(PlannerSpec(), RADII, lag_yield_floor=0.5)
