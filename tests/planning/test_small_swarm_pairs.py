"""The planner's plain-arithmetic pair search for small swarms against its numpy one."""

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from swarmhive.planning import apf
from swarmhive.planning.failure_modes import metric_scale

coordinate = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False)


@st.composite
def swarms(draw):
    n = draw(st.integers(0, apf.SMALL_PAIR_LIMIT))
    points = draw(arrays(float, (n, 3), elements=coordinate))
    # Duplicated drones (coincident centres) and drones exactly on the cut-off are the edges.
    if n >= 2 and draw(st.booleans()):
        points[1] = points[0]
    return points


@settings(max_examples=300, deadline=None)
@given(swarms(), st.floats(0.0, 4.0), st.floats(1.0, 4.0))
def test_small_swarm_pairs_are_the_numpy_pairs(points, cutoff_m, stretch):
    scale = metric_scale(stretch)
    loop_i, loop_j = apf._near_pairs_loop(points, cutoff_m, scale)
    dense_i, dense_j = apf._near_pairs_dense(points, cutoff_m, scale)
    assert loop_i.dtype == dense_i.dtype == np.intp
    np.testing.assert_array_equal(loop_i, dense_i)
    np.testing.assert_array_equal(loop_j, dense_j)


@settings(max_examples=100, deadline=None)
@given(st.integers(2, apf.SMALL_PAIR_LIMIT), st.floats(0.05, 2.0), st.floats(1.0, 4.0))
# Drawn once under make test: cutoff**2 (pow) is 1 ulp below cutoff*cutoff there, and both
# searches dropped the pair on the cut-off.
@example(n=2, cutoff_m=0.8471916444880724, stretch=1.0)
def test_small_swarm_keeps_a_pair_exactly_on_the_cutoff(n, cutoff_m, stretch):
    scale = metric_scale(stretch)
    points = np.zeros((n, 3))
    points[1:, 0] = np.arange(1, n) * 10.0 * cutoff_m
    points[1, 0] = cutoff_m  # drones 0 and 1 exactly one cut-off apart along x
    loop_i, loop_j = apf._near_pairs_loop(points, cutoff_m, scale)
    dense = apf._near_pairs_dense(points, cutoff_m, scale)
    assert (0, 1) in set(zip(loop_i.tolist(), loop_j.tolist(), strict=True))
    np.testing.assert_array_equal(loop_i, dense[0])
    np.testing.assert_array_equal(loop_j, dense[1])


@settings(max_examples=60, deadline=None)
@given(arrays(float, (3, 3), elements=st.floats(-1.0, 1.0)),
       arrays(float, (3, 3), elements=st.floats(-1.0, 1.0)))
def test_planner_tick_is_the_same_on_either_pair_search(positions, goals):
    """Three drones (the paper's swarm), ten ticks, each output bit for bit the same."""
    from swarmhive.config import PlannerSpec

    radii = np.array([0.12, 0.07, 0.07])
    outputs = []
    limit = apf.SMALL_PAIR_LIMIT
    for small_limit in (limit, 0):
        apf.SMALL_PAIR_LIMIT = small_limit
        try:
            planner, state, ticks = apf.ApfPlanner(PlannerSpec(), radii), positions.copy(), []
            for _ in range(10):
                out = planner.step(state, goals, 0.02, floor_z=0.0,
                                   measured_velocities=np.zeros((3, 3)))
                ticks.append(out)
                state = state + out.velocity * 0.02
            outputs.append(ticks)
        finally:
            apf.SMALL_PAIR_LIMIT = limit
    for small, dense in zip(*outputs, strict=True):
        for name in ("position", "velocity", "acceleration", "goals", "overridden"):
            np.testing.assert_array_equal(getattr(small, name), getattr(dense, name))


@st.composite
def small_flights(draw):
    """Up to SMALL_PAIR_LIMIT drones close together (the field and the braking cap both act),
    some landed, with or without yield weights, ellipsoids, the floor and measured velocities."""
    n = draw(st.integers(2, apf.SMALL_PAIR_LIMIT))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    spread = draw(st.floats(0.15, 1.5))
    start = rng.uniform(-spread, spread, (n, 3)) + [0.0, 0.0, 1.0]
    if draw(st.booleans()):
        start[1] = start[0]  # coincident centres
    goals = rng.uniform(-spread, spread, (n, 3)) + [0.0, 0.0, 1.0]
    radii = np.where(rng.random(n) < 0.3, 0.12, 0.07)
    weights = rng.choice([0.0, 0.5, 1.0], n) if draw(st.booleans()) else None
    active = rng.random(n) < 0.9
    from swarmhive.config import PlannerSpec

    spec = PlannerSpec(vertical_stretch=draw(st.sampled_from([1.0, 1.5])),
                       goal_aware_influence=draw(st.booleans()))
    return start, goals, radii, weights, active, spec


