"""Property tests of the APF planner over random swarms: safe, and every drone arrives."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from point_swarm import fly

from swarmhive.config import PlannerSpec
from swarmhive.planning import ApfPlanner, delta_slots, formation_goals

LEADER_RADIUS_M = 0.12  # paper.yaml leader262.body_radius_m
FOLLOWER_RADIUS_M = 0.07  # paper.yaml crazyflie21.body_radius_m
ARRIVAL_BOUND_S = 15.0  # 3 m of the box at 1 m/s plus settling and detours, doubled


def _spread_points(rng, radii, low, high, gap_m, stretch=1.0):
    """Random points in a box, every pair of bodies at least gap_m apart (rejection), in the
    planner's metric stretched vertically by `stretch`."""
    scale = np.array([1.0, 1.0, 1.0 / stretch])
    points = []
    while len(points) < len(radii):
        q = rng.uniform(low, high)
        k = len(points)
        if all(np.linalg.norm((q - p) * scale) - radii[k] - radii[i] >= gap_m
               for i, p in enumerate(points)):
            points.append(q)
    return np.array(points)


@st.composite
def swarms(draw, stretch=1.0):
    return _swarm(draw(st.integers(2, 20)), draw(st.integers(0, 2**32 - 1)),
                  draw(st.booleans()), stretch)


def _swarm(n, seed, planar, stretch=1.0):
    rng = np.random.default_rng(seed)
    radii = np.where(rng.random(n) < 0.3, LEADER_RADIUS_M, FOLLOWER_RADIUS_M)
    radii[0] = LEADER_RADIUS_M
    high = [1.0, 1.0, 1.0 if planar else 2.0]
    # Goals mutually feasible: clearance beyond the safety clearance (0.03 m) with a margin.
    start = _spread_points(rng, radii, [-1.0, -1.0, 1.0], high, 0.05, stretch)
    goals = _spread_points(rng, radii, [-1.0, -1.0, 1.0], high, 0.05, stretch)
    return start, goals, radii


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(swarms())
# Two drones crossing at 0.03 m closed 0.45 mm inside it, 0.6 mm/s for 0.2 s, while the cap
# had them opening: points that flew the velocity setpoint alone missed the position loop's
# pull, which the cap counts (point_swarm flies it now).
@example(_swarm(12, 12, True))
def test_random_swarms_stay_clear_and_reach_their_goals(swarm) -> None:
    start, goals, radii = swarm
    spec = PlannerSpec()
    flight = fly(start, goals, radii, spec, duration_s=ARRIVAL_BOUND_S)
    assert flight.min_clearance_m >= spec.safety_clearance_m
    assert flight.reached_s is not None, np.linalg.norm(flight.positions[-1] - goals, axis=1)
    speeds = np.linalg.norm(flight.velocities, axis=2)
    assert speeds.max() <= spec.max_velocity_mps + 1e-9


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(swarms(stretch=1.5))
def test_random_swarms_with_downwash_ellipsoids_stay_clear_and_arrive(swarm) -> None:
    start, goals, radii = swarm
    spec = PlannerSpec(vertical_stretch=1.5)
    flight = fly(start, goals, radii, spec, duration_s=ARRIVAL_BOUND_S)
    assert flight.min_clearance_m >= spec.safety_clearance_m  # in the stretched metric
    assert flight.reached_s is not None


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 2**32 - 1))
@example(22784)  # the braking cap acts on a chain of pairs at 0.2-0.3 m clearance
def test_setpoints_respect_limits_and_lead_bound(seed) -> None:
    rng = np.random.default_rng(seed)
    n = 6
    radii = np.full(n, FOLLOWER_RADIUS_M)
    spec = PlannerSpec()
    planner = ApfPlanner(spec, radii)
    positions = _spread_points(rng, radii, [-1, -1, 0.5], [1, 1, 1.5], 0.1)
    goals = _spread_points(rng, radii, [-1, -1, 0.5], [1, 1, 1.5], 0.1)
    dt = 0.02
    previous = np.zeros((n, 3))
    limited = 0
    for _ in range(100):
        out = planner.step(positions, goals, dt)
        # A drone that follows at only 70 % of the commanded speed: the modelled point leads.
        positions = positions + 0.7 * out.velocity * dt
        assert (np.linalg.norm(out.velocity, axis=1) <= spec.max_velocity_mps + 1e-9).all()
        np.testing.assert_allclose(out.acceleration, (out.velocity - previous) / dt, atol=1e-9)
        assert (np.linalg.norm(out.position - positions, axis=1) <= spec.max_lead_m + 0.02).all()
        # The acceleration limit binds every agent no safety override acted on this tick.
        # Distance does not say the braking cap was idle: it reaches 2 v tau + v^2 / a_brake
        # (over a metre at 1 m/s), and acts at any clearance on a pair closing too fast.
        accel = np.linalg.norm(out.acceleration, axis=1)
        assert (accel[~out.overridden] <= spec.max_accel_mps2 + 1e-9).all()
        limited += int((~out.overridden).sum())
        previous = out.velocity
    assert limited > 0  # the flag does not excuse everyone


