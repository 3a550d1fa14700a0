"""An interacting-multiple-model (IMM) platform estimator: a robot that drives, brakes, stops
and turns.

Why. The Kalman estimator's single constant-velocity (coordinated-turn) model explains a brake
as noise: after a robot at 1.5 m/s stops it keeps predicting motion for the filter's time
constant, and a swarm aiming at the prediction overshoots a pad that stands still. An IMM runs
one filter per motion mode and weighs them by how well each explains the fixes (Blom and
Bar-Shalom 1988; Bar-Shalom, Li and Kirubarajan, "Estimation with Applications to Tracking and
Navigation", section 11.6), so a stop is a switch to the stationary mode within a few fixes.

Modes, on the horizontal state [x, y, vx, vy, ax, ay] (world frame, m, m/s, m/s^2):
  - cv: constant velocity with white acceleration (acceleration held at zero);
  - ca: constant acceleration with white jerk: the brake and the drive-off;
  - ct: coordinated turn at the heading filter's yaw rate (estimation.kalman's transition);
  - stationary: velocity and acceleration zero, the position a slow random walk.
Each measurement: the modes' states are mixed by the Markov switching probabilities, each mode
predicts to the capture time and updates on the fix, and the mode probabilities are
re-weighted by the modes' likelihoods (the standard IMM cycle). The height is the Kalman
estimator's random walk and the heading its yaw filter (`HeadingFilter`), shared by all modes.

Gate, lag buffer and restart are the Kalman estimator's: NIS of the combined prediction on
(x, y, z) against `EstimatorSpec.gate_nis_position`, rewinds of late fixes (estimation.lag_buffer),
a restart on the fix after `max_consecutive_rejections`, every mode's position and velocity
refitted to the run of refused fixes (`estimation.kalman.refit_from_run`, each mode's own
predicted velocity its prior).

Estimate. `estimate(t)` predicts every mode to t with its own model and reports the mixture of
the modes at least `ImmSpec.min_mode_probability` probable: its covariance holds each mode's
covariance and the spread of their means, so predicted far ahead (the touchdown), a filter that
cannot yet tell a brake from a steady drive reports that it cannot. The mode probabilities are
held over the prediction (no further switching): a switch after the last fix is for the next
fixes to show, and the ground station climbs back from a descent when they do.

Frames: world, z up. Units SI. Pure and deterministic: numpy only, no I/O, no randomness.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmhive.config import EstimatorSpec
from swarmhive.config.ground_station import ImmSpec
from swarmhive.estimation.base import (
    PlatformEstimate,
    PlatformMeasurement,
    invalid_estimate,
    measurement_std,
    measurement_yaw_std,
)
from swarmhive.estimation.kalman import (
    HeadingFilter,
    _rebased,
    _turn_transition,
    jump_speed_std,
    refit_from_run,
)
from swarmhive.estimation.lag_buffer import LagBufferEstimator
from swarmhive.geometry import wrap_angle

MODES = ("cv", "ca", "ct", "stationary")
_N = len(MODES)
_H = np.hstack([np.eye(2), np.zeros((2, 4))])  # the fix measures x, y
_INITIAL_STD = np.array([0.0, 0.0, 3.0, 3.0, 2.5, 2.5])  # speed up to the 5 m/s profile
_HELD_VAR = 1e-8  # variance left on a component a mode holds at zero (keeps P invertible)


@dataclass(frozen=True)
class _ImmState:
    """At time `t`: per mode the horizontal state (M, 6) and covariance (M, 6, 6), the mode
    probabilities (M,), the height and its variance, the heading filter (2,) (2, 2), the count
    of consecutive rejections and the last accepted fix's time."""

    t: float
    x: np.ndarray
    P: np.ndarray
    mu: np.ndarray
    z: float
    Pz: float
    h: np.ndarray
    Ph: np.ndarray
    consecutive_rejections: int
    t_last_fix: float
    heading_refusals: int = 0  # detections in a row whose heading evidence was all refused
    # The refused fixes since the last accepted one, (t, x, y, variance) each: the restart's track.
    refused: tuple[tuple[float, float, float, float], ...] = ()


def _transition(mode: str, dt: float, yaw_rate: float, imm: ImmSpec
                ) -> tuple[np.ndarray, np.ndarray]:
    """(6, 6) transition and process noise of one mode over dt (s)."""
    adt = abs(dt)  # predicting backwards still adds uncertainty
    eye = np.eye(2)
    F = np.zeros((6, 6))
    Q = np.zeros((6, 6))
    if mode in ("cv", "ct"):
        if mode == "ct":
            F[:4, :4] = _turn_transition(dt, yaw_rate)[np.ix_([0, 1, 3, 4], [0, 1, 3, 4])]
        else:
            F[:4, :4] = np.block([[eye, dt * eye], [0 * eye, eye]])
        q = imm.cv_accel_std_mps2**2
        Q[:4, :4] = q * np.block([[adt**3 / 3 * eye, adt**2 / 2 * eye],
                                  [adt**2 / 2 * eye, adt * eye]])
        Q[4:, 4:] = _HELD_VAR * eye
    elif mode == "ca":
        F = np.block([[eye, dt * eye, dt**2 / 2 * eye],
                      [0 * eye, eye, dt * eye],
                      [0 * eye, 0 * eye, eye]])
        q = imm.ca_jerk_std_mps3**2
        Q = q * np.block([[adt**5 / 20 * eye, adt**4 / 8 * eye, adt**3 / 6 * eye],
                          [adt**4 / 8 * eye, adt**3 / 3 * eye, adt**2 / 2 * eye],
                          [adt**3 / 6 * eye, adt**2 / 2 * eye, adt * eye]])
    else:  # stationary
        F[:2, :2] = eye
        Q[:2, :2] = imm.stationary_walk_m_per_sqrt_s**2 * adt * eye
        Q[2:, 2:] = _HELD_VAR * np.eye(4)
    return F, Q


