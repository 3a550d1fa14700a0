"""The formation's and the pair search's plain-float paths for a few drones against numpy's."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from swarmhive.planning import apf, formation
from swarmhive.planning.failure_modes import metric_scale

coordinate = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=300, deadline=None)
@given(st.integers(1, formation.SMALL_FORMATION), st.integers(0, 2**32 - 1),
       st.floats(-10.0, 10.0), st.booleans())
def test_few_drones_formation_goals_are_numpys(n, seed, heading, awkward):
    """formation_goals on floats against its numpy path, bit for bit, for any leader, slots
    not relative to it, and (awkward) huge, tiny and negative-zero coordinates."""
    rng = np.random.default_rng(seed)
    slots = rng.normal(0.0, 0.3, (n, 2))
    leader_goal = rng.normal(0.0, 2.0, 3)
    if awkward:
        slots[0] = [-0.0, 1e-300]
        leader_goal = np.array([1e12, -0.0, -1e-12])
    leader = int(rng.integers(n))
    small = formation.formation_goals(leader_goal, heading, slots, leader)
    saved = formation.SMALL_FORMATION
    formation.SMALL_FORMATION = 0
    try:
        dense = formation.formation_goals(leader_goal, heading, slots, leader)
    finally:
        formation.SMALL_FORMATION = saved
    assert small.shape == dense.shape == (n, 3)
    assert small.tobytes() == dense.tobytes()


@st.composite
def few_points(draw):
    n = draw(st.integers(0, apf.SMALL_PAIR_LIMIT))
    points = draw(arrays(float, (n, 3), elements=coordinate))
    if n >= 2 and draw(st.booleans()):
        points[1] = points[0]  # coincident centres: the +x fallback of the geometry
    return points


@settings(max_examples=300, deadline=None)
@given(few_points(), st.lists(st.floats(0.0, 5.0), min_size=1, max_size=4),
       st.floats(1.0, 3.0))
def test_pair_search_measured_once_gives_every_cutoffs_pairs_and_geometry(points, cutoffs,
                                                                          stretch):
    """One PairSearch asked for several cut-offs (the field's, then the cap's) gives, for
    each, the pairs _near_pairs_loop finds and the geometry pair_geometry gives them."""
    scale = metric_scale(stretch)
    radii = np.linspace(0.07, 0.12, len(points))
    search = apf.PairSearch(points, scale)
    for cutoff in cutoffs:
        expected_pairs = apf._near_pairs_loop(points, cutoff, scale)
        expected = apf.pair_geometry(points, radii, expected_pairs, scale)
        i, j = search.pairs(cutoff)
        got = search.geometry(radii, cutoff)
        np.testing.assert_array_equal(i, expected_pairs[0])
        np.testing.assert_array_equal(j, expected_pairs[1])
        for name in ("i", "j", "grad", "clearance"):
            a, b = getattr(got, name), getattr(expected, name)
            assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), name


def test_pair_search_keeps_a_pair_exactly_on_the_cutoff_and_leaves_nan_to_numpy():
    """The edges: a pair exactly one cut-off apart is kept at every later cut-off asked of
    the same search, one just beyond it is not; a position not finite takes numpy's path."""
    scale = metric_scale(1.0)
    points = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [9.0, 0.0, 0.0]])
    radii = np.full(3, 0.07)
    search = apf.PairSearch(points, scale)
    for cutoff, pairs in ((0.5, [(0, 1)]), (np.nextafter(0.5, 0.0), []), (0.5, [(0, 1)]),
                          (8.5, [(0, 1), (1, 2)])):
        i, j = search.pairs(cutoff)
        assert list(zip(i.tolist(), j.tolist(), strict=True)) == pairs, cutoff
        assert search.geometry(radii, cutoff).clearance.shape == (len(pairs),)
    points[2, 0] = np.nan
    assert apf.PairSearch(points, scale).small_geometry(radii, 1.0) is None