def _fly_small(flight, small: bool, ticks: int = 12):
    from swarmhive.planning import failure_modes as fm

    start, goals, radii, weights, active, spec = flight
    saved = apf.SMALL_PAIR_LIMIT, fm.SMALL_CAP_PAIRS
    if not small:
        apf.SMALL_PAIR_LIMIT, fm.SMALL_CAP_PAIRS = 0, 0
    try:
        planner, state, velocity, outs = apf.ApfPlanner(spec, radii, weights), start.copy(), \
            np.zeros_like(start), []
        for _ in range(ticks):
            out = planner.step(state, goals, 0.02, active=active, floor_z=0.9,
                               measured_velocities=velocity)
            outs.append(out)
            velocity = 0.8 * out.velocity  # drones that lag their setpoints
            state = state + velocity * 0.02
        return outs
    finally:
        apf.SMALL_PAIR_LIMIT, fm.SMALL_CAP_PAIRS = saved


@settings(max_examples=150, deadline=None)
@given(small_flights())
def test_planner_tick_is_the_same_on_every_small_path(flight):
    """The plain-arithmetic pair search, field and braking cap against numpy's, tick for tick,
    each output bit for bit."""
    for small, dense in zip(_fly_small(flight, True), _fly_small(flight, False), strict=True):
        for name in ("position", "velocity", "acceleration", "goals", "overridden",
                     "oscillating", "local_minimum", "unreachable"):
            np.testing.assert_array_equal(getattr(small, name), getattr(dense, name))


@settings(max_examples=200, deadline=None)
@given(small_flights())
def test_small_field_is_the_numpy_field(flight):
    """_field's potential, attraction, repulsion and geometry in plain arithmetic and numpy."""
    start, goals, radii, weights, _, spec = flight
    scale = metric_scale(spec.vertical_stretch)
    pairs = apf._near_pairs_dense(start, 1.0, scale)  # wider than d0: the cap's pairs too
    small = apf._field(start, goals, radii, spec, goals, pairs, weights)
    limit = apf.SMALL_PAIR_LIMIT
    apf.SMALL_PAIR_LIMIT = 0
    try:
        dense = apf._field(start, goals, radii, spec, goals, pairs, weights)
    finally:
        apf.SMALL_PAIR_LIMIT = limit
    for a, b in zip(small[:3], dense[:3], strict=True):
        np.testing.assert_array_equal(a, b)
    for name in ("i", "j", "grad", "clearance"):
        np.testing.assert_array_equal(getattr(small[3], name), getattr(dense[3], name))


def test_small_field_is_the_numpy_field_over_many_close_pairs():
    """Round-off shows in one operation in a thousand (a square as pow instead of a product,
    say): 2000 tight swarms of eight, nearly every pair inside d0, 56,000 pairs compared."""
    from swarmhive.config import PlannerSpec

    rng = np.random.default_rng(17)
    spec = PlannerSpec()
    radii = np.full(8, 0.07)
    limit = apf.SMALL_PAIR_LIMIT
    for _ in range(2000):
        start = rng.uniform(-0.12, 0.12, (8, 3))
        goals = start + rng.normal(0.0, 0.2, (8, 3))
        pairs = np.triu_indices(8, k=1)  # every pair
        small = apf._field(start, goals, radii, spec, goals, pairs)
        apf.SMALL_PAIR_LIMIT = 0
        try:
            dense = apf._field(start, goals, radii, spec, goals, pairs)
        finally:
            apf.SMALL_PAIR_LIMIT = limit
        for a, b in zip(small[:3], dense[:3], strict=True):
            np.testing.assert_array_equal(a, b)


PLANNER_STATE = ("_model", "_velocity", "_previous_force", "_reversals", "_oscillating",
                 "_stalled_s", "_escape_left_s", "_escape_side", "_escaped_before")


