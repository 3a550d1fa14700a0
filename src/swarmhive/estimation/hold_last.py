"""The paper's estimator: the platform is where the last tag measurement put it.

No prediction, no latency compensation: the position reported at any time is the newest
measurement's, however old. With `finite_difference_velocity` the estimate also carries the
velocity from consecutive measurements, low-pass filtered, for the planner's feed-forward; the
position is still not extrapolated.
"""

from __future__ import annotations

import numpy as np

from swarmhive.config import EstimatorSpec
from swarmhive.estimation.base import (
    PlatformEstimate,
    PlatformEstimator,
    PlatformMeasurement,
    invalid_estimate,
    measurement_std,
)
from swarmhive.geometry import wrap_angle

_EYE3 = np.eye(3)
_EYE3.flags.writeable = False  # read by every estimate; each gets its own product


class HoldLastEstimator(PlatformEstimator):
    """Hold the newest measurement (by capture time).

    A measurement older than the one held is ignored (`update` returns False): the paper's
    pipeline uses the latest pose it has, and a late, stale one is not the latest. The
    covariance reported is the measurement noise alone (hold-last has no motion model, so it
    cannot say how far the platform has moved since); `age_s` says how old the pose is.
    """

    def __init__(self, spec: EstimatorSpec | None = None,
                 finite_difference_velocity: bool = False) -> None:
        self.spec = spec or EstimatorSpec()
        self.finite_difference_velocity = finite_difference_velocity
        self.reset()

    def reset(self) -> None:
        self._last: PlatformMeasurement | None = None
        self._velocity = np.zeros(3)
        self._yaw_rate = 0.0

    def update(self, measurement: PlatformMeasurement) -> bool:
        last = self._last
        if last is not None and measurement.t_capture <= last.t_capture:
            return False
        if last is not None and self.finite_difference_velocity:
            dt = measurement.t_capture - last.t_capture
            raw_velocity = (measurement.position - last.position) / dt
            raw_yaw_rate = float(wrap_angle(measurement.yaw - last.yaw)) / dt
            # First-order low-pass with time constant tau, exact for irregular sample times.
            alpha = 1.0 - np.exp(-dt / self.spec.velocity_filter_tau_s)
            self._velocity = self._velocity + alpha * (raw_velocity - self._velocity)
            self._yaw_rate += alpha * (raw_yaw_rate - self._yaw_rate)
        self._last = measurement
        return True

    def newest_time(self) -> float:
        return self._last.t_capture if self._last is not None else -np.inf

    def estimate(self, t_now: float) -> PlatformEstimate:
        last = self._last
        if last is None:
            return invalid_estimate(t_now)
        std = measurement_std(last, self.spec)
        age = float(t_now) - last.t_capture
        return PlatformEstimate(
            t=float(t_now), position=last.position.copy(), velocity=self._velocity.copy(),
            yaw=last.yaw, yaw_rate=self._yaw_rate, position_cov=_EYE3 * std**2,
            valid=age <= self.spec.max_prediction_s, age_s=age,
        )
