import numpy as np

from swarmhive.config import LatencyModel
from swarmhive.vision import PiLatencyModel


def test_latency_mean_and_spread_follow_the_model():
    spec = LatencyModel(processing_mean_s=0.040, processing_std_s=0.008, link_mean_s=0.005,
                        link_std_s=0.002)
    model = PiLatencyModel(spec, np.random.default_rng(3))
    samples = np.array([model.sample() for _ in range(4000)])
    assert abs(samples.mean() - 0.045) < 0.001
    assert abs(samples.std() - np.hypot(0.008, 0.002)) < 0.001
    assert samples.min() >= 0.0


def test_latency_is_never_negative_and_reproducible_from_the_seed():
    spec = LatencyModel(processing_mean_s=0.001, processing_std_s=0.01, link_mean_s=0.0,
                        link_std_s=0.01)
    first = [PiLatencyModel(spec, np.random.default_rng(9)).sample() for _ in range(3)]
    again = [PiLatencyModel(spec, np.random.default_rng(9)).sample() for _ in range(3)]
    assert first == again
    model = PiLatencyModel(spec, np.random.default_rng(1))
    assert min(model.sample() for _ in range(500)) >= 0.0


def test_split_draws_processing_then_link_with_their_own_means():
    spec = LatencyModel(processing_mean_s=0.030, processing_std_s=0.001, link_mean_s=0.010,
                        link_std_s=0.001)
    model = PiLatencyModel(spec, np.random.default_rng(4))
    processing, link = np.array([model.sample_split() for _ in range(2000)]).T
    assert abs(processing.mean() - 0.030) < 2e-4 and abs(link.mean() - 0.010) < 2e-4
