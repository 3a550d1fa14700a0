"""The predictive estimator: convergence, latency compensation, gating, out-of-order input."""

from __future__ import annotations

import numpy as np
import pytest
from platform_streams import Arrival, Truth, circle, measurement_stream, straight_line

from swarmhive.config import EstimatorSpec
from swarmhive.estimation import (
    HoldLastEstimator,
    KalmanPlatformEstimator,
    PlatformEstimator,
    PlatformMeasurement,
    make_estimator,
)
from swarmhive.geometry import wrap_angle

CONTROL_PERIOD_S = 0.02  # the ground station's 50 Hz tick (MissionSpec.control_rate_hz)


def fly_stream(estimator: PlatformEstimator, truth: Truth, arrivals: list[Arrival],
               duration_s: float, settle_s: float = 2.0) -> dict[str, np.ndarray]:
    """Feed measurements as they arrive and ask for the estimate at every control tick, as the
    mission does. Returns the errors at the ticks after `settle_s`."""
    horizontal, velocity, yaw, yaw_rate = [], [], [], []
    i = 0
    for t in np.arange(0.0, duration_s, CONTROL_PERIOD_S):
        while i < len(arrivals) and arrivals[i].t_arrival <= t:
            estimator.update(arrivals[i].measurement)
            i += 1
        estimate = estimator.estimate(t)
        if t >= settle_s:
            horizontal.append(np.linalg.norm((estimate.position - truth.position(t))[:2]))
            velocity.append(np.linalg.norm((estimate.velocity - truth.velocity(t))[:2]))
            yaw.append(abs(wrap_angle(estimate.yaw - truth.yaw(t))))
            yaw_rate.append(estimate.yaw_rate)
    return {"horizontal": np.array(horizontal), "velocity": np.array(velocity),
            "yaw": np.array(yaw), "yaw_rate": np.array(yaw_rate)}


def rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


@pytest.mark.parametrize("rate_hz", [15.0, 30.0])
def test_kalman_converges_on_constant_velocity_target(rate_hz: float) -> None:
    truth = straight_line((1.5, 0.5))
    arrivals = measurement_stream(truth, np.random.default_rng(1), 10.0, rate_hz=rate_hz)
    errors = fly_stream(KalmanPlatformEstimator(), truth, arrivals, 10.0)
    # 2 cm measurement noise per axis (2.8 cm horizontal): filtering must beat it.
    assert rms(errors["horizontal"]) < 0.025
    assert rms(errors["velocity"]) < 0.12  # m/s, of a 1.58 m/s target
    assert rms(errors["yaw"]) < 0.02  # rad, with 0.02 rad yaw noise


@pytest.mark.parametrize("rate_hz", [15.0, 30.0])
def test_kalman_tracks_turning_target_on_two_metre_circle(rate_hz: float) -> None:
    truth = circle(radius_m=2.0, speed_mps=1.0)
    arrivals = measurement_stream(truth, np.random.default_rng(2), 12.0, rate_hz=rate_hz)
    estimator = KalmanPlatformEstimator()
    errors = fly_stream(estimator, truth, arrivals, 12.0)
    assert rms(errors["horizontal"]) < 0.035
    assert rms(errors["velocity"]) < 0.2  # the CV model lags the 0.5 m/s^2 turn a little
    assert rms(errors["yaw"]) < 0.03
    # rad/s, about v / r = 0.5 rad/s; the yaw filter's 0.8 rad/s^2 process noise, raised for
    # the S-curve's turns, leaves more yaw-rate noise here than 0.5 did.
    assert rms(errors["yaw_rate"] - 0.5) < 0.1
    # The turn must not look like outliers: the p = 0.999 gate rejects ~0.1 % of good fixes.
    assert estimator.rejections <= 0.01 * len(arrivals)


def test_latency_compensation_removes_lag_error_of_delayed_stream() -> None:
    speed, latency = 1.5, 0.12  # m/s; s, a slow Pi plus link
    truth = straight_line((speed, 0.0))
    arrivals = measurement_stream(truth, np.random.default_rng(3), 8.0, rate_hz=20.0,
                                  latency_mean_s=latency, latency_std_s=0.0)
    hold = fly_stream(HoldLastEstimator(), truth, arrivals, 8.0)
    kalman = fly_stream(KalmanPlatformEstimator(), truth, arrivals, 8.0)
    lag_error = float(np.mean(hold["horizontal"]))
    # Hold-last lags by v * (latency + on average half a frame period, 25 ms).
    assert lag_error == pytest.approx(speed * (latency + 0.025), rel=0.15)
    assert float(np.mean(kalman["horizontal"])) < 0.15 * lag_error


def test_gate_rejects_planted_outlier_detection() -> None:
    truth = straight_line((1.0, 0.0))
    arrivals = measurement_stream(truth, np.random.default_rng(4), 4.0, rate_hz=20.0)
    estimator = KalmanPlatformEstimator()
    planted_at = 3.0
    verdicts = {}
    for arrival in arrivals:
        m = arrival.measurement
        if abs(m.t_capture - planted_at) < 1e-9:
            m = PlatformMeasurement(m.t_capture, m.position + [0.0, 0.5, 0.0], m.yaw)
        verdicts[m.t_capture] = estimator.update(m)
    assert verdicts[planted_at] is False
    assert estimator.rejections == 1
    assert sum(verdicts.values()) == len(arrivals) - 1
    estimate = estimator.estimate(4.0)
    assert np.linalg.norm((estimate.position - truth.position(4.0))[:2]) < 0.05


