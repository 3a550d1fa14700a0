"""The compiled pair search against the numpy rule it replaces, and numba kept out of the
paper's three-drone swarm."""

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmhive.config import PlannerSpec
from swarmhive.planning import apf, compiled
from swarmhive.planning import failure_modes as fm


def _numpy_near_pairs(points, cutoff, scale):
    """The rule: every triu pair, its scaled offset's row_dot against cutoff * cutoff."""
    i, j = np.triu_indices(len(points), 1)
    offset = (points[i] - points[j]) * scale
    near = fm.row_dot(offset, offset) <= cutoff * cutoff
    return i[near], j[near]


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 80), st.integers(0, 2**32 - 1), st.sampled_from([0.5, 1.0, 1.5]),
       st.floats(0.0, 2.0), st.booleans())
def test_compiled_pairs_are_the_numpy_rules_pairs(n, seed, stretch, cutoff, with_nan):
    rng = np.random.default_rng(seed)
    points = rng.uniform(0.0, 2.0, (n, 3))
    if n and rng.random() < 0.3:
        points[rng.integers(n)] = points[0]  # coincident bodies
    if n and with_nan:
        points[rng.integers(n), rng.integers(3)] = np.nan  # a lost drone: in no pair
    scale = fm.metric_scale(stretch)
    got = compiled.near_pairs(points, scale, cutoff)
    want = _numpy_near_pairs(points, cutoff, scale)
    assert got[0].dtype == np.intp and got[1].dtype == np.intp
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[1], want[1])


def test_the_planner_takes_the_compiled_search_between_a_few_agents_and_the_kd_tree():
    scale = fm.metric_scale(1.5)
    rng = np.random.default_rng(3)
    for n in (apf.SMALL_PAIR_LIMIT + 1, apf.DENSE_PAIR_LIMIT):
        points = rng.uniform(0.0, n ** (1 / 3) * 0.3, (n, 3))
        got = apf.candidate_pairs(points, 0.5, scale)
        want = _numpy_near_pairs(points, 0.5, scale)
        assert len(want[0]) > 0
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])


def test_a_three_drone_flight_never_imports_numba():
    """The paper's swarm (and every trial of it) pays neither numba's import nor a compile."""
    code = """
import sys
import numpy as np
from swarmhive.config import PlannerSpec
from swarmhive.planning import ApfPlanner
planner = ApfPlanner(PlannerSpec(), np.array([0.12, 0.07, 0.07]))
positions = np.array([[0.0, 0.0, 1.0], [0.2, 0.0, 1.0], [0.0, 0.2, 1.0]])
for _ in range(50):
    out = planner.step(positions, positions[::-1] + 0.3, 0.02)
    positions = positions + out.velocity * 0.02
print("numba" in sys.modules)
"""
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True)
    assert result.stdout.strip() == "False"


@pytest.mark.parametrize("n", [apf.SMALL_PAIR_LIMIT + 1, 40])
def test_a_planner_compiles_every_loop_before_its_first_tick(n):
    """ApfPlanner's construction compiles (or loads) every loop the swarm flies through
    (apf.warm_up): a flight afterwards, fed read-only, strided and Fortran-ordered arrays with
    and without measured velocities, a floor and inactive drones, compiles nothing more. In
    a fresh process, where nothing was compiled before."""
    code = """
import numpy as np
from swarmhive.config import PlannerSpec
from swarmhive.planning import ApfPlanner, compiled
from numba.core.registry import CPUDispatcher

def signatures():
    return {name: len(f.signatures) for name, f in vars(compiled).items()
            if isinstance(f, CPUDispatcher)}

n = {n}
radii = np.full(n, 0.07)
planner = ApfPlanner(PlannerSpec(), radii, yield_weights=np.linspace(0.0, 1.0, n))
before = signatures()
rng = np.random.default_rng(3)
positions = np.asfortranarray(rng.uniform(0.0, 1.0, (n, 3)) + [0.0, 0.0, 1.0])
goals = np.repeat(positions[::-1], 2, axis=0)[::2]  # a strided view
goals.setflags(write=False)
for tick in range(40):
    active = np.broadcast_to(np.array(tick % 7 != 3), (n,))  # read-only, stride 0
    measured = None if tick % 2 else np.asfortranarray(planner._velocity)
    floor = [None, 0.2, np.full(n, 1.1)][tick % 3]
    out = planner.step(positions, goals, 0.02, active=active, floor_z=floor,
                       measured_velocities=measured)
    positions = np.asfortranarray(positions + out.velocity * 0.02)
after = signatures()
assert all(before[name] > 0 for name in ("steer", "settle", "cap_passes", "near_pairs",
                                          "pair_geometry", "pair_repulsion")), before
print(after == before, before, after)
"""
    result = subprocess.run([sys.executable, "-c", code.replace("{n}", str(n))],
                            capture_output=True, text=True, check=True)
    assert result.stdout.startswith("True"), result.stdout


