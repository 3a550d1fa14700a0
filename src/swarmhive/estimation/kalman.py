"""The predictive estimator: a Kalman filter with latency compensation and an innovation gate.

Model. A Kalman filter on x, y, z (state p, v; white-noise acceleration) and a separate
constant-rate filter on the heading (yaw, yaw rate) fed by the tag's yaw. The position filter
predicts with a coordinated-turn transition: over each step the horizontal velocity rotates by
the heading filter's yaw rate (a differential drive moves along its heading, so its velocity
turns with it); with zero yaw rate it is the constant-velocity (CV) model PX4's and ArduPilot's
precision landing use (a KF per axis, docs/methods.md). Why this and not either extreme:
  - a plain CV filter must explain a turn as noise: on a 2 m circle at 1 m/s (0.5 m/s^2
    centripetal) its velocity lags by ~0.2 m/s at our process noise, which the velocity
    feed-forward hands straight to the drones; raising the noise to cut the lag makes the
    velocity noisy on straight lines (tests/estimation);
  - a full unicycle EKF (x, y, heading, speed, yaw rate) would couple heading into position
    and degenerate when the robot stands still (heading unobservable from positions, Jacobians
    singular) or is pushed sideways; here the heading comes from the tag itself, the filter stays
    linear given the yaw rate (taken as known over a step, not propagated into p, v), and a
    skid or a push is still absorbed by the white-noise acceleration.

Noise. Each fix's position and yaw noise grow with the tag's range when the mission gives it
(`PlatformMeasurement.range_m`, EstimatorSpec.range_std_*: fitted to the simulated pipeline,
0.3 cm at 0.5 m to 5 cm at 5 m, mostly the tag's yaw error times the lever arm to the pad
centre). With one constant noise the gate either rejects the far, noisy fixes of the approach
(losing the track as the robot pulls away) or trusts them as much as the near ones at touchdown.

Time. Each measurement is applied at its capture time, late ones by a rewind of the lag buffer
(estimation.lag_buffer). `estimate(t_now)` predicts the newest state to `t_now`: the
latency compensation.

Outliers. A measurement whose normalised innovation squared (NIS) on position exceeds the
chi-square gate is rejected and counted; after `max_consecutive_rejections` in a row the filter
restarts on them, so that a real jump (the platform moved while unseen) is accepted in the
end: position and horizontal velocity from the run of refused fixes fitted as a straight track,
with the filter's predicted velocity as a loose prior (`refit_from_run`); the heading kept. A
run of refusals says the motion model was wrong, and a robot that braked to a stand while
unseen was otherwise carried on at the speed it had (the estimate 30-47 cm ahead of the
stopped pad, and running off again once restarted). Poses the optical-flow tracker predicted
get a larger noise, in the gate and in the restart's fit.

Frames: world, z up. Units SI. Pure and deterministic: numpy only, no I/O, no randomness.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from swarmhive.config import EstimatorSpec
from swarmhive.estimation.base import (
    PlatformEstimate,
    PlatformMeasurement,
    invalid_estimate,
    measurement_std,
    measurement_yaw_std,
)
from swarmhive.estimation.lag_buffer import LagBufferEstimator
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
    heading_refusals: int = 0  # detections in a row whose heading evidence was all refused
    # The refused fixes since the last accepted one, (t, x, y, variance) each: the restart's track.
    refused: tuple[tuple[float, float, float, float], ...] = ()


# A restart's prior on the velocity: the jump may carry a speed error of this much, or of the
# declared platform's hardest brake over the time since the last accepted fix when the
# estimator is told it (a robot that stopped while unseen changed its speed by all of it).
_JUMP_SPEED_STD_MPS = 0.25


def jump_speed_std(unseen_s: float, platform_brake_mps2: float | None) -> float:
    """The restart's velocity prior, 1 sigma per axis (m/s), after `unseen_s` without an
    accepted fix."""
    if platform_brake_mps2 is None:
        return _JUMP_SPEED_STD_MPS
    return max(_JUMP_SPEED_STD_MPS, platform_brake_mps2 * max(unseen_s, 0.0))


def refit_from_run(run: tuple[tuple[float, float, float, float], ...], t: float,
                   velocity_prior: np.ndarray, velocity_prior_var: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The horizontal track through a run of fixes (t_i, x_i, y_i, variance_i), as position and
    velocity at time t (s): weighted least squares of p(t_i) = p + v (t_i - t) on each axis,
    with a Gaussian prior on v (velocity_prior (2,), its variance per axis (2,)) and none on p.
    Returns the position (2,), the velocity (2,) and their (4, 4) covariance in the order
    x, y, vx, vy; None for an empty run."""
    if not run:
        return None
    arr = np.asarray(run, dtype=float)
    dt, w = arr[:, 0] - t, 1.0 / arr[:, 3]
    position, velocity, cov = np.empty(2), np.empty(2), np.zeros((4, 4))
    for axis in range(2):
        y = arr[:, 1 + axis]
        info = np.array([[w.sum(), (w * dt).sum()],
                         [(w * dt).sum(), (w * dt * dt).sum() + 1.0 / velocity_prior_var[axis]]])
        rhs = np.array([(w * y).sum(),
                        (w * dt * y).sum() + velocity_prior[axis] / velocity_prior_var[axis]])
        axis_cov = np.linalg.inv(info)
        position[axis], velocity[axis] = axis_cov @ rhs
        cov[np.ix_([axis, axis + 2], [axis, axis + 2])] = axis_cov
    return position, velocity, cov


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


