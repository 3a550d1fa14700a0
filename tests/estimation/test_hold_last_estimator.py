"""The paper's hold-last estimator: the last pose, unmoved, with an optional velocity."""

from __future__ import annotations

import numpy as np
import pytest
from platform_streams import measurement_stream, straight_line

from swarmhive.estimation import HoldLastEstimator, PlatformMeasurement, make_estimator


def test_hold_last_reports_last_measurement_without_prediction() -> None:
    estimator = HoldLastEstimator()
    assert not estimator.estimate(0.0).valid
    estimator.update(PlatformMeasurement(1.0, [1.0, 2.0, 0.7], 0.3))
    estimator.update(PlatformMeasurement(1.05, [1.1, 2.0, 0.7], 0.31))
    estimate = estimator.estimate(1.5)
    np.testing.assert_array_equal(estimate.position, [1.1, 2.0, 0.7])
    np.testing.assert_array_equal(estimate.velocity, np.zeros(3))
    assert estimate.yaw == pytest.approx(0.31)
    assert estimate.yaw_rate == 0.0
    assert estimate.age_s == pytest.approx(0.45)
    assert estimate.valid


def test_hold_last_ignores_a_stale_measurement() -> None:
    estimator = HoldLastEstimator()
    assert estimator.update(PlatformMeasurement(1.0, [1.0, 0.0, 0.7], 0.0))
    assert not estimator.update(PlatformMeasurement(0.9, [0.0, 0.0, 0.7], 0.0))
    np.testing.assert_array_equal(estimator.estimate(1.1).position, [1.0, 0.0, 0.7])


def test_finite_difference_velocity_without_extrapolating_position() -> None:
    truth = straight_line((1.0, 0.5))
    arrivals = measurement_stream(truth, np.random.default_rng(11), 4.0, rate_hz=20.0,
                                  noise_m=0.005)
    estimator = make_estimator("hold_last", finite_difference_velocity=True)
    newest = None
    for arrival in arrivals:
        if estimator.update(arrival.measurement):
            newest = arrival.measurement
    estimate = estimator.estimate(4.2)
    # 5 mm noise differenced over 50 ms and low-passed at 0.2 s: within 0.1 m/s.
    np.testing.assert_allclose(estimate.velocity, [1.0, 0.5, 0.0], atol=0.1)
    np.testing.assert_array_equal(estimate.position, newest.position)


def test_hold_last_goes_invalid_after_max_prediction_time() -> None:
    estimator = HoldLastEstimator()
    estimator.update(PlatformMeasurement(0.0, [0.0, 0.0, 0.7], 0.0))
    assert estimator.estimate(estimator.spec.max_prediction_s - 0.01).valid
    assert not estimator.estimate(estimator.spec.max_prediction_s + 0.01).valid


def test_predicted_measurement_reports_larger_covariance() -> None:
    estimator = HoldLastEstimator()
    estimator.update(PlatformMeasurement(0.0, [0.0, 0.0, 0.7], 0.0))
    detected_std = estimator.estimate(0.0).horizontal_std_m
    estimator.update(PlatformMeasurement(0.05, [0.0, 0.0, 0.7], 0.0, predicted=True))
    assert estimator.estimate(0.05).horizontal_std_m > 2 * detected_std
