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
        # The restart after a run of refused yaws is off: it is a remedy of its own (below).
        spec = EstimatorSpec(heading_from_velocity_min_speed_mps=0.8 if constrained else None,
                             max_consecutive_heading_refusals=10**6)
        errors[constrained] = fly_stream(KalmanPlatformEstimator(spec), truth, bad, 6.0)
    worst = {k: float(np.max(np.abs(e["yaw"]))) for k, e in errors.items()}
    assert worst[False] > 0.15  # the burst drags the heading by ~10 degrees or more
    assert worst[True] < 0.5 * worst[False]
    assert rms(errors[True]["velocity"]) < rms(errors[False]["velocity"])


def _close_in_stream(truth, rng: np.random.Generator, duration_s: float,
                     outlier_share: float) -> list:
    """Fixes at 30 Hz from 0.45 m, as in the track before a descent: positions within 3 mm,
    yaws within 0.002 rad except `outlier_share` of them, 0.06-0.2 rad off either way (the
    tag's yaw error close in, measured on fast at 4.2-5 m/s)."""
    from dataclasses import replace

    arrivals = measurement_stream(truth, rng, duration_s, rate_hz=30.0, noise_m=0.003,
                                  yaw_noise_rad=0.002)
    out = []
    for a in arrivals:
        m = replace(a.measurement, range_m=0.45)
        if rng.random() < outlier_share:
            m = replace(m, yaw=m.yaw + rng.choice([-1.0, 1.0]) * rng.uniform(0.06, 0.2))
        out.append(replace(a, measurement=m))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_heavy_tailed_tag_yaws_close_in_leave_the_heading_and_its_rate_steady(seed: int):
    """One close-in yaw in ten 0.06-0.2 rad off: the Gaussian update takes the ones its gate
    passes at full weight and swings the yaw rate; the Student-t update gives each far yaw
    less weight the farther off it is. Measured over seeds 0-2: worst heading error 0.036-0.050
    rad against 0.066-0.075, worst yaw rate 0.22-0.26 rad/s against 0.40-0.47."""
    truth = straight_line((4.2, 0.0))
    arrivals = _close_in_stream(truth, np.random.default_rng(seed), 8.0, outlier_share=0.1)
    errors = {}
    for dof in (None, 4.0):
        spec = EstimatorSpec(yaw_noise_dof=dof)
        errors[dof] = fly_stream(KalmanPlatformEstimator(spec), truth, arrivals, 8.0)
    worst_yaw = {k: float(np.max(e["yaw"])) for k, e in errors.items()}
    worst_rate = {k: float(np.max(np.abs(e["yaw_rate"]))) for k, e in errors.items()}
    assert worst_yaw[4.0] < 0.85 * worst_yaw[None]
    assert worst_rate[4.0] < 0.7 * worst_rate[None]
    assert rms(errors[4.0]["velocity"]) < 0.8 * rms(errors[None]["velocity"])
    assert worst_yaw[4.0] < 0.06  # rad: 3 cm at the pad's edge, 0.48 m from the tag


def test_the_student_t_heading_follows_a_real_turn_as_the_gaussian_one_does():
    """Without outliers the weight is one for the innovations a turn gives: the two-metre
    circle's heading and velocity are tracked as closely as by the Gaussian update."""
    truth = circle(radius_m=2.0, speed_mps=1.0)
    arrivals = measurement_stream(truth, np.random.default_rng(2), 12.0, rate_hz=15.0)
    errors = {dof: fly_stream(KalmanPlatformEstimator(EstimatorSpec(yaw_noise_dof=dof)), truth,
                              arrivals, 12.0) for dof in (None, 4.0)}
    assert rms(errors[4.0]["yaw"]) < 1.1 * rms(errors[None]["yaw"])
    assert rms(errors[4.0]["velocity"]) < 1.1 * rms(errors[None]["velocity"])


