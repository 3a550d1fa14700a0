"""The predictive estimator: a Kalman filter with latency compensation and an innovation gate.

Model. A constant-velocity (CV) filter on x, y, z (state p, v; white-noise acceleration), and a
separate constant-rate filter on the heading (yaw, yaw rate) fed by the tag's yaw. This is the
model PX4's and ArduPilot's precision landing use (a KF per axis on position and velocity,
DESIGN.md section 6), chosen over a unicycle EKF (x, y, heading, speed, yaw rate) because:
  - it is linear: no linearisation error and no failure when the robot stands still, where a
    unicycle's heading is unobservable from positions and its Jacobians degenerate;
  - it makes no assumption about the platform's kinematics (a differential drive can skid, be
    pushed, or turn on the spot) that a wrong assumption could turn into a confident bias;
  - the extra accuracy a unicycle would bring on curves is small at our horizons: on a 2 m
    circle at 1 m/s (0.5 m/s^2 centripetal) the CV extrapolation over a 50 ms latency misses
    by a t^2 / 2 = 0.6 mm, and the CV filter's velocity lag is covered by its process noise
    (tests/estimation: under 2 cm RMS on that circle with 2 cm measurement noise);
  - the heading the formation yaws to comes from the tag itself, filtered with its own rate.

Time. Each measurement is applied at its capture time. The filter keeps the measurements of the
last `lag_buffer_s` with the state after each; a measurement that arrives late and out of order
is inserted where it belongs and the later ones are re-applied on top of it (a rewind, exact,
where PX4 keeps a fixed lag). `estimate(t_now)` predicts the newest state to `t_now`: the
latency compensation.

Outliers. A measurement whose normalised innovation squared (NIS) on position exceeds the
chi-square gate is rejected and counted; after `max_consecutive_rejections` in a row the filter
re-initialises on the latest one, so that a real jump (the platform moved while unseen) is
accepted in the end. Poses the optical-flow tracker predicted get a larger noise.

Frames: world, z up. Units SI. Pure and deterministic: numpy only, no I/O, no randomness.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, replace

import numpy as np

from swarmhive.config import EstimatorSpec
from swarmhive.estimation.base import (
    PlatformEstimate,
    PlatformEstimator,
    PlatformMeasurement,
    invalid_estimate,
    measurement_std,
    measurement_yaw_std,
)
from swarmhive.geometry import wrap_angle

_H = np.hstack([np.eye(3), np.zeros((3, 3))])  # position is measured, velocity is not
_I6 = np.eye(6)
_INITIAL_SPEED_STD_MPS = 3.0  # prior on the platform's speed: anything up to the 5 m/s profile
_INITIAL_YAW_RATE_STD_RAD_S = 1.0  # a 2 m circle at 1 m/s turns at 0.5 rad/s


@dataclass(frozen=True)
class _FilterState:
    """Filter state at time `t`: position/velocity (6,) with covariance (6, 6), heading/rate (2,)
    with covariance (2, 2), the count of consecutive rejections and the last accepted fix time."""

    t: float
    x: np.ndarray
    P: np.ndarray
    h: np.ndarray
    Ph: np.ndarray
    consecutive_rejections: int
    t_last_fix: float


@dataclass(frozen=True)
class _Entry:
    measurement: PlatformMeasurement
    state_after: _FilterState
    accepted: bool


def _turn_transition(dt: float, yaw_rate: float) -> np.ndarray:
    """(6, 6) transition of p, v over dt (s) for a body turning at yaw_rate (rad/s): the
    horizontal velocity rotates by yaw_rate dt and the position follows the arc (coordinated
    turn); z is constant-velocity. yaw_rate 0 gives the constant-velocity matrix exactly."""
    a = yaw_rate * dt
    c, s = np.cos(a), np.sin(a)
    if abs(a) < 1e-6:  # series of sin(a)/w and (1 - cos(a))/w, no division by ~0
        sw, cw = dt, 0.5 * yaw_rate * dt * dt
    else:
        sw, cw = s / yaw_rate, (1.0 - c) / yaw_rate
    F = np.eye(6)
    F[0:2, 3:5] = [[sw, -cw], [cw, sw]]
    F[2, 5] = dt
    F[3:5, 3:5] = [[c, -s], [s, c]]
    return F


def _cv_matrices(dt: float, accel_psd: float, n_axes: int) -> tuple[np.ndarray, np.ndarray]:
    """Transition and process noise of a constant-velocity model over dt (s) on n_axes axes,
    with continuous white acceleration of spectral density accel_psd (units^2 / s^3)."""
    eye = np.eye(n_axes)
    F = np.block([[eye, dt * eye], [np.zeros_like(eye), eye]])
    adt = abs(dt)  # predicting backwards still adds uncertainty
    Q = accel_psd * np.block([[adt**3 / 3 * eye, adt**2 / 2 * eye],
                              [adt**2 / 2 * eye, adt * eye]])
    return F, Q


class KalmanPlatformEstimator(PlatformEstimator):
    """Constant-velocity Kalman filter with a rewind buffer, NIS gate and yaw-rate filter."""

    def __init__(self, spec: EstimatorSpec | None = None) -> None:
        self.spec = spec or EstimatorSpec()
        self.reset()

    # --- public interface ------------------------------------------------------------------

    def reset(self) -> None:
        self._base: _FilterState | None = None  # state before the first buffered measurement
        self._entries: list[_Entry] = []
        self._pruned_rejections = 0
        self.too_late = 0  # measurements older than the lag buffer, dropped unapplied

    @property
    def rejections(self) -> int:
        """Measurements the innovation gate rejected (their final verdict after any rewind)."""
        return self._pruned_rejections + sum(not e.accepted for e in self._entries)

    def update(self, measurement: PlatformMeasurement) -> bool:
        t = measurement.t_capture
        newest = self.newest_time()
        if t < newest - self.spec.lag_buffer_s or (self._base is not None and t < self._base.t):
            self.too_late += 1
            return False
        times = [e.measurement.t_capture for e in self._entries]
        index = bisect.bisect_right(times, t)
        state = self._entries[index - 1].state_after if index > 0 else self._base
        replay = [measurement] + [e.measurement for e in self._entries[index:]]
        del self._entries[index:]
        for m in replay:
            state, accepted = self._apply(state, m)
            self._entries.append(_Entry(m, state, accepted))
        verdict = self._entries[index].accepted
        self._prune()
        return verdict

    def estimate(self, t_now: float) -> PlatformEstimate:
        state = self._entries[-1].state_after if self._entries else self._base
        if state is None:
            return invalid_estimate(t_now)
        dt = float(t_now) - state.t
        x, P = self._predict_cv(state.x, state.P, dt, state.h[1])
        h, Ph = self._predict_yaw(state.h, state.Ph, dt)
        age = float(t_now) - state.t_last_fix
        return PlatformEstimate(
            t=float(t_now), position=x[:3].copy(), velocity=x[3:].copy(),
            yaw=float(wrap_angle(h[0])), yaw_rate=float(h[1]), position_cov=P[:3, :3].copy(),
            valid=age <= self.spec.max_prediction_s, age_s=age,
        )

    # --- the filter --------------------------------------------------------------------------

    def newest_time(self) -> float:
        if self._entries:
            return self._entries[-1].measurement.t_capture
        return self._base.t if self._base is not None else -np.inf

    def _prune(self) -> None:
        horizon = self.newest_time() - self.spec.lag_buffer_s
        while len(self._entries) > 1 and self._entries[0].measurement.t_capture < horizon:
            entry = self._entries.pop(0)
            self._base = entry.state_after
            self._pruned_rejections += not entry.accepted

    def _measurement_std(self, m: PlatformMeasurement) -> float:
        return measurement_std(m, self.spec)

    def _initial_state(self, m: PlatformMeasurement) -> _FilterState:
        pos_var = self._measurement_std(m) ** 2
        P = np.diag([pos_var] * 3 + [_INITIAL_SPEED_STD_MPS**2] * 3)
        Ph = np.diag([measurement_yaw_std(m, self.spec)**2, _INITIAL_YAW_RATE_STD_RAD_S**2])
        return _FilterState(m.t_capture, np.concatenate([m.position, np.zeros(3)]), P,
                            np.array([m.yaw, 0.0]), Ph, 0, m.t_capture)

    def _predict_cv(self, x: np.ndarray, P: np.ndarray, dt: float, yaw_rate: float = 0.0):
        F, Q = _cv_matrices(dt, self.spec.process_accel_std_mps2**2, 3)
        if self.spec.coordinated_turn:
            # The yaw rate comes from the heading filter and is taken as known over the step
            # (its uncertainty is not propagated into p, v: at |w| <= 1 rad/s and 70 ms steps
            # the velocity rotates by under 4 degrees, well inside the white-noise Q).
            F = _turn_transition(dt, float(yaw_rate))
        return F @ x, F @ P @ F.T + Q

    def _predict_yaw(self, h: np.ndarray, Ph: np.ndarray, dt: float):
        F, Q = _cv_matrices(dt, self.spec.process_yaw_accel_std_rad_s2**2, 1)
        return F @ h, F @ Ph @ F.T + Q

    def _apply(self, state: _FilterState | None,
               m: PlatformMeasurement) -> tuple[_FilterState, bool]:
        """One predict-gate-update step at the measurement's capture time."""
        if state is None:
            return self._initial_state(m), True
        dt = m.t_capture - state.t
        x, P = self._predict_cv(state.x, state.P, dt, state.h[1])
        h, Ph = self._predict_yaw(state.h, state.Ph, dt)

        R = np.eye(3) * self._measurement_std(m) ** 2
        innovation = m.position - x[:3]
        S = P[:3, :3] + R
        S_inv = np.linalg.inv(S)
        nis = float(innovation @ S_inv @ innovation)
        if nis > self.spec.gate_nis_position:
            rejections = state.consecutive_rejections + 1
            if rejections >= self.spec.max_consecutive_rejections:
                return self._initial_state(m), True  # a real jump: start again from here
            return replace(state, t=m.t_capture, x=x, P=P, h=h, Ph=Ph,
                           consecutive_rejections=rejections), False

        K = P @ _H.T @ S_inv
        x = x + K @ innovation
        IKH = _I6 - K @ _H
        P = IKH @ P @ IKH.T + K @ R @ K.T  # Joseph form: stays symmetric positive definite
        h, Ph = self._update_yaw(h, Ph, m.yaw, measurement_yaw_std(m, self.spec))
        return _FilterState(m.t_capture, x, P, h, Ph, 0, m.t_capture), True

    def _update_yaw(self, h: np.ndarray, Ph: np.ndarray, yaw: float, yaw_std: float):
        """Heading update with the innovation wrapped to (-pi, pi]; gated on its own so a bad yaw
        from an otherwise good tag pose does not spin the formation."""
        innovation = float(wrap_angle(yaw - h[0]))
        s = Ph[0, 0] + yaw_std**2
        if innovation**2 / s > self.spec.gate_nis_yaw:
            return h, Ph
        k = Ph[:, 0] / s
        h = h + k * innovation
        h[0] = wrap_angle(h[0])
        Ph = Ph - np.outer(k, Ph[0, :])
        return h, 0.5 * (Ph + Ph.T)
