"""Synthetic platform trajectories and delayed, noisy measurement streams for the estimators.

Imported by the tests beside it (a helper module, not a test file)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from swarmhive.estimation import PlatformMeasurement

PAD_HEIGHT_M = 0.70  # the pad surface above the floor (paper, section III-C)


@dataclass(frozen=True)
class Truth:
    """A platform trajectory: position (3,), velocity (3,), yaw at time t (s)."""

    position: Callable[[float], np.ndarray]
    velocity: Callable[[float], np.ndarray]
    yaw: Callable[[float], float]


def straight_line(velocity_mps: tuple[float, float]) -> Truth:
    v = np.array([*velocity_mps, 0.0])
    start = np.array([0.0, 0.0, PAD_HEIGHT_M])
    heading = float(np.arctan2(v[1], v[0]))
    return Truth(lambda t: start + v * t, lambda t: v.copy(), lambda t: heading)


def circle(radius_m: float = 2.0, speed_mps: float = 1.0) -> Truth:
    """Counter-clockwise circle starting at the origin heading +x, as the robot drives it."""
    rate = speed_mps / radius_m

    def position(t: float) -> np.ndarray:
        a = rate * t
        return np.array([radius_m * np.sin(a), radius_m * (1 - np.cos(a)), PAD_HEIGHT_M])

    def velocity(t: float) -> np.ndarray:
        a = rate * t
        return np.array([speed_mps * np.cos(a), speed_mps * np.sin(a), 0.0])

    return Truth(position, velocity, lambda t: float(np.angle(np.exp(1j * rate * t))))


@dataclass(frozen=True)
class Arrival:
    t_arrival: float
    measurement: PlatformMeasurement


def measurement_stream(truth: Truth, rng: np.random.Generator, duration_s: float,
                       rate_hz: float = 20.0, noise_m: float = 0.02, yaw_noise_rad: float = 0.02,
                       latency_mean_s: float = 0.045, latency_std_s: float = 0.008,
                       ) -> list[Arrival]:
    """Camera frames at `rate_hz`, each seen with Gaussian noise and delivered after a random
    latency (processing + link, as the leader's Pi), sorted by arrival: out of order wherever
    the latency jitter exceeds the frame period."""
    captures = np.arange(0.0, duration_s, 1.0 / rate_hz)
    latencies = np.maximum(latency_mean_s + latency_std_s * rng.standard_normal(captures.size),
                           0.001)
    arrivals = []
    for t, latency in zip(captures, latencies, strict=True):
        position = truth.position(t) + noise_m * rng.standard_normal(3)
        yaw = truth.yaw(t) + yaw_noise_rad * rng.standard_normal()
        arrivals.append(Arrival(t + latency, PlatformMeasurement(t, position, yaw)))
    return sorted(arrivals, key=lambda a: a.t_arrival)


def brake_and_stop(speed_mps: float = 1.5, brake_mps2: float = 2.0,
                   brake_at_s: float = 4.0) -> Truth:
    """Along +x at `speed_mps`, braking at `brake_mps2` from `brake_at_s` to a standstill."""
    stop_s = speed_mps / brake_mps2
    start = np.array([0.0, 0.0, PAD_HEIGHT_M])

    def distance(t: float) -> float:
        if t <= brake_at_s:
            return speed_mps * t
        b = min(t - brake_at_s, stop_s)
        return speed_mps * brake_at_s + speed_mps * b - 0.5 * brake_mps2 * b * b

    def speed(t: float) -> float:
        if t <= brake_at_s:
            return speed_mps
        return max(speed_mps - brake_mps2 * (t - brake_at_s), 0.0)

    return Truth(lambda t: start + np.array([distance(t), 0.0, 0.0]),
                 lambda t: np.array([speed(t), 0.0, 0.0]), lambda t: 0.0)