def _switching(dt: float, imm: ImmSpec) -> np.ndarray:
    """(M, M) Markov matrix, row i to column j, over dt (s)."""
    leave = 1.0 - np.exp(-abs(dt) / imm.mode_sojourn_s)
    pi = np.full((_N, _N), leave / (_N - 1))
    np.fill_diagonal(pi, 1.0 - leave)
    return pi


def _combine(x: np.ndarray, P: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean (6,) and covariance (6, 6) of the Gaussian mixture of (x, P) with weights w."""
    w = w / w.sum()
    mean = w @ x
    spread = x - mean
    cov = np.einsum("m,mij->ij", w, P) + np.einsum("m,mi,mj->ij", w, spread, spread)
    return mean, cov


class ImmPlatformEstimator(HeadingFilter, LagBufferEstimator[_ImmState]):
    """IMM of constant-velocity, constant-acceleration, coordinated-turn and stationary modes."""

    def __init__(self, spec: EstimatorSpec | None = None, imm: ImmSpec | None = None,
                 platform_brake_mps2: float | None = None) -> None:
        self.spec = spec or EstimatorSpec()
        self.imm = imm or ImmSpec()
        self.platform_brake_mps2 = platform_brake_mps2  # as the Kalman estimator's
        self.reset()

    def mode_probabilities(self) -> dict[str, float]:
        """The modes' probabilities after the newest measurement (empty before any)."""
        state = self._newest_state()
        if state is None:
            return {}
        return {mode: float(p) for mode, p in zip(MODES, state.mu, strict=True)}

    def estimate(self, t_now: float) -> PlatformEstimate:
        state = self._newest_state()
        if state is None:
            return invalid_estimate(t_now)
        dt = float(t_now) - state.t
        xs, Ps = self._predict_modes(state.x, state.P, dt, float(state.h[1]))
        keep = state.mu >= min(self.imm.min_mode_probability, float(state.mu.max()))
        mean, cov = _combine(xs[keep], Ps[keep], state.mu[keep])
        h, Ph = self._predict_yaw(state.h, state.Ph, dt)
        pz = state.Pz + self.spec.process_height_psd_m2_s * abs(dt)
        position_cov = np.zeros((3, 3))
        position_cov[:2, :2] = cov[:2, :2]
        position_cov[2, 2] = pz
        age = float(t_now) - state.t_last_fix
        return PlatformEstimate(
            t=float(t_now), position=np.array([mean[0], mean[1], state.z]),
            velocity=np.array([mean[2], mean[3], 0.0]), yaw=float(wrap_angle(h[0])),
            yaw_rate=float(h[1]), position_cov=position_cov,
            valid=age <= self.spec.max_prediction_s, age_s=age)

    # --- the filter --------------------------------------------------------------------------

    def _predict_modes(self, x: np.ndarray, P: np.ndarray, dt: float,
                       yaw_rate: float) -> tuple[np.ndarray, np.ndarray]:
        xs, Ps = np.empty_like(x), np.empty_like(P)
        for j, mode in enumerate(MODES):
            F, Q = _transition(mode, dt, yaw_rate, self.imm)
            xs[j] = F @ x[j]
            Ps[j] = F @ P[j] @ F.T + Q
        return xs, Ps

    def _initial_state(self, m: PlatformMeasurement) -> _ImmState:
        std = _INITIAL_STD.copy()
        std[:2] = measurement_std(m, self.spec)
        x0 = np.zeros(6)
        x0[:2] = m.position[:2]
        x = np.repeat(x0[None], _N, axis=0)
        P = np.repeat(np.diag(std**2)[None], _N, axis=0)
        mu = np.full(_N, 1.0 / _N)
        Ph = np.diag([measurement_yaw_std(m, self.spec)**2, 1.0])
        return _ImmState(m.t_capture, x, P, mu, float(m.position[2]),
                         measurement_std(m, self.spec)**2, np.array([m.yaw, 0.0]), Ph,
                         0, m.t_capture)

    def _apply(self, state: _ImmState | None,
               m: PlatformMeasurement) -> tuple[_ImmState, bool]:
        if state is None:
            return self._initial_state(m), True
        dt = m.t_capture - state.t
        # Mixing: each mode starts from the mixture of the modes it may have come from.
        c = state.mu @ _switching(dt, self.imm)  # predicted mode probabilities (M,)
        weights = (_switching(dt, self.imm) * state.mu[:, None]) / np.maximum(c, 1e-300)
        x0 = np.empty_like(state.x)
        P0 = np.empty_like(state.P)
        for j in range(_N):
            x0[j], P0[j] = _combine(state.x, state.P, weights[:, j])
        xs, Ps = self._predict_modes(x0, P0, dt, float(state.h[1]))
        h, Ph = self._predict_yaw(state.h, state.Ph, dt)
        pz = state.Pz + self.spec.process_height_psd_m2_s * abs(dt)

        h_new, Ph_new, tag_taken = self._judge_yaw(h, Ph, m.yaw,
                                                   measurement_yaw_std(m, self.spec))
        position = _rebased(m, float(h_new[0]))
        r = measurement_std(m, self.spec)**2
        # The gate: the combined prediction's NIS on (x, y, z).
        mean, cov = _combine(xs, Ps, c)
        nu_xy = position[:2] - mean[:2]
        nu_z = float(position[2] - state.z)
        nis = float(nu_xy @ np.linalg.solve(cov[:2, :2] + r * np.eye(2), nu_xy)
                    + nu_z**2 / (pz + r))
        if nis > self.spec.gate_nis_position:
            rejections = state.consecutive_rejections + 1
            if rejections >= self.spec.max_consecutive_rejections:
                return self._restart(m, xs, Ps, c, pz, h, Ph, state), True  # a jump
            h, Ph, refusals = self._heading_judged(m, h, Ph, tag_taken, state.heading_refusals)
            refused = (*state.refused, (m.t_capture, float(position[0]), float(position[1]), r))
            return _ImmState(m.t_capture, xs, Ps, c, state.z, pz, h, Ph, rejections,
                             state.t_last_fix, refusals, refused), False

        log_likelihood = np.empty(_N)
        R = r * np.eye(2)
        for j in range(_N):
            S = Ps[j][:2, :2] + R
            nu = position[:2] - xs[j][:2]
            S_inv = np.linalg.inv(S)
            K = Ps[j] @ _H.T @ S_inv
            xs[j] = xs[j] + K @ nu
            IKH = np.eye(6) - K @ _H
            Ps[j] = IKH @ Ps[j] @ IKH.T + K @ R @ K.T  # Joseph form
            log_likelihood[j] = -0.5 * (nu @ S_inv @ nu + np.log(np.linalg.det(2 * np.pi * S)))
        posterior = c * np.exp(log_likelihood - log_likelihood.max())
        mu = posterior / posterior.sum()
        gain = pz / (pz + r)
        z = state.z + gain * nu_z
        pz = (1.0 - gain) * pz
        # The Kalman estimator's heading update from the motion, on the combined velocity.
        mean, cov = _combine(xs, Ps, mu)
        x6 = np.array([mean[0], mean[1], 0.0, mean[2], mean[3], 0.0])
        P6 = np.zeros((6, 6))
        P6[3:5, 3:5] = cov[2:4, 2:4]
        h_new, Ph_new, refusals = self._heading_after_fix(m, x6, P6, h_new, Ph_new, tag_taken,
                                                          state.heading_refusals)
        return _ImmState(m.t_capture, xs, Ps, mu, z, pz, h_new, Ph_new, 0, m.t_capture,
                         refusals), True

    def _restart(self, m: PlatformMeasurement, xs: np.ndarray, Ps: np.ndarray, mu: np.ndarray,
                 pz: float, h: np.ndarray, Ph: np.ndarray, state: _ImmState) -> _ImmState:
        """Restart after a run of rejections (`state.refused`, before `m`): every mode's position
        and velocity refitted to the run's track with the mode's predicted velocity as its prior,
        loosened by the jump's speed error (estimation.kalman, for the same reasons); its
        acceleration and the heading kept as predicted."""
        h, Ph = self._update_yaw(h, Ph, m.yaw, measurement_yaw_std(m, self.spec))
        position = _rebased(m, float(h[0]))
        r = measurement_std(m, self.spec)**2
        run = (*state.refused, (m.t_capture, float(position[0]), float(position[1]), r))
        jump = jump_speed_std(m.t_capture - state.t_last_fix, self.platform_brake_mps2)
        xs = xs.copy()
        Ps = Ps.copy()
        for j in range(_N):
            prior_var = np.diag(Ps[j])[2:4] + jump**2
            fitted = refit_from_run(run, m.t_capture, xs[j, 2:4], prior_var)
            assert fitted is not None  # the run holds `m` at least
            xy, vxy, cov = fitted
            xs[j, :2], xs[j, 2:4] = xy, vxy
            Ps[j, :4, :] = 0.0
            Ps[j, :, :4] = 0.0
            Ps[j, :4, :4] = cov
        return _ImmState(m.t_capture, xs, Ps, mu, float(position[2]), r, h, Ph, 0, m.t_capture)
