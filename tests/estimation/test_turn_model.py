"""The coordinated-turn prediction and the range-dependent fix noise of the Kalman filter."""

from __future__ import annotations

import numpy as np
import pytest
from platform_streams import circle, measurement_stream, straight_line
from test_kalman_estimator import fly_stream, rms

from swarmhive.config import EstimatorSpec
from swarmhive.estimation import KalmanPlatformEstimator, PlatformMeasurement
from swarmhive.estimation.base import measurement_std, measurement_yaw_std


def test_coordinated_turn_removes_most_of_the_velocity_lag_on_the_two_metre_circle():
    truth = circle(radius_m=2.0, speed_mps=1.0)
    arrivals = measurement_stream(truth, np.random.default_rng(2), 12.0, rate_hz=15.0)
    errors = {}
    for turn in (False, True):
        estimator = KalmanPlatformEstimator(EstimatorSpec(coordinated_turn=turn))
        errors[turn] = fly_stream(estimator, truth, arrivals, 12.0)
    # Measured: 15 cm/s RMS velocity error with constant velocity, 7 cm/s with the turn model.
    assert rms(errors[True]["velocity"]) < 0.6 * rms(errors[False]["velocity"])
    assert rms(errors[True]["velocity"]) < 0.1  # m/s, of a 1 m/s target
    assert rms(errors[True]["horizontal"]) < rms(errors[False]["horizontal"])


def test_turn_model_is_the_constant_velocity_model_on_a_straight_line():
    truth = straight_line((1.5, 0.5))
    arrivals = measurement_stream(truth, np.random.default_rng(1), 10.0, rate_hz=15.0)
    plain = fly_stream(KalmanPlatformEstimator(EstimatorSpec(coordinated_turn=False)), truth,
                       arrivals, 10.0)
    turn = fly_stream(KalmanPlatformEstimator(EstimatorSpec(coordinated_turn=True)), truth,
                      arrivals, 10.0)
    # The yaw-rate estimate hovers near zero, so the two agree to a millimetre.
    assert rms(turn["horizontal"]) == pytest.approx(rms(plain["horizontal"]), abs=0.001)


def test_fix_noise_grows_with_the_tags_range():
    spec = EstimatorSpec()

    def fix(range_m):
        return PlatformMeasurement(0.0, np.zeros(3), 0.0, range_m=range_m)

    near, far = fix(0.6), fix(4.5)
    assert measurement_std(near, spec) == pytest.approx(0.01, abs=1e-9)  # the floor
    assert measurement_std(far, spec) == pytest.approx(0.012 * 4.0)  # 4.8 cm at 4.5 m
    assert measurement_yaw_std(far, spec) == pytest.approx(0.023 * 4.0)
    # Without a range the configured constant applies, as before.
    assert measurement_std(PlatformMeasurement(0.0, np.zeros(3), 0.0), spec) == 0.02


def test_far_fix_a_few_centimetres_off_is_kept_where_a_near_one_is_rejected():
    """At 4.5 m a 12 cm miss is 2.5 sigma of the fix noise, inside the gate; at 0.6 m it is an
    outlier. With one constant noise both would get the same verdict."""
    verdicts = {}
    for range_m in (0.6, 4.5):
        estimator = KalmanPlatformEstimator()
        for k in range(30):  # a stationary pad seen at 15 Hz, converged
            estimator.update(PlatformMeasurement(k / 15, np.array([0.0, 0.0, 0.7]), 0.0,
                                                 range_m=range_m))
        verdicts[range_m] = estimator.update(
            PlatformMeasurement(2.0, np.array([0.0, 0.12, 0.7]), 0.0, range_m=range_m))
    assert verdicts == {0.6: False, 4.5: True}


def test_level_platform_height_does_not_run_away_through_a_gap_in_the_fixes():
    """Fixes whose heights wander by a few cm (pitched tag poses) must not give the pad a
    vertical velocity that a gap then extrapolates into a pad far too high or low."""
    rng = np.random.default_rng(5)
    errors = {}
    for level in (False, True):
        estimator = KalmanPlatformEstimator(EstimatorSpec(level_platform=level))
        for k in range(20):  # 1.3 s at 15 Hz, heights drifting up 3 cm, then a 0.6 s gap
            t = k / 15
            z = 0.70 + 0.03 * t / 1.3 + rng.normal(0.0, 0.005)
            estimator.update(PlatformMeasurement(t, np.array([t, 0.0, z]), 0.0, range_m=1.0))
        estimate = estimator.estimate(19 / 15 + 0.6)
        errors[level] = abs(estimate.position[2] - 0.73)
        if level:
            assert estimate.velocity[2] == 0.0
    assert errors[True] < 0.02  # m: the last heights, not extrapolated
    assert errors[True] < errors[False]


def test_the_velocity_direction_holds_the_heading_through_a_burst_of_bad_tag_yaws():
    """A near-frontal tag can give yaws 25 degrees off for several frames running (fast, 4.2
    m/s): the yaw gate passes a biased run, the heading swings, and the coordinated-turn model
    then turns the velocity with it. A moving differential drive points along its velocity, so
    that constraint holds the heading."""
    from dataclasses import replace

    truth = straight_line((4.2, 0.0))
    arrivals = measurement_stream(truth, np.random.default_rng(5), 6.0, rate_hz=20.0)
    bad = [replace(a, measurement=replace(a.measurement, yaw=a.measurement.yaw - 0.44))
           if 3.0 <= a.measurement.t_capture < 3.6 else a for a in arrivals]
    errors = {}
    for constrained in (False, True):
        spec = EstimatorSpec(heading_from_velocity_min_speed_mps=0.8 if constrained else None)
        errors[constrained] = fly_stream(KalmanPlatformEstimator(spec), truth, bad, 6.0)
    worst = {k: float(np.max(np.abs(e["yaw"]))) for k, e in errors.items()}
    assert worst[False] > 0.15  # the burst drags the heading by ~10 degrees or more
    assert worst[True] < 0.5 * worst[False]
    assert rms(errors[True]["velocity"]) < rms(errors[False]["velocity"])
