"""SwarmHealth.screen's plain-float path for small swarms against its numpy one, frame for
frame: the same frames out, the same states (bit for bit) after each."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmhive.config import HealthSpec
from swarmhive.mission import health as health_module
from swarmhive.mission.health import SMALL_SCREEN, SwarmHealth
from swarmhive.mission.interface import MocapFrame

STATES = ("_accepted_p", "_accepted_t", "_accepted_v", "_repeats", "_jumped", "_frozen")


@st.composite
def streams(draw):
    """n drones, a stream of frames with the gate's edge cases: drones unseen at first, rows
    repeated bit for bit (a frozen stream), jumps, cut drones, a noiseless mocap, setpoints
    near and far, and frames captured at the same time or out of order."""
    n = draw(st.integers(1, SMALL_SCREEN))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    noise = draw(st.sampled_from([0.0, 0.0005]))
    frames, t = [], 0.0
    p = rng.uniform(-2.0, 2.0, (n, 3))
    for _ in range(draw(st.integers(1, 40))):
        t += draw(st.sampled_from([0.01, 0.01, 0.0, -0.005, 0.3]))
        kind = draw(st.sampled_from(["move", "move", "repeat", "jump", "drift"]))
        if kind == "move":
            p = p + rng.normal(0.0, 0.01, (n, 3))
        elif kind == "jump":
            p = p.copy()
            p[rng.integers(n)] += rng.normal(0.0, 1.0, 3)
        elif kind == "drift":
            p = p + rng.normal(0.0, 0.05, (n, 3))
        valid = rng.random(n) > 0.15
        flown = None if draw(st.booleans()) else rng.random(n) > 0.3
        setpoints = (None if draw(st.booleans())
                     else p + rng.choice([0.0, 1e-7, 0.1], (n, 1)) * rng.normal(size=(n, 3)))
        frames.append((MocapFrame(t, p.copy(), np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)), valid),
                       flown, setpoints))
    return n, noise, frames


@settings(max_examples=200, deadline=None)
@given(streams())
def test_small_swarm_screen_is_the_numpy_screen(stream):
    n, noise, frames = stream
    spec = HealthSpec(mocap_position_noise_m=noise, frozen_frames=3)
    floats, arrays = SwarmHealth(n, spec), SwarmHealth(n, spec)
    for frame, flown, setpoints in frames:
        for health in (floats, arrays):
            health._setpoints = None if setpoints is None else setpoints.copy()
        out_floats = floats._screen_floats(frame, flown)
        out_arrays = arrays._screen_arrays(frame, flown)
        assert (out_floats is frame) == (out_arrays is frame)
        np.testing.assert_array_equal(out_floats.valid, out_arrays.valid)
        assert floats.mocap_rejected == arrays.mocap_rejected
        for name in STATES:
            a, b = getattr(floats, name), getattr(arrays, name)
            assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name


def test_screen_takes_the_float_path_up_to_small_screen(monkeypatch):
    taken = []
    monkeypatch.setattr(SwarmHealth, "_screen_floats", lambda self, f, fl: taken.append("f"))
    monkeypatch.setattr(SwarmHealth, "_screen_arrays", lambda self, f, fl: taken.append("a"))
    for n in (1, SMALL_SCREEN, SMALL_SCREEN + 1):
        frame = MocapFrame(0.0, np.zeros((n, 3)), np.tile([0.0, 0, 0, 1], (n, 1)),
                           np.ones(n, bool))
        SwarmHealth(n, HealthSpec()).screen(frame)
    assert taken == ["f", "f", "a"]


UPDATE_STATES = ("_link_lost_since", "_resting_since", "_last_seen", "unreachable", "retired")


@settings(max_examples=200, deadline=None)
@given(st.integers(1, SMALL_SCREEN), st.integers(0, 2**32 - 1))
def test_small_swarm_update_is_the_numpy_update(n, seed):
    """SwarmHealth.update's float clocks against numpy's over a stream of ticks: links lost
    and back, drones unseen (never, or for long), the ground station's own stalls (gaps
    beyond max_tick_gap_s), resting and moving drones; the same retirements and states."""
    rng = np.random.default_rng(seed)
    spec = HealthSpec()
    floats, arrays = SwarmHealth(n, spec), SwarmHealth(n, spec)
    t, last_seen = 0.0, np.full(n, -np.inf)
    for _ in range(60):
        t += rng.choice([0.02, 0.02, 0.5, 1.5])
        seen = rng.random(n) < 0.8
        last_seen = np.where(seen, t - rng.uniform(0.0, 0.01, n), last_seen)
        link_ok = rng.random(n) < 0.9
        velocity = rng.normal(0.0, 0.05, (n, 3)) * (rng.random((n, 1)) < 0.5)
        watch = ~floats.retired
        results = []
        for health, limit in ((floats, SMALL_SCREEN), (arrays, 0)):
            health._accepted_v = velocity.copy()
            health_module.SMALL_SCREEN = limit  # 0: the numpy path
            try:
                results.append(health.update(t, last_seen.copy(), np.zeros((n, 3)), link_ok,
                                             watch.copy()))
            finally:
                health_module.SMALL_SCREEN = SMALL_SCREEN
        assert results[0] == results[1]
        for name in UPDATE_STATES:
            a, b = getattr(floats, name), getattr(arrays, name)
            assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name