def test_the_compiled_loops_run_where_numba_can_write_no_cache():
    """A read-only install with no writable home: numba finds no cache folder, and the swarm
    still flies, compiled in the process (in a fresh one, the locators taken away)."""
    code = """
import numba.core.caching
numba.core.caching.CacheImpl._locator_classes = []
import numpy as np
from swarmhive.config import PlannerSpec
from swarmhive.planning import ApfPlanner
n = 9
planner = ApfPlanner(PlannerSpec(), np.full(n, 0.07))
positions = np.random.default_rng(0).uniform(0.0, 1.0, (n, 3))
out = planner.step(positions, positions[::-1], 0.02)
print(np.isfinite(out.velocity).all())
"""
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0 and result.stdout.strip() == "True", result.stderr[-2000:]


@st.composite
def crowded_swarms(draw):
    """More agents than the plain-arithmetic path takes, crowded so that many pairs are inside
    the field's radius; coincident bodies, yield weights, stretch and goal-aware zones varied."""
    n = draw(st.integers(apf.SMALL_PAIR_LIMIT + 1, 120))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    positions = rng.uniform(0.0, n ** (1 / 3) * draw(st.floats(0.1, 0.5)), (n, 3))
    if rng.random() < 0.3:
        positions[1] = positions[0]
    goals = positions + rng.normal(0.0, 0.3, (n, 3))
    radii = np.where(rng.random(n) < 0.2, 0.12, 0.07)
    weights = rng.choice([0.0, 0.5, 1.0], n) if draw(st.booleans()) else None
    spec = PlannerSpec(vertical_stretch=draw(st.sampled_from([1.0, 1.5])),
                       goal_aware_influence=draw(st.booleans()))
    return positions, goals, radii, weights, spec


@settings(max_examples=150, deadline=None)
@given(crowded_swarms())
def test_compiled_field_is_the_numpy_field(swarm):
    positions, goals, radii, weights, spec = swarm
    scale = fm.metric_scale(spec.vertical_stretch)
    pairs = apf.candidate_pairs(positions, spec.d0_m + 0.5, scale)  # the cap's wider pairs too

    def field():
        return apf._field(positions, goals, radii, spec, goals, pairs, weights,
                          with_potential=False)

    compiled_field = field()
    saved, apf.COMPILED_PAIRS = apf.COMPILED_PAIRS, False
    try:
        numpy_field = field()
    finally:
        apf.COMPILED_PAIRS = saved
    for name in ("i", "j", "grad", "clearance"):
        np.testing.assert_array_equal(getattr(compiled_field[3], name),
                                      getattr(numpy_field[3], name))
    np.testing.assert_array_equal(compiled_field[2], numpy_field[2])
    assert np.abs(numpy_field[2]).max() > 0  # the field acts