def test_real_jump_is_accepted_after_consecutive_rejections() -> None:
    spec = EstimatorSpec(max_consecutive_rejections=5)
    jump = np.array([0.0, 1.0, 0.0])  # the robot was pushed 1 m sideways while unseen
    truth = straight_line((0.5, 0.0))
    estimator = KalmanPlatformEstimator(spec)
    verdicts = []
    for k in range(60):
        t = k / 20.0
        position = truth.position(t) + (jump if t >= 2.0 else 0.0)
        verdicts.append(estimator.update(PlatformMeasurement(t, position, 0.0)))
    first_jumped = 40
    assert verdicts[first_jumped:first_jumped + 4] == [False] * 4
    assert verdicts[first_jumped + 4] is True  # the fifth in a row re-initialises
    assert all(verdicts[first_jumped + 5:])
    estimate = estimator.estimate(3.0)
    assert np.linalg.norm(estimate.position - truth.position(3.0) - jump) < 0.05


def test_out_of_order_measurements_give_the_in_order_estimate() -> None:
    truth = circle()
    # Latency jitter of 40 ms at 30 Hz: many measurements arrive after a later-captured one.
    arrivals = measurement_stream(truth, np.random.default_rng(5), 6.0, rate_hz=30.0,
                                  latency_mean_s=0.06, latency_std_s=0.04)
    captures = [a.measurement.t_capture for a in arrivals]
    assert captures != sorted(captures), "the stream must really be out of order"
    shuffled, ordered = KalmanPlatformEstimator(), KalmanPlatformEstimator()
    for arrival in arrivals:
        shuffled.update(arrival.measurement)
    for m in sorted((a.measurement for a in arrivals), key=lambda m: m.t_capture):
        ordered.update(m)
    a, b = shuffled.estimate(6.1), ordered.estimate(6.1)
    np.testing.assert_allclose(a.position, b.position, atol=1e-9)
    np.testing.assert_allclose(a.velocity, b.velocity, atol=1e-9)
    np.testing.assert_allclose(a.position_cov, b.position_cov, atol=1e-12)
    assert a.yaw == pytest.approx(b.yaw, abs=1e-9)


def test_measurement_older_than_lag_buffer_is_dropped() -> None:
    estimator = KalmanPlatformEstimator(EstimatorSpec(lag_buffer_s=0.3))
    for k in range(20):
        estimator.update(PlatformMeasurement(k * 0.05, [k * 0.05, 0.0, 0.7], 0.0))
    before = estimator.estimate(1.0)
    assert estimator.update(PlatformMeasurement(0.5, [5.0, 5.0, 0.7], 0.0)) is False
    assert estimator.too_late == 1
    np.testing.assert_array_equal(estimator.estimate(1.0).position, before.position)


def test_flow_predicted_measurement_moves_estimate_less() -> None:
    def offset_after(predicted: bool) -> float:
        estimator = KalmanPlatformEstimator()
        for k in range(40):
            estimator.update(PlatformMeasurement(k * 0.05, [0.0, 0.0, 0.7], 0.0))
        estimator.update(PlatformMeasurement(2.0, [0.0, 0.04, 0.7], 0.0, predicted=predicted))
        return estimator.estimate(2.0).position[1]

    detected, predicted = offset_after(False), offset_after(True)
    assert 0.0 < predicted < 0.5 * detected


def test_confident_only_after_convergence_and_while_fresh() -> None:
    spec = EstimatorSpec()
    estimator = KalmanPlatformEstimator(spec)
    assert not estimator.confident(0.05)  # nothing seen yet
    estimator.update(PlatformMeasurement(0.0, [0.0, 0.0, 0.7], 0.0))
    # Unknown velocity (3 m/s prior): 0.3 s ahead the std is far beyond 5 cm.
    assert not estimator.confident(0.05, t_now=0.3)
    truth = straight_line((1.0, 0.0))
    for arrival in measurement_stream(truth, np.random.default_rng(6), 3.0):
        estimator.update(arrival.measurement)
    assert estimator.confident(0.05)
    assert estimator.confident(0.05, t_now=3.0)
    assert estimator.estimate(3.0).horizontal_std_m < 0.04
    stale = estimator.estimate(3.0 + spec.max_prediction_s + 0.1)
    assert not stale.valid and not stale.confident(0.05)


def test_estimates_are_reproducible_and_reset_forgets() -> None:
    truth = circle()
    arrivals = measurement_stream(truth, np.random.default_rng(7), 4.0, rate_hz=25.0)
    estimator = make_estimator("kalman")
    runs = []
    for _ in range(2):
        estimator.reset()
        assert not estimator.estimate(0.0).valid
        runs.append(fly_stream(estimator, truth, arrivals, 4.0)["horizontal"])
    np.testing.assert_array_equal(runs[0], runs[1])


def test_constant_velocity_matrices_are_the_block_matrices_of_the_model():
    """F = [[I, dt I], [0, I]] and Q = q [[|dt|^3/3 I, dt^2/2 I], [dt^2/2 I, |dt| I]], byte for
    byte as np.block assembles them (a negative dt's -0.0 entries included)."""
    from swarmhive.estimation.kalman import _cv_matrices

    rng = np.random.default_rng(5)
    for dt in [*rng.normal(0.0, 0.1, 300), 0.0, -0.0, -0.07]:
        for n in (1, 2, 3):
            psd = float(rng.uniform(0.0, 4.0))
            eye = np.eye(n)
            adt = abs(dt)
            want_f = np.block([[eye, dt * eye], [np.zeros_like(eye), eye]])
            want_q = psd * np.block([[adt**3 / 3 * eye, adt**2 / 2 * eye],
                                     [adt**2 / 2 * eye, adt * eye]])
            got_f, got_q = _cv_matrices(float(dt), psd, n)
            assert got_f.tobytes() == want_f.tobytes()
            assert got_q.tobytes() == want_q.tobytes()