def _fixes_after_two_far_yaws(rng: np.random.Generator) -> list[PlatformMeasurement]:
    """A robot at 4.2 m/s seen from 0.4 m at 30 Hz, each fix's pad centre derived from the tag
    with the fix's own yaw (the tag 0.48 m ahead of it), as the ground station derives them:
    at 3 s six flow-carried poses and two detections 0.17 rad off (the tag cut by the frame's
    edge, traced on fast, dev seed 4200000011), then right ones again."""
    truth = straight_line((4.2, 0.0))
    far = {96: 0.17, 97: 0.175}
    fixes = []
    for k in range(150):
        t = k / 30
        predicted = 90 <= k < 96
        yaw = 0.18 if predicted else far.get(k, 0.002 * rng.standard_normal())
        tag = truth.position(t) + 0.003 * rng.standard_normal(3) + [0.48, 0.0, 0.0]
        centre = tag - 0.48 * np.array([np.cos(yaw), np.sin(yaw), 0.0])
        fixes.append(PlatformMeasurement(t, centre, yaw, predicted, range_m=0.4,
                                         tag_offset_xy=(0.48, 0.0)))
    return fixes


def test_a_heading_its_gate_holds_off_the_right_yaws_restarts_on_them():
    """Two far yaws in a row turn the heading 0.16 rad and its rate to about 0.7 rad/s; the
    fixes' centres, re-derived with that heading, turn the velocity, so the direction of
    motion agrees with it; and the gate refuses every right yaw after them while the rate
    carries the heading farther (0.34 rad in 0.3 s). Three refused detections restart it."""

    def errors_after(refusals: int) -> tuple[float, float]:
        estimator = KalmanPlatformEstimator(
            EstimatorSpec(max_consecutive_heading_refusals=refusals))
        errors = []
        for m in _fixes_after_two_far_yaws(np.random.default_rng(0)):
            estimator.update(m)
            errors.append(abs(estimator.estimate(m.t_capture).yaw))
        return max(errors[90:]), errors[90 + 12]  # the worst, and 0.4 s after the far yaws

    restarted, locked_out = errors_after(3), errors_after(10**6)
    assert locked_out[1] > 0.2  # measured 0.29, and turning away
    assert restarted[1] < 0.02  # measured 0.001
    assert restarted[0] < locked_out[0]


def test_detections_refused_whole_count_towards_the_heading_restart():
    """A fix whose position the gate refuses has its yaw judged too: three detections in a
    row refused in both (the pad 0.3 m aside and turned 0.5 rad within 0.1 s unseen, as a
    heading gone wrong re-derives the centres) restart the heading on their yaw, before the
    position's own restart after five."""

    def heading_after(fixes: int, refusals: int) -> float:
        estimator = KalmanPlatformEstimator(
            EstimatorSpec(max_consecutive_heading_refusals=refusals))
        rng = np.random.default_rng(6)
        for k in range(60):  # a pad standing 0.6 m away, converged
            estimator.update(PlatformMeasurement(k / 30, np.array([0.0, 0.0, 0.7])
                                                 + 0.003 * rng.standard_normal(3),
                                                 0.005 * rng.standard_normal(), range_m=0.6))
        for k in range(fixes):
            verdict = estimator.update(PlatformMeasurement(
                2.1 + k / 30, np.array([0.0, 0.3, 0.7]), 0.5, range_m=0.6))
            assert not verdict  # refused: fewer than the position's five
        return estimator.estimate(2.1 + (fixes - 1) / 30).yaw

    assert heading_after(3, refusals=3) == pytest.approx(0.5, abs=1e-9)
    assert abs(heading_after(3, refusals=10**6)) < 0.1


def test_a_quad_off_its_square_weighs_its_heading_less():
    """A detection's heading noise is at least 0.05 rad per px of its quad's corner residual:
    a whole tag (under 0.25 px) keeps the range model's, a cut one (2 px) counts 5x less."""
    spec = EstimatorSpec()

    def yaw_std(residual_px):
        return measurement_yaw_std(PlatformMeasurement(0.0, np.zeros(3), 0.0, range_m=0.5,
                                                       corner_residual_px=residual_px), spec)

    assert yaw_std(None) == yaw_std(0.2) == pytest.approx(0.02)
    assert yaw_std(2.0) == pytest.approx(0.1)