def test_goal_velocity_is_fed_forward_to_a_moving_formation() -> None:
    """Three drones already at their goals on a platform moving at 0.5 m/s along +x keep the
    formation: velocity setpoint = the goal velocity, and they stay on their goals."""
    radii = np.array([LEADER_RADIUS_M, FOLLOWER_RADIUS_M, FOLLOWER_RADIUS_M])
    goals = np.array([[0.0, 0.0, 1.0], [0.0, 0.22, 1.0], [0.0, -0.22, 1.0]])
    platform_velocity = np.tile([0.5, 0.0, 0.0], (3, 1))
    spec = PlannerSpec()
    flight = fly(goals, goals, radii, spec, duration_s=4.0, goal_velocities=platform_velocity)
    # After the 0.17 s acceleration ramp the setpoint equals the feed-forward.
    np.testing.assert_allclose(flight.velocities[-1], platform_velocity, atol=1e-3)
    final_goals = goals + platform_velocity * 4.0
    error = np.linalg.norm(flight.positions[-1] - final_goals, axis=1)
    assert error.max() < 0.05  # m: the lag of the ramp, 0.5^2 / (2 * 3) = 4 cm, then held
    assert flight.min_clearance_m >= spec.safety_clearance_m


def test_inactive_agents_get_no_setpoint_but_still_repel() -> None:
    radii = np.array([FOLLOWER_RADIUS_M, FOLLOWER_RADIUS_M])
    landed = np.array([0.5, 0.0, 0.7])
    start = np.array([[0.0, 0.0, 0.7], landed])
    # The active drone's goal is beyond the landed one, on the line: it must go around.
    goals = np.array([[1.0, 0.0, 0.7], [3.0, 3.0, 3.0]])
    spec = PlannerSpec()
    flight = fly(start, goals, radii, spec, duration_s=10.0, active=np.array([True, False]))
    np.testing.assert_array_equal(flight.positions[:, 1], np.tile(landed, (501, 1)))
    assert all((out.velocity[1] == 0).all() for out in flight.outputs)
    assert all((out.position[1] == landed).all() for out in flight.outputs)
    assert flight.min_clearance_m >= spec.safety_clearance_m
    assert flight.reached_s is not None


def test_paper_swarm_reaches_its_delta_slots_from_behind() -> None:
    """The paper's case: leader and two Crazyflies from a line 2 m behind to the Delta slots
    (0.22 m apart: 0.03 m clearance, exactly the safety clearance) above a pad yawed 30 deg."""
    radii = np.array([LEADER_RADIUS_M, FOLLOWER_RADIUS_M, FOLLOWER_RADIUS_M])
    goals = formation_goals(np.array([0.0, 0.0, 1.05]), np.radians(30), delta_slots(0.22), 0)
    start = np.array([[-2.0, 0.0, 1.0], [-2.0, 0.5, 1.0], [-2.0, -0.5, 1.0]])
    spec = PlannerSpec()
    flight = fly(start, goals, radii, spec, duration_s=ARRIVAL_BOUND_S)
    assert flight.reached_s is not None and flight.reached_s < 8.0
    assert flight.min_clearance_m >= spec.safety_clearance_m - 1e-9
    assert not any(out.unreachable.any() for out in flight.outputs)
