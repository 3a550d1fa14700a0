"""The field's known failure modes, each detected and handled (ideal point agents)."""

from __future__ import annotations

import numpy as np
from point_swarm import fly

from swarmhive.config import PlannerSpec

FOLLOWER_RADIUS_M, LEADER_RADIUS_M = 0.07, 0.12
RADII = np.array([FOLLOWER_RADIUS_M, LEADER_RADIUS_M])
ONLY_FIRST = np.array([True, False])  # the second drone has landed: an obstacle, not planned
BLOCKER = np.array([0.5, 0.0, 1.0])


def _behind_blocker(goal_x: float):
    """Drone 0 at the origin, its goal straight behind a landed leader on the same line: the
    attraction and the repulsion are collinear and cancel short of the goal."""
    start = np.array([[0.0, 0.0, 1.0], BLOCKER])
    goals = np.array([[goal_x, 0.0, 1.0], BLOCKER])
    return start, goals


def test_stiff_equilibrium_oscillation_is_detected_and_damped() -> None:
    # 3 m of attraction (force 5.5) balanced against the stiff repulsion a few cm from the
    # leader: at 50 Hz the step overshoots, the velocity chatters. Escape off to isolate it.
    # Ideal points follow at once: no response time for the braking cap to allow for.
    start, goals = _behind_blocker(3.0)
    undamped = fly(start, goals, RADII,
                   PlannerSpec(oscillation_damping=1.0, escape_gain=0.0, response_time_s=0.0),
                   duration_s=10.0, active=ONLY_FIRST)
    damped = fly(start, goals, RADII, PlannerSpec(escape_gain=0.0, response_time_s=0.0),
                 duration_s=10.0, active=ONLY_FIRST)
    assert any(out.oscillating[0] for out in undamped.outputs)  # detection works with it off
    assert any(out.oscillating[0] for out in damped.outputs)
    def settled_rms(flight):  # m/s, last 6 s along the line
        return np.sqrt(np.mean(flight.velocities[-300:, 0, 0] ** 2))
    assert settled_rms(undamped) > 0.05
    assert settled_rms(damped) < 0.25 * settled_rms(undamped)
    for flight in (undamped, damped):
        assert flight.min_clearance_m >= PlannerSpec().safety_clearance_m


def test_free_flight_is_never_flagged_as_oscillating_or_stuck() -> None:
    start = np.array([[0.0, 0.0, 1.0], [0.0, 2.0, 1.0]])
    goals = np.array([[2.0, 0.0, 1.5], [-1.0, 2.5, 0.5]])
    flight = fly(start, goals, RADII, PlannerSpec(), duration_s=6.0)
    assert not any(out.oscillating.any() or out.local_minimum.any() for out in flight.outputs)
    assert flight.reached_s is not None


def test_local_minimum_behind_a_neighbour_is_escaped() -> None:
    start, goals = _behind_blocker(1.2)
    stuck = fly(start, goals, RADII, PlannerSpec(escape_gain=0.0), duration_s=12.0,
                active=ONLY_FIRST)
    # Without the escape: at rest, far from the goal, in a field that sums to zero.
    assert np.linalg.norm(stuck.positions[-1, 0] - goals[0]) > 0.5
    assert np.linalg.norm(stuck.velocities[-1, 0]) < 1e-6
    escaped = fly(start, goals, RADII, PlannerSpec(), duration_s=12.0, active=ONLY_FIRST)
    assert any(out.local_minimum[0] for out in escaped.outputs)
    assert escaped.reached_s is not None and escaped.reached_s < 10.0
    assert escaped.min_clearance_m >= PlannerSpec().safety_clearance_m
    # The push is to the left of the attraction (+y here): deterministic.
    assert escaped.positions[:, 0, 1].max() > 0.1 and escaped.positions[:, 0, 1].min() > -1e-9


def test_head_on_swap_passes_keeping_right() -> None:
    start = np.array([[0.0, 0.0, 1.0], [1.5, 0.0, 1.0]])
    goals = start[::-1].copy()
    spec = PlannerSpec()
    flight = fly(start, goals, RADII, spec, duration_s=12.0)
    assert flight.reached_s is not None
    assert flight.min_clearance_m >= spec.safety_clearance_m
    # Both turned to their own left, so they passed right side to right side.
    assert flight.positions[:, 0, 1].max() > 0.05 and flight.positions[:, 1, 1].min() < -0.05


def test_goal_inside_a_neighbours_clearance_is_reported_and_approached_not_pushed() -> None:
    spec = PlannerSpec()
    start = np.array([[0.0, 0.0, 1.0], BLOCKER])
    goals = np.array([[0.45, 0.0, 1.0], BLOCKER])  # 5 cm from the leader's centre
    flight = fly(start, goals, RADII, spec, duration_s=8.0, active=ONLY_FIRST)
    assert all(out.unreachable[0] and not out.unreachable[1] for out in flight.outputs)
    closest_feasible = BLOCKER - [FOLLOWER_RADIUS_M + LEADER_RADIUS_M + spec.safety_clearance_m,
                                  0.0, 0.0]
    np.testing.assert_allclose(flight.outputs[-1].goals[0], closest_feasible, atol=1e-12)
    np.testing.assert_allclose(flight.positions[-1, 0], closest_feasible, atol=0.005)
    assert np.linalg.norm(flight.velocities[-50:, 0], axis=1).max() < 0.01  # at rest
    assert flight.min_clearance_m >= spec.safety_clearance_m - 1e-9


