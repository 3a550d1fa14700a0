"""The ground station's plain-float steps for a few drones against the numpy arithmetic they
stand in for, bit for bit: yaws from quaternions, the mocap history's interpolation, the
measured velocities, the track slots and their velocities, the landing threshold's check."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmhive.config import load_scenario
from swarmhive.estimation import PlatformEstimate
from swarmhive.geometry import yaw_of
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.interface import MocapFrame
from swarmhive.mission.mocap_history import MocapHistory

seeds = st.integers(0, 2**32 - 1)


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 10), seeds)
def test_few_drones_yaws_are_the_array_paths(n, seed):
    """yaw_of of (n, 4) rows on floats against the same rows as one (1, n, 4) batch (the
    vectorised path), not normalised, some rows zero or negated."""
    rng = np.random.default_rng(seed)
    q = rng.normal(0.0, 1.0, (n, 4))
    if n >= 2:
        q[0], q[1] = 0.0, -q[1]
    few, batch = yaw_of(q), yaw_of(q[None])[0]
    assert few.dtype == batch.dtype and few.shape == (n,)
    assert few.tobytes() == batch.tobytes()


def _history(rng, n, frames):
    history, t = MocapHistory(n), 0.0
    for _ in range(frames):
        t += float(rng.choice([0.01, 0.01, 0.0, 0.013]))
        history.add(MocapFrame(t, rng.normal(0.0, 2.0, (n, 3)), rng.normal(0.0, 1.0, (n, 4)),
                               rng.random(n) > 0.2))
    return history, t


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 5), seeds)
def test_history_interpolates_as_the_numpy_rows_do(n, seed):
    """pose_at's position (floats) against (1 - w) before + w after on the rows, and the
    attitude of the nearer frame, at times inside, between, before and after the frames."""
    rng = np.random.default_rng(seed)
    history, t_end = _history(rng, n, 30)
    for t in rng.uniform(-0.1, t_end + 0.1, 20):
        index = int(rng.integers(n))
        frames = [f for f in history._frames if f.valid[index]]
        before = [f for f in frames if f.t_capture <= t]
        after = [f for f in frames if f.t_capture > t]
        got = history.pose_at(index, float(t))
        if before and after:
            b, a = before[-1], after[0]
            span = a.t_capture - b.t_capture
            w = 0.0 if span <= 0 else (t - b.t_capture) / span
            expected = (1 - w) * b.positions[index] + w * a.positions[index]
            assert got is not None
            assert got[0].tobytes() == expected.tobytes()
            assert got[1].tobytes() == (b if w < 0.5 else a).quaternions[index].tobytes()
            assert history.position_at(index, float(t)) == expected.tolist()
        elif got is not None:
            nearest = (before or after)[-1 if before else 0]
            assert got[0].tobytes() == nearest.positions[index].tobytes()


def _station(method: str) -> GroundStation:
    return GroundStation(load_scenario().ground_station, method)


@settings(max_examples=100, deadline=None)
@given(seeds, st.sampled_from(["paper", "predictive"]))
def test_measured_velocities_are_the_rows_differences(seed, method):
    """_measured_velocities (floats) against (positions - pose_at(end - baseline)) / baseline
    row by row, as numpy computed it."""
    rng = np.random.default_rng(seed)
    gs = _station(method)
    gs.mocap, t_end = _history(rng, gs.n, 30)
    gs.mocap.last_seen[:] = t_end  # every drone fresh, so only the history decides
    baseline = gs.config.mission.velocity_baseline_s
    got = gs._measured_velocities(t_end)
    starts = [gs.mocap.pose_at(i, t_end - baseline) for i in range(gs.n)]
    if any(start is None for start in starts):
        assert got is None
        return
    expected = np.array([(gs.mocap.positions[i] - start[0]) / baseline
                         for i, start in enumerate(starts)])
    assert got is not None and got.tobytes() == expected.tobytes()


@settings(max_examples=200, deadline=None)
@given(seeds, st.sampled_from(["paper", "predictive"]), st.floats(-3.0, 3.0))
def test_track_slots_are_the_numpy_goals_and_velocities(seed, method, yaw_rate):
    """_track_slots against the column assignments and the omega x r update on arrays."""
    rng = np.random.default_rng(seed)
    gs = _station(method)
    estimate = PlatformEstimate(0.0, rng.normal(0.0, 3.0, 3), rng.normal(0.0, 1.5, 3),
                                float(rng.uniform(-4, 4)), yaw_rate, np.eye(3) * 1e-4, True, 0.0)
    gs.last_estimate = estimate
    gs._goals_xy = estimate.position[:2] + rng.normal(0.0, 0.3, (gs.n, 2))
    goals, velocity = gs._track_slots(estimate)
    expected = np.column_stack([gs._goals_xy, np.full(gs.n, gs._track_z())])
    assert goals.tobytes() == expected.tobytes()
    expected_v = np.tile(estimate.velocity, (gs.n, 1))
    expected_v[:, 2] = 0.0
    offsets = expected[:, :2] - estimate.position[:2]
    expected_v[:, 0] -= estimate.yaw_rate * offsets[:, 1]
    expected_v[:, 1] += estimate.yaw_rate * offsets[:, 0]
    assert velocity is not None and velocity.tobytes() == expected_v.tobytes()


@settings(max_examples=200, deadline=None)
@given(seeds, st.floats(0.0, 0.3))
def test_landing_threshold_check_is_the_numpy_one(seed, threshold):
    """_within on floats against np.linalg.norm over the live drones' rows, at errors near
    the threshold, with cut drones and a NaN position."""
    rng = np.random.default_rng(seed)
    gs = _station("paper")
    gs._goals_xy = rng.normal(0.0, 1.0, (gs.n, 2))
    positions = np.column_stack([gs._goals_xy + rng.normal(0.0, threshold, (gs.n, 2)),
                                 np.ones(gs.n)])
    gs.cut = rng.random(gs.n) < 0.3
    if rng.random() < 0.2:
        positions[int(rng.integers(gs.n)), 0] = np.nan
    live = ~gs.cut
    errors = np.linalg.norm(positions[live, :2] - gs._goals_xy[live], axis=1)
    assert gs._within(positions, threshold) is bool(np.all(errors <= threshold))