@st.composite
def stalling_flights(draw):
    """Drone 0's goal straight behind a landed blocker (the field's local minimum: the
    escape's push; stiff enough at 3 m to oscillate), the other drones scattered with moving
    goals (feed-forward) or landed, the floor or none."""
    n = draw(st.integers(2, apf.SMALL_PAIR_LIMIT))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    start = np.vstack([[0.0, 0.0, 1.0], [0.5, 0.0, 1.0],
                       rng.uniform(-2.0, 2.0, (n - 2, 3)) + [0.0, 3.0, 1.0]])
    goals = np.vstack([[draw(st.sampled_from([1.2, 3.0])), 0.0, 1.0], start[1],
                       rng.uniform(-2.0, 2.0, (n - 2, 3)) + [0.0, 3.0, 1.0]])
    goal_v = rng.normal(0.0, 0.3, (n, 3)) if draw(st.booleans()) else None
    if goal_v is not None:
        goal_v[:2] = 0.0
    active = np.concatenate([[True, False], rng.random(n - 2) < 0.85])
    from swarmhive.config import PlannerSpec

    spec = PlannerSpec(escape_gain=draw(st.sampled_from([0.0, 2.0])),
                       response_time_s=draw(st.sampled_from([0.0, 0.3])))
    return start, goals, goal_v, active, spec, draw(st.booleans())


def _fly_stalling(flight, small: bool, ticks: int = 150):
    start, goals, goal_v, active, spec, floor = flight
    saved = apf.SMALL_PAIR_LIMIT
    if not small:
        apf.SMALL_PAIR_LIMIT = 0
    try:
        planner = apf.ApfPlanner(spec, np.full(len(start), 0.07))
        state, ticks_out = start.copy(), []
        for _ in range(ticks):
            out = planner.step(state, goals, 0.02, goal_velocities=goal_v, active=active,
                               floor_z=0.99 if floor else None)
            ticks_out.append((out, {name: getattr(planner, name).copy()
                                    for name in PLANNER_STATE}))
            state = state + 0.9 * out.velocity * 0.02
        return ticks_out
    finally:
        apf.SMALL_PAIR_LIMIT = saved


@settings(max_examples=40, deadline=None)
@given(stalling_flights())
def test_small_steer_and_settle_are_numpys_with_escapes_and_oscillation(flight):
    """ApfPlanner.step's per-agent float path against numpy's, with the planner's whole state
    bit for bit after every tick; the flights do reach escapes and oscillation."""
    small, dense = _fly_stalling(flight, True), _fly_stalling(flight, False)
    for (out_s, state_s), (out_d, state_d) in zip(small, dense, strict=True):
        for name in ("position", "velocity", "acceleration", "overridden", "oscillating",
                     "local_minimum"):
            a, b = getattr(out_s, name), getattr(out_d, name)
            assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name
        for name in PLANNER_STATE:
            a, b = state_s[name], state_d[name]
            assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name


def test_stalling_flights_reach_escapes_and_oscillation():
    """The flights above are not vacuous: behind the blocker drone 0 escapes (1.2 m) and,
    pulled from 3 m without the escape or a response time, oscillates."""
    from swarmhive.config import PlannerSpec

    start = np.array([[0.0, 0.0, 1.0], [0.5, 0.0, 1.0]])
    active = np.array([True, False])
    for goal_x, spec, flag in ((1.2, PlannerSpec(), "local_minimum"),
                               (3.0, PlannerSpec(escape_gain=0.0, response_time_s=0.0),
                                "oscillating")):
        goals = np.array([[goal_x, 0.0, 1.0], start[1]])
        outs = [out for out, _ in _fly_stalling((start, goals, None, active, spec, False),
                                                True)]
        assert any(getattr(out, flag)[0] for out in outs), flag


@settings(max_examples=300, deadline=None)
@given(st.integers(2, apf.SMALL_PAIR_LIMIT), st.integers(0, 2**32 - 1),
       st.floats(1.0, 3.0), st.floats(0.05, 0.4))
def test_small_goal_conflicts_are_resolved_as_numpy_resolves_them(n, seed, stretch, spread):
    """resolve_unreachable's plain-arithmetic path against numpy's: goals crowded into one
    another's clearance (several blockers per mover, coincident goals, fixed agents)."""
    from swarmhive.planning import failure_modes as fm

    rng = np.random.default_rng(seed)
    anchors = rng.uniform(-spread, spread, (n, 3))
    if rng.random() < 0.3:
        anchors[1] = anchors[0]
    radii = np.where(rng.random(n) < 0.3, 0.12, 0.07)
    movable = rng.random(n) < 0.8
    scale = metric_scale(stretch)
    pairs = np.triu_indices(n, k=1)  # every pair
    small = fm.resolve_unreachable(anchors, radii, movable, 0.1, scale, pairs)
    saved = fm.SMALL_CAP_PAIRS
    fm.SMALL_CAP_PAIRS = 0
    try:
        dense = fm.resolve_unreachable(anchors, radii, movable, 0.1, scale, pairs)
    finally:
        fm.SMALL_CAP_PAIRS = saved
    assert small[0].tobytes() == dense[0].tobytes()
    np.testing.assert_array_equal(small[1], dense[1])