def test_two_planned_drones_sent_to_one_goal_end_clear_of_each_other() -> None:
    spec = PlannerSpec()
    start = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
    goals = np.array([[1.0, 0.5, 1.0], [1.0, 0.5, 1.0]])
    flight = fly(start, goals, RADII, spec, duration_s=10.0)
    last = flight.outputs[-1]
    assert not last.unreachable[0] and last.unreachable[1]  # the higher index yields
    np.testing.assert_allclose(flight.positions[-1, 0], goals[0], atol=0.02)
    np.testing.assert_allclose(flight.positions[-1, 1], last.goals[1], atol=0.02)
    assert flight.min_clearance_m >= spec.safety_clearance_m


def test_a_squeeze_in_a_moving_swarm_moves_as_one_body_instead_of_stopping_dead():
    # Three agents in a row inside each other's margins, cruising at 2 m/s along the row with
    # the middle one catching up: the cap cannot open every gap, so the squeeze moves together
    # at its mean velocity (no pair closes), not at rest (a 2 m/s swarm stopped at once scatters).
    from swarmhive.planning.failure_modes import cap_closing_speed
    positions = np.array([[0.0, 0.0, 1.0], [0.15, 0.0, 1.0], [0.30, 0.0, 1.0]])
    v = np.array([[2.0, 0.0, 0.0], [2.6, 0.0, 0.0], [2.0, 0.0, 0.0]])
    i, j = np.array([0, 0, 1]), np.array([1, 2, 2])
    offset = positions[i] - positions[j]
    grad = offset / np.linalg.norm(offset, axis=1)[:, None]
    gap = np.array([-0.01, 0.02, -0.01])  # two pairs already inside the margin
    out = cap_closing_speed(v, np.ones(3, bool), (i, j), grad, gap, brake_accel=1.5, dt=0.02,
                            max_speed=3.0)
    closing = -np.einsum("pk,pk->p", grad, out[i] - out[j])
    assert np.all(closing <= 1e-9)
    np.testing.assert_allclose(out.mean(axis=0), v.mean(axis=0), atol=1e-9)
    assert np.all(out[:, 0] > 1.9)


def test_limits_that_can_all_be_met_are_met_with_the_least_change():
    # Four agents in a line closing in on each other, each neighbouring pair 0.05 m/s over its
    # limit. The passes converge slowly on such a chain (each agent's push shifts its other
    # pair), but every limit can be met: the cap takes off each pair's excess and no more,
    # instead of stopping the pairs closing altogether as it does for a squeeze.
    from swarmhive.planning.failure_modes import braking_speed_limit, cap_closing_speed
    positions = np.array([[0.3 * k, 0.0, 1.0] for k in range(4)])
    v = np.array([[0.3, 0.0, 0.0], [0.1, 0.0, 0.0], [-0.1, 0.0, 0.0], [-0.3, 0.0, 0.0]])
    i, j = np.triu_indices(4, k=1)
    offset = positions[i] - positions[j]
    grad = offset / np.linalg.norm(offset, axis=1)[:, None]
    brake, dt, tau, allowed = 1.5, 0.02, 0.3, 0.15
    # Neighbours' gaps at which the limit is `allowed` m/s (braking_speed_limit inverted).
    gap = np.where(j - i == 1, allowed * tau + allowed**2 / (4.0 * brake), 1.0)
    out = cap_closing_speed(v, np.ones(4, bool), (i, j), grad, gap, brake, dt,
                            response_time_s=tau)
    closing = -np.einsum("pk,pk->p", grad, out[i] - out[j])
    limit = braking_speed_limit(gap, brake, dt, tau)
    assert np.all(closing <= limit + 1e-6)
    neighbours = j - i == 1
    np.testing.assert_allclose(closing[neighbours], allowed, atol=1e-5)  # at, not below
    np.testing.assert_allclose(out, [[0.225, 0, 0], [0.075, 0, 0], [-0.075, 0, 0],
                                     [-0.225, 0, 0]], atol=1e-5)


def test_a_squeeze_whose_limits_cannot_all_be_met_rides_with_its_fixed_agents():
    # A drone pressed between two landed ones riding a pad at 0.5 m/s, inside both margins:
    # opening one gap closes the other, so the passes stall and the fallback moves it with them.
    from swarmhive.planning.failure_modes import cap_closing_speed
    positions = np.array([[0.0, 0.0, 1.0], [0.15, 0.0, 1.0], [0.30, 0.0, 1.0]])
    v = np.array([[0.0, 0.5, 0.0], [0.1, 0.6, 0.0], [0.0, 0.5, 0.0]])
    i, j = np.array([0, 0, 1]), np.array([1, 2, 2])
    offset = positions[i] - positions[j]
    grad = offset / np.linalg.norm(offset, axis=1)[:, None]
    gap = np.array([-0.01, 0.02, -0.01])
    out = cap_closing_speed(v, np.array([False, True, False]), (i, j), grad, gap,
                            brake_accel=1.5, dt=0.02, response_time_s=0.3)
    np.testing.assert_array_equal(out[[0, 2]], v[[0, 2]])
    np.testing.assert_allclose(out[1], [0.0, 0.5, 0.0], atol=1e-12)