def _rebased(m: PlatformMeasurement, heading: float) -> np.ndarray:
    """The fix's pad centre (3,) re-derived with the filtered heading (rad) in place of the fix's
    own yaw: the tag's position is measured far better than its rotation, and the fix's centre
    is the tag's position minus its offset rotated by that yaw, so a yaw error of d rad moves it
    sideways by d x the 0.48 m offset. Unchanged when the fix carries no `tag_offset_xy`."""
    if m.tag_offset_xy is None:
        return m.position
    ox, oy = m.tag_offset_xy
    c0, s0, c1, s1 = np.cos(m.yaw), np.sin(m.yaw), np.cos(heading), np.sin(heading)
    shift = np.array([c0 * ox - s0 * oy - (c1 * ox - s1 * oy),
                      s0 * ox + c0 * oy - (s1 * ox + c1 * oy), 0.0])
    return m.position + shift


def _cv_matrices(dt: float, accel_psd: float, n_axes: int) -> tuple[np.ndarray, np.ndarray]:
    """Transition and process noise of a constant-velocity model over dt (s) on n_axes axes,
    with continuous white acceleration of spectral density accel_psd (units^2 / s^3)."""
    # Block by block into one array: the numbers np.block gives ([[I, dt I], [0, I]] and the
    # blocks of Q, each scaled as written), at a fraction of its cost per call.
    eye = np.eye(n_axes)
    F = np.eye(2 * n_axes)
    F[:n_axes, n_axes:] = dt * eye
    adt = abs(dt)  # predicting backwards still adds uncertainty
    Q = np.empty((2 * n_axes, 2 * n_axes))
    Q[:n_axes, :n_axes] = adt**3 / 3 * eye
    Q[:n_axes, n_axes:] = Q[n_axes:, :n_axes] = adt**2 / 2 * eye
    Q[n_axes:, n_axes:] = adt * eye
    Q *= accel_psd
    return F, Q


