"""The planner's plain-arithmetic pair search for small swarms against its numpy one."""

import numpy as np
from hypothesis import given, settings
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