def _fly(n, seed):
    """A swarm of n scattered about, each drone's goal another's start on its side; drone 0's
    goal straight behind drone 1, landed (inactive) on its line (a local minimum: an escape, as
    in test_failure_modes); a floor some fly below (climbs), a few drones inactive for a while,
    measured velocities: the planner's setpoints, flags and state tick by tick, 150 ticks."""
    from swarmhive.planning import ApfPlanner

    rng = np.random.default_rng(seed)
    radii = np.where(rng.random(n) < 0.2, 0.12, 0.07)
    positions = rng.uniform(-2.0, 2.0, (n, 3)) * [1.0, 1.0, 0.1] + [0.0, 0.0, 1.0]
    positions[2:, 1] += np.where(positions[2:, 1] < 0, -0.8, 0.8)  # clear of drone 0's line
    positions[:2] = [[0.0, 0.0, 1.0], [0.5, 0.0, 1.0]]
    order = np.arange(n)
    for side in (positions[:, 1] < -0.5, positions[:, 1] > 0.5):  # nobody crosses its line
        order[side] = rng.permutation(order[side])
    goals = positions[order]
    goals[0] = [1.2, 0.0, 1.0]
    planner = ApfPlanner(PlannerSpec(), radii, yield_weights=rng.choice([0.0, 1.0], n))
    floor = np.where(rng.random(n) < 0.3, 1.05, 0.2)
    floor[:2] = 0.2
    measurement_noise = rng.normal(0.0, 0.01, (150, n, 3))
    measurement_noise[:, :2] = 0.0  # drone 0 stalls: nothing shakes it off its line
    trace = []
    for tick in range(150):
        active = np.ones(n, bool)
        active[1] = False
        if 20 <= tick < 40:
            active[-max(1, n // 5):] = False
        out = planner.step(positions, goals, 0.02, active=active, floor_z=floor,
                           measured_velocities=planner._velocity + measurement_noise[tick])
        trace.append((out.position, out.velocity, out.acceleration, out.overridden,
                      out.local_minimum, out.oscillating, planner._reversals.copy(),
                      planner._escape_side.copy(), planner._stalled_s.copy()))
        noise = rng.normal(0.0, 0.002, (n, 3))
        noise[:2] = 0.0  # drone 0 stays on its line
        positions = positions + np.where(active[:, None], out.velocity * 0.02 + noise, 0.0)
    return trace


def _fly_both(n, seed):
    """_fly compiled, then on the numpy code (the braking cap's numpy passes included): both
    traces, asserted equal tick for tick."""
    compiled_trace = _fly(n, seed)
    saved, apf.COMPILED_PAIRS = apf.COMPILED_PAIRS, False
    saved_cap = fm._cap_compiled
    fm._cap_compiled = (lambda v, movable, pairs, grad, gap, brake, dt, passes, top, tau, w:
                        fm._cap_numpy(v, movable, pairs, grad,
                                      fm.braking_speed_limit(gap, brake, dt, tau), passes, top, w))
    try:
        numpy_trace = _fly(n, seed)
    finally:
        apf.COMPILED_PAIRS, fm._cap_compiled = saved, saved_cap
    for got, want in zip(compiled_trace, numpy_trace, strict=True):
        for a, b in zip(got, want, strict=True):
            np.testing.assert_array_equal(a, b)
    return numpy_trace


@settings(max_examples=6, deadline=None)
@given(st.sampled_from([9, 30, 100]), st.integers(0, 1000))
def test_the_planner_flies_the_same_setpoints_compiled_or_not(n, seed):
    """ApfPlanner.step tick for tick, braking cap and yield weights included."""
    _fly_both(n, seed)


@pytest.mark.parametrize("n", [9, 100])
def test_the_compared_flight_takes_every_branch(n):
    """The flight compared above overrides (the cap, the floor), escapes a local minimum and
    counts force reversals: the compiled steer, cap and settle each meet their branches."""
    trace = _fly_both(n, 1)
    assert any(tick[3].any() for tick in trace)
    assert any(tick[4].any() for tick in trace)
    assert any(tick[6].any() for tick in trace)