class HeadingFilter:
    """The heading / yaw-rate filter the predictive estimators share: a constant-rate model on
    (yaw, yaw rate) fed by the tags' yaw and, above a speed, by the direction of motion.

    A run of detections whose heading evidence the gate refused, every piece of it (whether
    the fix's position was accepted or not), says the filter, not the tags, is off: one far
    yaw the gate let through turned the heading and its rate, and the gate then refused every
    right yaw after it while the rate carried the heading farther (fast, 4.2 m/s, dev seed
    4200: 0.34 rad off in 0.25 s, the tag lost from 0.4 m). After
    `EstimatorSpec.max_consecutive_heading_refusals` the heading restarts on the
    latest detection's yaw, as the position filter restarts after its own run of rejections."""

    spec: EstimatorSpec

    def _predict_yaw(self, h: np.ndarray, Ph: np.ndarray, dt: float):
        F, Q = _cv_matrices(dt, self.spec.process_yaw_accel_std_rad_s2**2, 1)
        return F @ h, F @ Ph @ F.T + Q

    def _heading_after_fix(self, m: PlatformMeasurement, x: np.ndarray, P: np.ndarray,
                           h: np.ndarray, Ph: np.ndarray, tag_taken: bool,
                           refusals: int) -> tuple[np.ndarray, np.ndarray, int]:
        """After an accepted fix `m` (its own yaw already judged: `tag_taken`), the heading
        from the filtered motion, then the count of refused detections and the restart."""
        h, Ph, motion_taken = self._heading_from_velocity(x, P, h, Ph)
        return self._heading_judged(m, h, Ph, tag_taken or bool(motion_taken), refusals)

    def _heading_judged(self, m: PlatformMeasurement, h: np.ndarray, Ph: np.ndarray,
                        taken: bool, refusals: int) -> tuple[np.ndarray, np.ndarray, int]:
        """The count of detections in a row whose heading evidence was refused (`taken`: some
        of `m`'s was), whether the fix's position was accepted or not, and the restart."""
        if m.predicted:
            return h, Ph, refusals  # a flow-carried yaw is the last detection's: no evidence
        if taken:
            return h, Ph, 0
        refusals += 1
        if refusals < self.spec.max_consecutive_heading_refusals:
            return h, Ph, refusals
        Ph = np.diag([measurement_yaw_std(m, self.spec)**2, _INITIAL_YAW_RATE_STD_RAD_S**2])
        return np.array([float(wrap_angle(m.yaw)), 0.0]), Ph, 0

    def _heading_from_velocity(self, x: np.ndarray, P: np.ndarray, h: np.ndarray,
                               Ph: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool | None]:
        """The non-holonomic constraint as a heading measurement: a robot moving faster than
        `heading_from_velocity_min_speed_mps` points along its velocity (or against it, when
        that is nearer the filtered heading: driving backwards). Its noise is the velocity's
        error across its direction over the speed (inflated, see below). The flag: whether
        the gate took it (None: no such measurement)."""
        min_speed = self.spec.heading_from_velocity_min_speed_mps
        vx, vy = float(x[3]), float(x[4])
        speed = float(np.hypot(vx, vy))
        if min_speed is None or speed < min_speed:
            return h, Ph, None
        across = np.array([-vy, vx]) / speed
        across_std = float(np.sqrt(across @ P[3:5, 3:5] @ across))
        if speed < 5.0 * across_std:
            return h, Ph, None  # the direction is not known well enough to say anything
        # The same velocity error enters every fix's pseudo-measurement (it is not white):
        # inflated threefold, at least 0.03 rad, it steadies the heading without overruling it.
        std = max(3.0 * across_std / speed, 0.03)
        direction = float(np.arctan2(vy, vx))
        if abs(wrap_angle(direction - h[0])) > np.pi / 2:
            direction = float(wrap_angle(direction + np.pi))
        return self._judge_yaw(h, Ph, direction, std)

    def _update_yaw(self, h: np.ndarray, Ph: np.ndarray, yaw: float,
                    yaw_std: float) -> tuple[np.ndarray, np.ndarray]:
        h, Ph, _ = self._judge_yaw(h, Ph, yaw, yaw_std)
        return h, Ph

    def _judge_yaw(self, h: np.ndarray, Ph: np.ndarray, yaw: float,
                   yaw_std: float) -> tuple[np.ndarray, np.ndarray, bool]:
        """Heading update with the innovation wrapped to (-pi, pi]; gated on its own so a bad yaw
        from an otherwise good tag pose does not spin the formation. The flag: taken."""
        innovation = float(wrap_angle(yaw - h[0]))
        r = yaw_std**2
        s = Ph[0, 0] + r
        nis = innovation**2 / s
        if nis > self.spec.gate_nis_yaw:
            return h, Ph, False
        dof = self.spec.yaw_noise_dof
        if dof is not None and nis > 1.0:
            # Heavy-tailed noise inside the gate (one IRLS step of a Student-t likelihood): the
            # measurement's variance grows with its normalised innovation.
            s = Ph[0, 0] + r * (dof + nis) / (dof + 1.0)
        k = Ph[:, 0] / s
        h = h + k * innovation
        h[0] = wrap_angle(h[0])
        Ph = Ph - np.outer(k, Ph[0, :])
        return h, 0.5 * (Ph + Ph.T), True


