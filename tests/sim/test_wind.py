"""Dryden gusts (sim/wind.py): each axis a first-order process with the stated intensity
(vertical half of it) and the correlation time L / V of the stated length scale and wind speed."""

from __future__ import annotations

import numpy as np
import pytest

from swarmhive.config import WindSpec
from swarmhive.sim.wind import WindField


def _gusts(spec: WindSpec, dt: float, n: int, seed: int = 0) -> np.ndarray:
    field = WindField(spec, np.random.default_rng(seed))
    return np.array([field.update(dt) for _ in range(n)]) - np.asarray(spec.mean_mps)


def _autocorrelation(x: np.ndarray, lag: int) -> float:
    x = x - x.mean()
    return float(np.dot(x[:-lag], x[lag:]) / np.dot(x, x))


def test_gusts_have_the_stated_intensity_and_correlation_time():
    sigma, length_m, mean = 0.5, 10.0, (2.0, 0.0, 0.0)  # time constant 10 m / 2 m/s = 5 s
    dt = 0.1
    gusts = _gusts(WindSpec(mean_mps=mean, gust_intensity_mps=sigma,
                            gust_length_scale_m=length_m), dt, 100_000)  # 10 000 s, 2000 tau
    assert gusts.std(axis=0) == pytest.approx([sigma, sigma, sigma / 2], rel=0.1)
    assert np.abs(gusts.mean(axis=0)).max() < 0.1  # zero-mean about the mean wind
    lag = int(round(5.0 / dt))
    for axis in range(3):
        assert _autocorrelation(gusts[:, axis], lag) == pytest.approx(np.exp(-1.0), abs=0.08)
        assert _autocorrelation(gusts[:, axis], 4 * lag) < 0.12  # gone after a few tau


def test_a_calm_day_correlates_over_l_over_1_m_s_and_no_intensity_means_no_gusts():
    calm = WindField(WindSpec(gust_intensity_mps=0.3, gust_length_scale_m=10.0),
                     np.random.default_rng(1))
    assert calm.time_constant_s == pytest.approx(10.0)
    steady = _gusts(WindSpec(mean_mps=(3.0, 0.0, 0.0)), 0.01, 1000)
    assert np.all(steady == 0.0)
