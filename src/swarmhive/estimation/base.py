"""The estimators' common interface: platform measurements in, platform estimates out.

A measurement is the platform's pose derived from one tag detection (the mission turns the tag
pose in the camera frame into the platform pose in the world frame). An estimate is what the
ground station believes the platform's state to be at a time it asks about.

Frames: world (z up, docs/architecture.md). Times: backend clock, seconds. Pure: no I/O.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from swarmhive.config import EstimatorSpec


@dataclass(frozen=True)
class PlatformMeasurement:
    """The platform's pose seen in one camera frame.

    `t_capture` is the frame's mid-exposure time (s), `position` the pad centre (3,) in m, world
    frame, `yaw` the platform's heading (rad, about world z). `predicted` marks poses the leader's
    optical-flow tracker carried through a missed detection: noisier, weighted less.
    `std_m`, when given, is this measurement's position noise (1 sigma per axis, m); otherwise
    `range_m` (camera to tag, m), when given, sets it from the estimator's range model
    (`EstimatorSpec.range_std_*`), and without either the configured constant noise applies.
    """

    t_capture: float
    position: np.ndarray
    yaw: float
    predicted: bool = False
    std_m: float | None = None
    range_m: float | None = None
    # The tag's (x, y) in the platform frame (m), when the pose came from a tag there: lets the
    # Kalman filter re-derive the centre with its filtered heading (estimation.kalman._rebased).
    tag_offset_xy: tuple[float, float] | None = None
    # How far the detection's quad is from the tag's square under its pose (RMS px,
    # vision.corner_residual_px), when known: the heading's noise grows with it.
    corner_residual_px: float | None = None

    def __post_init__(self) -> None:
        position = np.asarray(self.position, dtype=float)
        if position.shape != (3,):
            raise ValueError(f"position must have shape (3,), got {position.shape}")
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "t_capture", float(self.t_capture))
        object.__setattr__(self, "yaw", float(self.yaw))


@dataclass(frozen=True)
class PlatformEstimate:
    """The platform's state at time `t` (s).

    position (3,) m and velocity (3,) m/s in the world frame; yaw (rad) and yaw_rate (rad/s)
    about world z; position_cov (3, 3) m^2. `valid` is False before the first measurement and
    once the last accepted one is older than the estimator's `max_prediction_s`. `age_s` is
    `t` minus the capture time of the newest accepted measurement (inf before any).
    """

    t: float
    position: np.ndarray
    velocity: np.ndarray
    yaw: float
    yaw_rate: float
    position_cov: np.ndarray
    valid: bool
    age_s: float

    @property
    def horizontal_std_m(self) -> float:
        """RMS horizontal position error implied by the covariance: sqrt(var_x + var_y), m."""
        return float(np.sqrt(self.position_cov[0, 0] + self.position_cov[1, 1]))

    def confident(self, threshold_m: float) -> bool:
        """True when the estimate is valid and its horizontal 1-sigma error is <= threshold_m.

        The mission descends only while this holds (PX4 and ArduPilot gate descent the same way).
        """
        return self.valid and self.horizontal_std_m <= threshold_m


def measurement_std(measurement: PlatformMeasurement, spec: EstimatorSpec) -> float:
    """Position noise of a measurement, 1 sigma per axis (m): its own `std_m` or the configured
    one, and never below the optical-flow noise for a predicted pose."""
    if measurement.std_m is not None:
        std = measurement.std_m
    elif measurement.range_m is not None:
        std = max(spec.range_std_floor_m,
                  spec.range_std_slope * (measurement.range_m - spec.range_std_offset_m))
    else:
        std = spec.measurement_std_m
    return max(std, spec.predicted_measurement_std_m) if measurement.predicted else std


def measurement_yaw_std(measurement: PlatformMeasurement, spec: EstimatorSpec) -> float:
    """Heading noise of a measurement, 1 sigma (rad): from its range when known, else the
    configured constant; no less than its quad's corner residual allows; and never below the
    optical-flow bound for a predicted pose."""
    if measurement.range_m is None:
        std = spec.measurement_yaw_std_rad
    else:
        std = max(spec.range_yaw_std_floor_rad,
                  spec.range_yaw_std_slope * (measurement.range_m - spec.range_std_offset_m))
    if measurement.corner_residual_px is not None:
        std = max(std, spec.yaw_std_per_corner_residual_rad_px * measurement.corner_residual_px)
    return max(std, spec.predicted_measurement_yaw_std_rad) if measurement.predicted else std


def invalid_estimate(t: float) -> PlatformEstimate:
    """What an estimator answers before its first measurement: zeros, infinite covariance."""
    return PlatformEstimate(
        t=float(t), position=np.zeros(3), velocity=np.zeros(3), yaw=0.0, yaw_rate=0.0,
        position_cov=np.diag(np.full(3, np.inf)), valid=False, age_s=float("inf"),
    )


class PlatformEstimator(ABC):
    """A platform-state estimator. Implementations are pure and deterministic."""

    @abstractmethod
    def update(self, measurement: PlatformMeasurement) -> bool:
        """Apply one measurement (at its capture time). Returns whether it was accepted."""

    @abstractmethod
    def estimate(self, t_now: float) -> PlatformEstimate:
        """The platform's state at `t_now` (s). Does not change the estimator."""

    @abstractmethod
    def reset(self) -> None:
        """Forget every measurement: back to the state before the first one."""

    def confident(self, threshold_m: float, t_now: float | None = None) -> bool:
        """Whether the estimate at `t_now` is valid with horizontal 1-sigma <= threshold_m (m).

        With `t_now` None: at the capture time of the newest measurement applied (the filter's
        own uncertainty, before predicting it forward; the caller checks freshness itself).
        """
        t = self.newest_time() if t_now is None else t_now
        return self.estimate(t).confident(threshold_m)

    @abstractmethod
    def newest_time(self) -> float:
        """Capture time (s) of the newest measurement applied; -inf before any."""