class KalmanPlatformEstimator(HeadingFilter, LagBufferEstimator[_FilterState]):
    """Constant-velocity Kalman filter with a rewind buffer, NIS gate and yaw-rate filter."""

    def __init__(self, spec: EstimatorSpec | None = None,
                 platform_brake_mps2: float | None = None) -> None:
        self.spec = spec or EstimatorSpec()
        # The declared platform's hardest brake (PlatformPrior.max_brake_mps2): how far its
        # speed may have changed while unseen, for a restart's velocity prior. None: 0.25 m/s.
        self.platform_brake_mps2 = platform_brake_mps2
        self.reset()

    # --- public interface ------------------------------------------------------------------

    def estimate(self, t_now: float) -> PlatformEstimate:
        state = self._newest_state()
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
        if self.spec.level_platform:
            # Height: a random walk; the vertical velocity is held at zero (F and Q on vz zero).
            F = F.copy()
            F[2, 5] = F[5, 5] = 0.0
            Q = Q.copy()
            Q[5, :] = Q[:, 5] = Q[2, :] = Q[:, 2] = 0.0
            Q[2, 2] = self.spec.process_height_psd_m2_s * abs(dt)
        return F @ x, F @ P @ F.T + Q

    def _apply(self, state: _FilterState | None,
               m: PlatformMeasurement) -> tuple[_FilterState, bool]:
        """One predict-gate-update step at the measurement's capture time."""
        if state is None:
            return self._initial_state(m), True
        dt = m.t_capture - state.t
        x, P = self._predict_cv(state.x, state.P, dt, state.h[1])
        h, Ph = self._predict_yaw(state.h, state.Ph, dt)

        yaw_std = measurement_yaw_std(m, self.spec)
        # The heading after the fix's yaw, kept only if the fix is accepted.
        h_new, Ph_new, tag_taken = self._judge_yaw(h, Ph, m.yaw, yaw_std)
        position = _rebased(m, float(h_new[0]))
        R = np.eye(3) * self._measurement_std(m) ** 2
        innovation = position - x[:3]
        S = P[:3, :3] + R
        S_inv = np.linalg.inv(S)
        nis = float(innovation @ S_inv @ innovation)
        if nis > self.spec.gate_nis_position:
            rejections = state.consecutive_rejections + 1
            if rejections >= self.spec.max_consecutive_rejections:
                return self._restart_position(m, x, P, h, Ph, state), True  # a jump
            h, Ph, refusals = self._heading_judged(m, h, Ph, tag_taken, state.heading_refusals)
            refused = (*state.refused, (m.t_capture, float(position[0]), float(position[1]),
                                        float(R[0, 0])))
            return replace(state, t=m.t_capture, x=x, P=P, h=h, Ph=Ph,
                           consecutive_rejections=rejections, heading_refusals=refusals,
                           refused=refused), False

        K = P @ _H.T @ S_inv
        x = x + K @ innovation
        IKH = _I6 - K @ _H
        P = IKH @ P @ IKH.T + K @ R @ K.T  # Joseph form: stays symmetric positive definite
        h_new, Ph_new, refusals = self._heading_after_fix(m, x, P, h_new, Ph_new, tag_taken,
                                                          state.heading_refusals)
        return _FilterState(m.t_capture, x, P, h_new, Ph_new, 0, m.t_capture, refusals), True

    def _restart_position(self, m: PlatformMeasurement, x: np.ndarray, P: np.ndarray,
                          h: np.ndarray, Ph: np.ndarray, state: _FilterState) -> _FilterState:
        """Restart on `m` after a run of rejections (`state.refused`, before `m`): the
        horizontal position and velocity from the run's track (`refit_from_run`, the predicted
        velocity its prior, loosened by the jump's speed error; flow-carried poses count by
        their larger noise), the height from the fix; the vertical velocity and the heading
        filter kept as predicted (zeroing the yaw rate on a curve would spin the formation the
        wrong way while it re-converges)."""
        h, Ph = self._update_yaw(h, Ph, m.yaw, measurement_yaw_std(m, self.spec))
        position = _rebased(m, float(h[0]))
        var = self._measurement_std(m) ** 2
        run = (*state.refused, (m.t_capture, float(position[0]), float(position[1]), var))
        jump = jump_speed_std(m.t_capture - state.t_last_fix, self.platform_brake_mps2)
        prior_var = np.diag(P)[3:5] + jump**2
        fitted = refit_from_run(run, m.t_capture, x[3:5], prior_var)
        assert fitted is not None  # the run holds `m` at least
        xy, vxy, cov = fitted
        restarted = np.zeros((6, 6))
        idx = [0, 1, 3, 4]
        restarted[np.ix_(idx, idx)] = cov
        restarted[2, 2] = var
        restarted[5, 5] = P[5, 5] + jump**2
        state_x = np.array([xy[0], xy[1], position[2], vxy[0], vxy[1], x[5]])
        return _FilterState(m.t_capture, state_x, restarted, h, Ph, 0, m.t_capture)
