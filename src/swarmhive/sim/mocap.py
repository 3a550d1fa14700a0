"""Motion capture (Vicon in the paper): the drones' poses, never the robot's.

Frames are captured at `MocapSpec.rate_hz` on the simulation clock, each stamped with its capture
time, perturbed by Gaussian position noise and a small random rotation (rotation-vector noise),
and delivered `latency_s` later. A drone drops out of a frame with `dropout_prob`: its `valid`
flag is False and its row repeats its last valid pose (as a tracker holding the last solution).
"""

from __future__ import annotations

from collections import deque

import numpy as np

from swarmhive.config import MocapSpec
from swarmhive.mission.interface import MocapFrame


def _product_map() -> np.ndarray:
    """(16, 4): outer(a, b).ravel() @ M = a (x) b, quaternions (x, y, z, w)."""
    m = np.zeros((4, 4, 4))
    for i, a in enumerate(np.eye(4)):
        for j, b in enumerate(np.eye(4)):
            m[i, j, :3] = a[3] * b[:3] + b[3] * a[:3] + np.cross(a[:3], b[:3])
            m[i, j, 3] = a[3] * b[3] - a[:3] @ b[:3]
    return m.reshape(16, 4)


PRODUCT_MAP = _product_map()
PRODUCT_MAP_T = np.ascontiguousarray(PRODUCT_MAP.T)  # (4, 16), for quaternions as (4, N) rows


class MocapSystem:
    """Captures frames from the world's true poses; `pop(t)` returns those arrived by t."""

    def __init__(self, spec: MocapSpec, n_drones: int, rng: np.random.Generator):
        self.spec = spec
        self.rng = rng
        self.period_s = 1.0 / spec.rate_hz
        self.next_capture_s = 0.0
        self._captures = 0
        self._last_positions = np.zeros((n_drones, 3))
        self._last_quaternions = np.tile([0.0, 0.0, 0.0, 1.0], (n_drones, 1))
        # (4, N): products over rows of N (the world's quaternions are rows of its state).
        self._perturbation = np.zeros((4, n_drones))
        self._perturbation[3] = 1.0
        self._products = np.empty((4, 4, n_drones))
        self._in_flight: deque[tuple[float, MocapFrame]] = deque()

    def due(self, t: float) -> bool:
        return t >= self.next_capture_s - 1e-9

    def capture(self, t: float, positions: np.ndarray, quaternions: np.ndarray) -> None:
        """Take one frame of the true poses at time t (s)."""
        spec, rng, n = self.spec, self.rng, len(positions)
        position_noise, attitude_noise = spec.position_noise_m, spec.attitude_noise_rad
        if position_noise > 0 or attitude_noise > 0:
            noise = rng.standard_normal((n, 6))
            measured_p = positions + noise[:, 0:3] * position_noise
        else:
            measured_p = positions.copy()
        if attitude_noise > 0:
            # q (x) (h, 1) with h = half the rotation-vector noise, then renormalised.
            perturbation, products = self._perturbation, self._products
            np.multiply(noise[:, 3:6].T, 0.5 * attitude_noise, out=perturbation[0:3])
            q = quaternions.T
            np.multiply(q[:, None, :], perturbation[None, :, :], out=products)
            measured_q = np.ascontiguousarray((PRODUCT_MAP_T @ products.reshape(16, n)).T)
            measured_q /= np.sqrt(np.einsum("ij,ij->i", measured_q, measured_q))[:, None]
        else:
            measured_q = quaternions.copy()
        valid = np.ones(n, dtype=bool)
        if spec.dropout_prob > 0:
            valid = rng.random(n) >= spec.dropout_prob
            measured_p[~valid] = self._last_positions[~valid]
            measured_q[~valid] = self._last_quaternions[~valid]
        self._last_positions = measured_p
        self._last_quaternions = measured_q
        frame = MocapFrame(t_capture=t, positions=measured_p, quaternions=measured_q, valid=valid)
        self._in_flight.append((t + spec.latency_s, frame))
        self._captures += 1
        self.next_capture_s = self._captures * self.period_s

    def pop(self, t: float) -> list[MocapFrame]:
        """Frames whose arrival time (capture + latency) is at or before t, oldest first."""
        frames = []
        while self._in_flight and self._in_flight[0][0] <= t + 1e-9:
            frames.append(self._in_flight.popleft()[1])
        return frames
