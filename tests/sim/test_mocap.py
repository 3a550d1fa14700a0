"""Motion capture: rate, capture stamps, latency, noise and dropouts; drones only."""

import numpy as np
import pytest

from swarmhive.config import MocapSpec, load_scenario
from swarmhive.sim.mocap import MocapSystem
from swarmhive.sim.world import World

START = np.array([[-3.0, 0.0, 0.0], [-3.0, 0.5, 0.0], [-3.0, -0.5, 0.0]])


def test_frames_come_at_the_rate_stamped_with_capture_time_after_the_latency():
    scenario = load_scenario().with_overrides(**{"mocap.rate_hz": 100.0,
                                                 "mocap.latency_s": 0.012})
    world = World(scenario, np.random.default_rng(0), START, np.zeros(3))
    world.step_to(0.5)
    frames = world.pop_mocap()
    captures = np.array([f.t_capture for f in frames])
    np.testing.assert_allclose(np.diff(captures), 0.01, atol=1e-9)
    assert captures[0] == 0.0
    # Everything captured by t - latency has arrived, nothing later.
    assert captures[-1] == pytest.approx(0.5 - 0.012, abs=0.0101)
    assert captures[-1] <= 0.5 - 0.012 + 1e-9
    assert world.pop_mocap() == []  # popped frames are gone
    assert all(f.positions.shape == (3, 3) and f.quaternions.shape == (3, 4) for f in frames)


def test_noise_has_the_specified_spread_and_the_pose_stays_unbiased():
    spec = MocapSpec(position_noise_m=0.002, attitude_noise_rad=0.01, latency_s=0.0)
    mocap = MocapSystem(spec, 50, np.random.default_rng(1))
    truth_p = np.zeros((50, 3))
    truth_q = np.tile([0.0, 0.0, np.sin(0.3), np.cos(0.3)], (50, 1))
    for k in range(100):
        mocap.capture(0.01 * k, truth_p, truth_q)
    frames = mocap.pop(10.0)
    p = np.array([f.positions for f in frames])
    q = np.array([f.quaternions for f in frames])
    assert p.std() == pytest.approx(0.002, rel=0.05)
    assert abs(p.mean()) < 1e-4
    np.testing.assert_allclose(np.linalg.norm(q, axis=2), 1.0, atol=1e-12)
    # Angle between measured and true attitude: rotation-vector noise, 3 axes of 0.01 rad.
    dot = np.abs(np.einsum("fnk,nk->fn", q, truth_q))
    angle = 2 * np.arccos(np.clip(dot, -1, 1))
    assert np.sqrt(np.mean(angle**2)) == pytest.approx(0.01 * np.sqrt(3), rel=0.05)


def test_dropouts_mark_rows_invalid_and_repeat_the_last_pose():
    spec = MocapSpec(position_noise_m=0.0, attitude_noise_rad=0.0, dropout_prob=0.3)
    mocap = MocapSystem(spec, 4, np.random.default_rng(2))
    truth_q = np.tile([0.0, 0.0, 0.0, 1.0], (4, 1))
    for k in range(1000):
        mocap.capture(0.01 * k, np.full((4, 3), float(k)), truth_q)
    frames = mocap.pop(100.0)
    valid = np.array([f.valid for f in frames])
    assert 1 - valid.mean() == pytest.approx(0.3, abs=0.03)
    for prev, frame in zip(frames[:-1], frames[1:], strict=True):
        stale = ~frame.valid
        np.testing.assert_array_equal(frame.positions[stale], prev.positions[stale])
        np.testing.assert_array_equal(frame.positions[~stale, 0],
                                      round(frame.t_capture / 0.01))
