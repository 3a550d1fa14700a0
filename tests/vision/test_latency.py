"""The Pi latency model: readout, mode-dependent compute, link."""

import numpy as np

from swarmhive.config import LatencyModel
from swarmhive.vision import PiLatencyModel


def test_tracking_mode_computes_faster_than_a_full_frame_search():
    spec = LatencyModel(full_frame_compute_mean_s=0.025, roi_compute_mean_s=0.009,
                        compute_std_fraction=0.2)
    model = PiLatencyModel(spec, np.random.default_rng(0))
    full = np.array([model.sample_compute(tracking=False) for _ in range(4000)])
    roi = np.array([model.sample_compute(tracking=True) for _ in range(4000)])
    assert abs(full.mean() - 0.025) < 5e-4 and abs(roi.mean() - 0.009) < 2e-4
    assert abs(full.std() - 0.005) < 5e-4


def test_total_delay_adds_readout_compute_and_link():
    spec = LatencyModel(readout_s=0.012, full_frame_compute_mean_s=0.03,
                        compute_std_fraction=0.0, link_mean_s=0.005, link_std_s=0.0)
    model = PiLatencyModel(spec, np.random.default_rng(1))
    assert model.sample(tracking=False) == 0.012 + 0.03 + 0.005


def test_delays_are_never_negative_and_reproducible_from_the_seed():
    spec = LatencyModel(full_frame_compute_mean_s=0.001, compute_std_fraction=5.0,
                        link_mean_s=0.0, link_std_s=0.01)
    a = [PiLatencyModel(spec, np.random.default_rng(7)).sample() for _ in range(3)]
    draws = [PiLatencyModel(spec, np.random.default_rng(7)).sample_compute(False)
             for _ in range(200)]
    assert min(draws) >= 0.0
    assert a == [PiLatencyModel(spec, np.random.default_rng(7)).sample() for _ in range(3)]
