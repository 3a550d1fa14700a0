"""The drones' onboard reaction to a quiet radio, one model for every simulated Crazyflie.

`LinkWatchdog(spec, n)` is what the firmware's commander does with the setpoint it last heard,
vectorised over N drones. Each control step the caller (the simulator's backend, or the CRTP
emulator's server) passes the time since each drone last heard a setpoint, the setpoint it
holds, and which drones rest on a surface; it gets back what the onboard controller tracks:

- `stock` (a stock Crazyflie): the held setpoint until `watchdog_level_s`, then level
  attitude with the height held (`Mode.LEVEL`: the drone coasts on its speed), then from
  `watchdog_shutdown_s` motors off (`Mode.IDLE`: it falls).
- `hold_and_land` (named non-stock firmware): after `hold_after_s` the position setpoint held
  with its velocity and acceleration zeroed (not while landing), after `land_after_s` straight
  down from it at `land_descent_mps`, motors off once resting.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from swarmhive.config import FirmwareSpec
from swarmhive.mission.interface import Mode

# (modes, positions, velocities, accelerations, yaws), arrays over drones
Setpoints = Sequence[np.ndarray]


class LinkWatchdog:
    def __init__(self, spec: FirmwareSpec, n_drones: int):
        self.spec = spec
        self.holding = np.zeros(n_drones, dtype=bool)
        self.landing = np.zeros(n_drones, dtype=bool)
        self._land_from = np.zeros((n_drones, 3))
        self._land_t = np.zeros(n_drones)

    def heard(self, mask: np.ndarray) -> None:
        """Drones in `mask` received a setpoint: their watchdog starts over (not a landing
        already under way, which the firmware finishes)."""
        self.holding &= ~np.asarray(mask, bool)

    @property
    def acting(self) -> np.ndarray:
        """(N,) bool: drones whose setpoint the watchdog overrides for good (landing)."""
        return self.landing.copy()

    def apply(self, t: float, silent_s: np.ndarray, setpoints: Setpoints,
              resting: np.ndarray) -> bool:
        """Overwrite the held `setpoints` (modes, positions, velocities, accelerations, yaws:
        arrays over drones, changed in place, as the firmware overwrites the setpoint it holds)
        with what each drone's watchdog makes of them at time t (s); True when any watchdog
        acted. `silent_s` (N,) s since each drone's last setpoint, `resting` (N,) bool on a
        surface."""
        silent_s = np.asarray(silent_s, float)
        if self.spec.link_loss == "stock":
            return self._stock(silent_s, setpoints)
        return self._hold_and_land(t, silent_s, setpoints, np.asarray(resting, bool))

    def _stock(self, silent_s: np.ndarray, setpoints: Setpoints) -> bool:
        spec = self.spec
        level = silent_s > spec.watchdog_level_s
        if not level.any():
            return False
        modes, _, velocities, accelerations, _ = setpoints
        flying = (modes != Mode.IDLE) & (modes != Mode.CUT)
        modes[level & flying] = Mode.LEVEL
        modes[level & (silent_s > spec.watchdog_shutdown_s)] = Mode.IDLE
        velocities[level] = 0.0
        accelerations[level] = 0.0
        return True

    def _hold_and_land(self, t: float, silent_s: np.ndarray, setpoints: Setpoints,
                       resting: np.ndarray) -> bool:
        spec = self.spec
        modes, positions, velocities, accelerations, _ = setpoints
        # Hold the last position setpoint at rest: the stale velocity would carry the drone on
        # by up to v / kp_pos, into its neighbours. Not in a landing (a descending setpoint):
        # its feed-forward carries the pad's velocity, and a hold strands the drone over a pad
        # sliding away; it goes on until the landing takes over.
        hold = (silent_s > spec.hold_after_s) & ~self.holding & ~self.landing
        due = silent_s > spec.land_after_s
        if not (hold.any() or due.any() or self.landing.any()):
            return False
        hold &= velocities[:, 2] > -spec.landing_vz_mps
        self.holding |= hold
        velocities[hold] = 0.0
        accelerations[hold] = 0.0
        started = due & ~self.landing
        self._land_from[started] = positions[started]
        self._land_t[started] = t
        self.landing |= due
        idx = np.flatnonzero(self.landing)
        positions[idx] = self._land_from[idx]
        positions[idx, 2] -= spec.land_descent_mps * (t - self._land_t[idx])
        velocities[idx] = [0.0, 0.0, -spec.land_descent_mps]
        accelerations[idx] = 0.0
        modes[idx] = np.where(resting[idx], Mode.CUT, Mode.FULL_STATE)
        return True
