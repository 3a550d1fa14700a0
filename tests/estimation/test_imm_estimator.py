"""The IMM platform estimator on synthetic tracks against truth: a steady line, a hard brake to
a standstill, and a turn; the constant-velocity Kalman filter on the same fixes as reference."""

import numpy as np
import pytest
from platform_streams import brake_and_stop, circle, measurement_stream, straight_line

from swarmhive.estimation import ImmPlatformEstimator, KalmanPlatformEstimator, make_estimator

SEEDS = range(5)


def _errors(truth, estimator, seed, duration_s):
    """(times of arrival, horizontal error of the estimate at arrival (m)) over one stream."""
    rng = np.random.default_rng(seed)
    times, errors = [], []
    for arrival in measurement_stream(truth, rng, duration_s, rate_hz=30.0, noise_m=0.01):
        estimator.update(arrival.measurement)
        estimate = estimator.estimate(arrival.t_arrival)
        times.append(arrival.t_arrival)
        errors.append(np.linalg.norm(estimate.position[:2]
                                     - truth.position(arrival.t_arrival)[:2]))
    return np.array(times), np.array(errors)


def _rms(times, errors, start_s, end_s):
    window = (times >= start_s) & (times <= end_s)
    return float(np.sqrt(np.mean(errors[window] ** 2)))


@pytest.mark.parametrize("seed", SEEDS)
def test_after_a_hard_brake_the_imm_is_closer_to_truth_than_the_kalman_filter(seed):
    # 1.5 m/s braking at 2 m/s^2 from t = 4 s: stopped at 4.75 s.
    truth = brake_and_stop(1.5, 2.0, 4.0)
    imm = _rms(*_errors(truth, ImmPlatformEstimator(), seed, 7.0), 4.0, 5.5)
    kalman = _rms(*_errors(truth, KalmanPlatformEstimator(), seed, 7.0), 4.0, 5.5)
    assert imm < 0.8 * kalman
    assert imm < 0.03


@pytest.mark.parametrize("seed", SEEDS)
def test_the_stationary_mode_takes_over_after_a_stop(seed):
    truth = brake_and_stop(1.5, 2.0, 4.0)
    estimator = ImmPlatformEstimator()
    rng = np.random.default_rng(seed)
    driving, stopped = None, None
    for arrival in measurement_stream(truth, rng, 7.0, rate_hz=30.0, noise_m=0.01):
        estimator.update(arrival.measurement)
        if driving is None and arrival.measurement.t_capture >= 3.9:
            driving = estimator.mode_probabilities()
    stopped = estimator.mode_probabilities()
    assert driving is not None and driving["stationary"] < 0.05
    assert stopped["stationary"] > 0.8  # two seconds after the stop
    assert np.linalg.norm(estimator.estimate(7.0).velocity) < 0.05


@pytest.mark.parametrize("truth", [straight_line((1.5, 0.0)), circle(2.0, 1.0)],
                         ids=["line", "circle"])
def test_on_a_steady_line_and_a_turn_the_imm_matches_the_kalman_filter(truth):
    for seed in SEEDS:
        imm = _rms(*_errors(truth, ImmPlatformEstimator(), seed, 8.0), 1.5, 8.0)
        kalman = _rms(*_errors(truth, KalmanPlatformEstimator(), seed, 8.0), 1.5, 8.0)
        assert imm < 1.2 * kalman + 0.002
        assert imm < 0.015


def test_the_imm_reports_its_uncertainty_about_the_manoeuvre_in_a_brake():
    # Half a second into the brake the modes disagree: the prediction 0.3 s ahead is less
    # certain than it was during the steady drive before.
    truth = brake_and_stop(1.5, 2.0, 4.0)
    estimator = ImmPlatformEstimator()
    spread = {}
    for arrival in measurement_stream(truth, np.random.default_rng(0), 4.6, rate_hz=30.0,
                                      noise_m=0.01):
        estimator.update(arrival.measurement)
        t = arrival.measurement.t_capture
        spread[t] = estimator.estimate(t + 0.3).horizontal_std_m
    steady = np.median([s for t, s in spread.items() if 3.0 < t < 4.0])
    braking = max(s for t, s in spread.items() if 4.2 < t)
    assert braking > 1.3 * steady


def test_make_estimator_builds_the_imm_and_it_rewinds_late_fixes():
    estimator = make_estimator("imm")
    assert isinstance(estimator, ImmPlatformEstimator)
    truth = straight_line((1.0, 0.0))
    arrivals = measurement_stream(truth, np.random.default_rng(3), 3.0, rate_hz=30.0,
                                  latency_std_s=0.03)
    in_capture_order = ImmPlatformEstimator()
    for arrival in arrivals:
        estimator.update(arrival.measurement)
    for arrival in sorted(arrivals, key=lambda a: a.measurement.t_capture):
        in_capture_order.update(arrival.measurement)
    late = [a.measurement.t_capture for a in arrivals]
    assert late != sorted(late)  # the stream does arrive out of order
    np.testing.assert_allclose(estimator.estimate(3.0).position,
                               in_capture_order.estimate(3.0).position, atol=1e-9)
