"""swarmhive.estimation: platform-state estimators on tag-derived platform poses.

`HoldLastEstimator` is the paper's method (the last pose, no prediction); the
`KalmanPlatformEstimator` predicts the platform to the present with a coordinated-turn model;
the `ImmPlatformEstimator` mixes constant-velocity, constant-acceleration, turn and stationary
modes, for a robot that brakes and stops.
`make_estimator` builds the one a method names (`MethodSpec.estimator` in the scenario).
"""

from __future__ import annotations

from typing import Literal

from swarmhive.config import EstimatorSpec
from swarmhive.config.ground_station import ImmSpec
from swarmhive.estimation.base import PlatformEstimate, PlatformEstimator, PlatformMeasurement
from swarmhive.estimation.hold_last import HoldLastEstimator
from swarmhive.estimation.imm import ImmPlatformEstimator
from swarmhive.estimation.kalman import KalmanPlatformEstimator

__all__ = [
    "EstimatorSpec",
    "HoldLastEstimator",
    "ImmPlatformEstimator",
    "KalmanPlatformEstimator",
    "PlatformEstimate",
    "PlatformEstimator",
    "PlatformMeasurement",
    "make_estimator",
]


def make_estimator(kind: Literal["hold_last", "kalman", "imm"],
                   spec: EstimatorSpec | None = None,
                   finite_difference_velocity: bool = False,
                   imm: ImmSpec | None = None,
                   platform_brake_mps2: float | None = None) -> PlatformEstimator:
    """The estimator `kind` names. `finite_difference_velocity` applies to hold_last only,
    `imm` (the modes' settings) to imm only, `platform_brake_mps2` (the declared platform's
    hardest brake: a restart's velocity prior) to kalman and imm."""
    if kind == "hold_last":
        return HoldLastEstimator(spec, finite_difference_velocity=finite_difference_velocity)
    if kind == "kalman":
        return KalmanPlatformEstimator(spec, platform_brake_mps2)
    if kind == "imm":
        return ImmPlatformEstimator(spec, imm, platform_brake_mps2)
    raise ValueError(f"unknown estimator {kind!r} (expected 'hold_last', 'kalman' or 'imm')")
