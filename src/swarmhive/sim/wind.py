"""Wind: a constant mean plus Dryden-type turbulence, seeded.

The gust is the low-order Dryden form (MIL-F-8785C; as in rotorpy's DrydenGust): each axis is
white noise through a first-order filter with time constant L / V, whose stationary standard
deviation is the gust intensity sigma (vertical: sigma / 2, low-altitude turbulence is weaker
vertically). V is the mean wind speed, at least 1 m/s so a calm day still has a finite
correlation time. The gust is one field shared by the swarm: its drones fly within a metre of
each other, far inside the length scale L (10 m by default). The filter is discretised exactly:
g[k+1] = a g[k] + sigma sqrt(1 - a^2) xi, a = exp(-dt V / L).
"""

from __future__ import annotations

import numpy as np

from swarmhive.config import WindSpec


class WindField:
    """`velocity` (3,) m/s, world frame, the air velocity at the swarm; `update(dt)` steps it."""

    def __init__(self, spec: WindSpec, rng: np.random.Generator):
        self.spec = spec
        self.rng = rng
        self.mean = np.asarray(spec.mean_mps, dtype=float)
        self.sigma = spec.gust_intensity_mps * np.array([1.0, 1.0, 0.5])
        self.time_constant_s = spec.gust_length_scale_m / max(float(np.linalg.norm(self.mean)),
                                                              1.0)
        self.gusty = spec.gust_intensity_mps > 0
        self.gust = rng.normal(0.0, 1.0, 3) * self.sigma if self.gusty else np.zeros(3)
        self.velocity = self.mean + self.gust
        self.active = self.gusty or bool(np.any(self.mean != 0))

    def update(self, dt: float) -> np.ndarray:
        if self.gusty:
            a = np.exp(-dt / self.time_constant_s)
            self.gust = a * self.gust + self.sigma * np.sqrt(1.0 - a * a) * self.rng.normal(
                0.0, 1.0, 3)
            self.velocity = self.mean + self.gust
        return self.velocity
