"""The restart after a run of refused fixes re-derives the velocity from the run: a robot that
braked to a stand while the tag was out of view is not carried on at the speed it had."""

import numpy as np
import pytest
from platform_streams import brake_and_stop, measurement_stream

from swarmhive.estimation import (
    ImmPlatformEstimator,
    KalmanPlatformEstimator,
    PlatformMeasurement,
)
from swarmhive.estimation.kalman import refit_from_run

BRAKE_MPS2 = 2.5  # the declared platform's hardest brake (PlatformPrior), as the ground station
UNSEEN_S = (4.0, 4.8)  # the tag out of view from the brake's start until after the stop


def _fly_unseen_brake(estimator, seed: int):
    """1.5 m/s braking at 2 m/s^2 from 4 s (stopped at 4.75 s), no fixes from 4.0 to 4.8 s:
    the filter last saw the robot at full speed. Fixes of the stopped pad from 4.8 s until the
    filter restarts on one, and none after (the tag lost again, as it was in the flights).
    Returns the estimate 0.3 s after the restart's fix and the stopped pad's position."""
    truth = brake_and_stop(1.5, 2.0, 4.0)
    rng = np.random.default_rng(seed)
    arrivals = [a for a in measurement_stream(truth, rng, 6.0, rate_hz=30.0, noise_m=0.01)
                if not UNSEEN_S[0] <= a.measurement.t_capture < UNSEEN_S[1]]
    for arrival in arrivals:
        accepted = estimator.update(arrival.measurement)
        if arrival.measurement.t_capture >= UNSEEN_S[1] and accepted:
            t_restart = arrival.measurement.t_capture
            return estimator.estimate(t_restart + 0.3), truth.position(t_restart)
    raise AssertionError("no fix of the stopped pad was accepted")


@pytest.mark.parametrize("seed", range(3))
def test_a_robot_that_stopped_unseen_is_estimated_standing_after_the_restart(seed):
    # (The IMM's stationary mode takes such a stop without a restart.)
    estimator = KalmanPlatformEstimator(platform_brake_mps2=BRAKE_MPS2)
    later, stopped = _fly_unseen_brake(estimator, seed)
    assert estimator.rejections >= 1, "the stop must be a jump the gate refuses"
    # Keeping the velocity it had (the restart before) carried the estimate on past the
    # stopped pad at 1.5 m/s; refitted to the refused fixes, it stands.
    # (Within the refit's noise: five fixes of 2 cm over 0.13 s give the velocity to 0.2 m/s.)
    assert np.linalg.norm(later.velocity[:2]) < 0.4
    assert np.linalg.norm(later.position[:2] - stopped[:2]) < 0.12


@pytest.mark.parametrize("make", [KalmanPlatformEstimator, ImmPlatformEstimator],
                         ids=["kalman", "imm"])
@pytest.mark.parametrize("seed", range(3))
def test_after_a_jump_the_track_goes_on_at_the_velocity_of_the_refused_fixes(make, seed):
    """Driving +x at 1.5 m/s, then, unseen for 0.5 s, pushed 1 m aside and driving +y at
    1 m/s: the restart's velocity is the new track's, not the one before the jump."""
    rng = np.random.default_rng(seed)
    estimator = make(platform_brake_mps2=BRAKE_MPS2)
    for t in np.arange(0.0, 3.0, 1 / 30):
        estimator.update(PlatformMeasurement(float(t), np.array([1.5 * t, 0.0, 0.3])
                                             + 0.005 * rng.standard_normal(3), 0.0))
    corner = np.array([4.5, 1.0, 0.3])
    velocities = []
    for t in np.arange(3.5, 4.0, 1 / 30):
        position = corner + np.array([0.0, 1.0 * (t - 3.5), 0.0])
        estimator.update(PlatformMeasurement(float(t), position + 0.005 * rng.standard_normal(3),
                                             0.0))
        velocities.append(estimator.estimate(float(t)).velocity[:2])
    assert estimator.rejections >= 1, "the jump must be refused first"
    restart = next(i for i, v in enumerate(velocities) if v[1] > 0.5)  # the restart's fix
    np.testing.assert_allclose(velocities[restart], [0.0, 1.0], atol=0.3)
    np.testing.assert_allclose(velocities[-1], [0.0, 1.0], atol=0.15)


def test_the_refit_recovers_a_straight_track_and_falls_back_on_its_prior():
    t = np.arange(5) / 30.0
    run = tuple((ti, 1.0 + 0.8 * ti, -2.0 - 0.3 * ti, 0.01**2) for ti in t)
    prior, loose = np.array([3.0, 3.0]), np.array([1e8, 1e8])
    position, velocity, cov = refit_from_run(run, t[-1], prior, loose)
    np.testing.assert_allclose(position, [1.0 + 0.8 * t[-1], -2.0 - 0.3 * t[-1]], atol=1e-6)
    np.testing.assert_allclose(velocity, [0.8, -0.3], atol=1e-3)
    assert np.all(np.linalg.eigvalsh(cov) > 0)
    # One fix says nothing of the velocity: the prior's, and the fix's position.
    position, velocity, cov = refit_from_run(run[-1:], t[-1], prior, np.array([0.1, 0.1]))
    np.testing.assert_allclose(velocity, prior)
    np.testing.assert_allclose(position, run[-1][1:3])
    np.testing.assert_allclose(np.diag(cov), [1e-4, 1e-4, 0.1, 0.1])
    assert refit_from_run((), 0.0, prior, loose) is None
