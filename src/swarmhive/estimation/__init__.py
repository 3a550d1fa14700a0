"""swarmhive.estimation: platform-state estimators on tag-derived platform poses.

`HoldLastEstimator` is the paper's method (the last pose, no prediction); the
`KalmanPlatformEstimator` predicts the platform to the present with a coordinated-turn model.
`make_estimator` builds the one a method names (`MethodSpec.estimator` in the scenario).
"""

from __future__ import annotations

from typing import Literal

from swarmhive.config import EstimatorSpec
from swarmhive.estimation.base import PlatformEstimate, PlatformEstimator, PlatformMeasurement
from swarmhive.estimation.hold_last import HoldLastEstimator
from swarmhive.estimation.kalman import KalmanPlatformEstimator

__all__ = [
    "EstimatorSpec",
    "HoldLastEstimator",
    "KalmanPlatformEstimator",
    "PlatformEstimate",
    "PlatformEstimator",
    "PlatformMeasurement",
    "make_estimator",
]


def make_estimator(kind: Literal["hold_last", "kalman"], spec: EstimatorSpec | None = None,
                   finite_difference_velocity: bool = False) -> PlatformEstimator:
    """The estimator `kind` names. `finite_difference_velocity` applies to hold_last only."""
    if kind == "hold_last":
        return HoldLastEstimator(spec, finite_difference_velocity=finite_difference_velocity)
    if kind == "kalman":
        return KalmanPlatformEstimator(spec)
    raise ValueError(f"unknown estimator {kind!r} (expected 'hold_last' or 'kalman')")
