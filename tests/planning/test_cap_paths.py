"""The braking cap's shortcuts against its plain rule: the plain-arithmetic path for a few pairs,
the compiled passes (planning/compiled.py) and the watched pairs (_PairWatch) give the numbers
that looking at every pair with numpy gives, bit for bit, squeezes and their fallback included."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmhive.planning import failure_modes as fm


@st.composite
def cap_problems(draw, max_agents):
    """Bodies in a box, a random share of their pairs, velocities that close many of them too
    fast; some agents fixed, yield weights or not, a finite speed limit or not."""
    n = draw(st.integers(2, max_agents))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    points = rng.uniform(0.0, draw(st.floats(0.2, 3.0)), (n, 3))
    if draw(st.booleans()):
        points[:, 2] = 1.0  # planar: the formation's case
    scale = fm.metric_scale(draw(st.sampled_from([0.5, 1.0, 1.5])))  # |grad| above 1 at 0.5
    i, j = np.triu_indices(n, 1)
    keep = rng.random(len(i)) < draw(st.floats(0.3, 1.0))
    i, j = i[keep], j[keep]
    offset = (points[i] - points[j]) * scale
    distance = fm.row_norm(offset)
    grad = offset * scale / np.maximum(distance, 1e-12)[:, None]
    gap = distance - 0.17 + rng.normal(0.0, 0.02, len(i))
    velocities = rng.normal(0.0, draw(st.floats(0.1, 3.0)), (n, 3))
    movable = rng.random(n) < draw(st.floats(0.5, 1.0))
    weights = rng.choice([0.0, 0.3, 1.0], n) if draw(st.booleans()) else None
    options = dict(brake_accel=1.5, dt=0.02, yield_weights=weights,
                   response_time_s=draw(st.sampled_from([0.0, 0.3])),
                   max_speed=draw(st.sampled_from([np.inf, 2.0])))
    return velocities, movable, (i, j), grad, gap, options


def _cap(problem, small_pairs=fm.SMALL_CAP_PAIRS, skin=fm._WATCH_SKIN_MPS,
         watch_all_up_to=fm._WATCH_EVERY_PAIR_UP_TO, numpy=False):
    """cap_closing_speed with its shortcuts set; numpy: its numpy passes instead of the
    compiled ones (which it takes on finite inputs above small_pairs pairs)."""
    saved = fm.SMALL_CAP_PAIRS, fm._WATCH_SKIN_MPS, fm._WATCH_EVERY_PAIR_UP_TO
    fm.SMALL_CAP_PAIRS, fm._WATCH_SKIN_MPS, fm._WATCH_EVERY_PAIR_UP_TO = (
        small_pairs, skin, watch_all_up_to)
    try:
        velocities, movable, pairs, grad, gap, options = problem
        if not numpy:
            return fm.cap_closing_speed(velocities, movable, pairs, grad, gap, **options)
        limit = fm.braking_speed_limit(gap, options["brake_accel"], options["dt"],
                                       options.get("response_time_s", 0.0))
        return fm._cap_numpy(np.array(velocities, dtype=float), movable, pairs, grad, limit, 8,
                             options.get("max_speed", np.inf), options.get("yield_weights"))
    finally:
        fm.SMALL_CAP_PAIRS, fm._WATCH_SKIN_MPS, fm._WATCH_EVERY_PAIR_UP_TO = saved


@settings(max_examples=400, deadline=None)
@given(cap_problems(max_agents=10))
def test_plain_arithmetic_cap_is_the_numpy_cap(problem):
    plain = _cap(problem)
    np.testing.assert_array_equal(plain, _cap(problem, small_pairs=0, numpy=True))
    np.testing.assert_array_equal(plain, _cap(problem, small_pairs=0, skin=np.inf, numpy=True))
    np.testing.assert_array_equal(plain, _cap(problem, small_pairs=0))  # compiled


@settings(max_examples=200, deadline=None)
@given(cap_problems(max_agents=40))
def test_watched_pairs_give_what_every_pair_gives(problem):
    """An infinite skin watches every pair (the rule as written); a tiny one makes the watch
    look again after nearly every pass; the watch looks at any number of pairs."""
    every_pair = _cap(problem, small_pairs=0, skin=np.inf, watch_all_up_to=0, numpy=True)
    for numpy in (True, False):  # the numpy passes' _PairWatch, and the compiled passes' own
        np.testing.assert_array_equal(_cap(problem, small_pairs=0, numpy=numpy), every_pair)
        np.testing.assert_array_equal(
            _cap(problem, small_pairs=0, watch_all_up_to=0, numpy=numpy), every_pair)
        np.testing.assert_array_equal(
            _cap(problem, small_pairs=0, skin=1e-3, watch_all_up_to=0, numpy=numpy), every_pair)
    np.testing.assert_array_equal(_cap(problem, small_pairs=0, skin=np.inf), every_pair)


@settings(max_examples=40, deadline=None)
@given(cap_problems(max_agents=150))
def test_compiled_passes_are_the_numpy_passes_for_large_swarms(problem):
    """Up to some 11 000 pairs, as a swarm of 100 flying fast gives the cap (bench_planning)."""
    np.testing.assert_array_equal(_cap(problem, small_pairs=0),
                                  _cap(problem, small_pairs=0, numpy=True))


def test_the_plain_path_hands_a_squeeze_to_numpy(monkeypatch):
    """A drone between two fixed ones that close on it from both sides: no velocity of its
    meets both limits, so after the passes the squeeze fallback acts, in either path."""
    velocities = np.array([[1.0, 0.0, 0.0], [0.0, 0.2, 0.0], [-1.0, 0.0, 0.0]])
    i, j = np.array([0, 1]), np.array([1, 2])
    grad = np.array([[-1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    gap = np.array([0.05, 0.05])
    problem = (velocities, np.array([False, True, False]), (i, j), grad, gap,
               dict(brake_accel=1.5, dt=0.02, response_time_s=0.3))
    calls = []
    fallback = fm._squeeze_fallback
    monkeypatch.setattr(fm, "_squeeze_fallback", lambda *a: calls.append(1) or fallback(*a))
    plain = _cap(problem)
    assert calls == [1]
    np.testing.assert_array_equal(plain, _cap(problem, small_pairs=0))  # compiled
    np.testing.assert_array_equal(plain, _cap(problem, small_pairs=0, numpy=True))
    assert calls == [1, 1, 1]
    np.testing.assert_array_equal(plain[[0, 2]], velocities[[0, 2]])  # fixed: untouched
    # Sliding along the lines cannot help: the cluster moves at its fixed members' mean.
    np.testing.assert_array_equal(plain[1], velocities[[0, 2]].mean(axis=0))


def test_watch_keeps_every_pair_its_agents_can_close_within_the_skin():
    """Two agents on a diagonal line, their pair 1.9 skins of closing speed within its limit:
    each moving just under the skin towards the other (no new look) makes it close too fast,
    so the watch must have kept it."""
    skin = fm._WATCH_SKIN_MPS
    unit = np.ones(3) / np.sqrt(3.0)
    i, j, grad = np.array([0]), np.array([1]), -unit[None]  # i at the origin, j along +unit
    v = np.zeros((2, 3))
    limit = np.array([1.9 * skin])
    saved, fm._WATCH_EVERY_PAIR_UP_TO = fm._WATCH_EVERY_PAIR_UP_TO, 0
    try:
        watch = fm._PairWatch(i, j, grad, limit, v, np.ones(2, bool), None)
    finally:
        fm._WATCH_EVERY_PAIR_UP_TO = saved
    moved = v + 0.99 * skin * np.array([unit, -unit])
    assert watch.current(moved) is watch and watch.reference is not moved
    np.testing.assert_array_equal(watch.reference, v)  # within the skin: no new look
    assert -fm.row_dot(grad, moved[[0]] - moved[[1]])[0] > limit[0]
    assert watch.rows.tolist() == [0]
