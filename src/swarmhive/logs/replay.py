"""Replay a flight log through a fresh ground station and compare what it commands.

`replay_flight(flight)` builds a `GroundStation` from the logged scenario and method (or a
changed scenario: "what would the new planner have commanded on that flight"), feeds it the
logged `Observations` tick by tick, and compares its setpoints and phase changes with the
logged ones. The ground station is a deterministic function of its observations, so replaying
a log with the scenario it was flown with reproduces every setpoint bit for bit.

The replay is open loop: the world does not react to changed commands, so past the first
divergence the replayed commands answer "given what the swarm really saw", not "what would
have happened".
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from swarmhive.config import Scenario
from swarmhive.logs.log_reader import LoggedFlight, LoggedPhase
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.interface import Mode

# A setpoint differing by more than this is a divergence, not round-off (m, m/s, m/s^2, rad):
# nanometres, far below any controller's resolution and far above float64 noise at 10 m.
DIVERGENCE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Divergence:
    """The first tick where the replayed ground station did something else."""

    tick: int
    t: float  # s, backend clock
    what: str  # "setpoints", "mode" or "phase"
    detail: str

    def as_dict(self) -> dict:
        return {"tick": self.tick, "t": self.t, "what": self.what, "detail": self.detail}


@dataclass
class ReplayResult:
    ticks: int
    t_first: float
    t_last: float
    max_position_diff_m: float
    max_position_diff_t: float  # s, when the largest position difference occurred
    max_velocity_diff_mps: float
    max_acceleration_diff_mps2: float
    max_yaw_diff_rad: float
    mode_mismatches: int  # (tick, drone) pairs with a different mode
    first_divergence: Divergence | None
    phases_logged: list[LoggedPhase] = field(default_factory=list)
    phases_replayed: list[LoggedPhase] = field(default_factory=list)

    @property
    def phases_identical(self) -> bool:
        return self.phases_logged == self.phases_replayed

    @property
    def identical(self) -> bool:
        return self.first_divergence is None

    def as_dict(self) -> dict:
        """The replay.json document (numbers in SI units)."""
        return {
            "ticks": self.ticks, "t_first": self.t_first, "t_last": self.t_last,
            "identical": self.identical,
            "max_position_diff_m": self.max_position_diff_m,
            "max_position_diff_t": self.max_position_diff_t,
            "max_velocity_diff_mps": self.max_velocity_diff_mps,
            "max_acceleration_diff_mps2": self.max_acceleration_diff_mps2,
            "max_yaw_diff_rad": self.max_yaw_diff_rad,
            "mode_mismatches": self.mode_mismatches,
            "first_divergence": (None if self.first_divergence is None
                                 else self.first_divergence.as_dict()),
            "phases_identical": self.phases_identical,
            "phases_logged": [_phase_dict(p) for p in self.phases_logged],
            "phases_replayed": [_phase_dict(p) for p in self.phases_replayed],
        }


def _phase_dict(phase: LoggedPhase) -> dict:
    return {"t": phase.t, "phase": phase.phase, "reason": phase.reason}


def replay_flight(flight: LoggedFlight, scenario: Scenario | None = None) -> ReplayResult:
    """Feed the logged observations to a fresh GroundStation built from `scenario` (default:
    the logged one) and the logged method; compare its commands and phases with the log's."""
    gs = GroundStation((flight.scenario if scenario is None else scenario).ground_station,
                       flight.method)
    logged = flight.commands
    ticks = len(flight.observations)
    n = len(flight.drone_names)
    modes = np.empty((ticks, n), dtype=int)
    positions, velocities, accelerations = (np.empty((ticks, n, 3)) for _ in range(3))
    yaws = np.empty((ticks, n))
    for k, obs in enumerate(flight.observations):
        command = gs.tick(obs)
        modes[k] = command.modes
        positions[k] = command.positions
        velocities[k] = command.velocities
        accelerations[k] = command.accelerations
        yaws[k] = command.yaws
    # Per tick and drone: distance between the setpoints (m, m/s, m/s^2), |yaw difference|.
    position_diff = np.linalg.norm(positions - logged.positions, axis=2)
    velocity_diff = np.linalg.norm(velocities - logged.velocities, axis=2)
    acceleration_diff = np.linalg.norm(accelerations - logged.accelerations, axis=2)
    yaw_diff = np.abs(np.angle(np.exp(1j * (yaws - logged.yaws))))
    mode_diff = modes != logged.modes
    replayed = [LoggedPhase(p.t, p.phase.value, p.reason) for p in gs.log.phases]
    divergence = _first_divergence(flight, position_diff, velocity_diff, acceleration_diff,
                                   yaw_diff, modes, replayed)
    return ReplayResult(
        ticks=ticks, t_first=float(logged.t[0]), t_last=float(logged.t[-1]),
        max_position_diff_m=float(position_diff.max()),
        max_position_diff_t=float(logged.t[np.unravel_index(position_diff.argmax(),
                                                            position_diff.shape)[0]]),
        max_velocity_diff_mps=float(velocity_diff.max()),
        max_acceleration_diff_mps2=float(acceleration_diff.max()),
        max_yaw_diff_rad=float(yaw_diff.max()), mode_mismatches=int(mode_diff.sum()),
        first_divergence=divergence, phases_logged=list(flight.phases),
        phases_replayed=replayed)


def _first_divergence(flight, position_diff, velocity_diff, acceleration_diff, yaw_diff,
                      modes, replayed) -> Divergence | None:
    """The earliest setpoint, mode or phase difference (phases first within one tick)."""
    names, t = flight.drone_names, flight.commands.t
    mode_diff = modes != flight.commands.modes
    candidates = []
    phase = _first_phase_divergence(flight.phases, replayed)
    if phase is not None:
        phase_t, detail = phase
        tick = int(np.searchsorted(t, phase_t - DIVERGENCE_TOLERANCE))
        candidates.append(Divergence(tick, phase_t, "phase", detail))
    if mode_diff.any():
        k, i = np.argwhere(mode_diff)[0]
        candidates.append(Divergence(int(k), float(t[k]), "mode",
                                     f"{names[i]} mode {Mode(flight.commands.modes[k, i]).name} "
                                     f"logged, {Mode(modes[k, i]).name} replayed"))
    quantities = (("position", position_diff, "m"), ("velocity", velocity_diff, "m/s"),
                  ("acceleration", acceleration_diff, "m/s^2"), ("yaw", yaw_diff, "rad"))
    for name, diff, unit in quantities:
        over = diff > DIVERGENCE_TOLERANCE
        if over.any():
            k, i = np.argwhere(over)[0]
            candidates.append(Divergence(int(k), float(t[k]), "setpoints",
                                         f"{names[i]} {name} differs by {diff[k, i]:.3g} "
                                         f"{unit}"))
    if not candidates:
        return None
    order = {"phase": 0, "mode": 1, "setpoints": 2}
    return min(candidates, key=lambda d: (d.tick, order[d.what]))


def _first_phase_divergence(logged: list[LoggedPhase], replayed: list[LoggedPhase]):
    """(t, detail) of the first phase change that differs in phase, reason or time."""
    for a, b in zip(logged, replayed, strict=False):
        if a != b:
            return min(a.t, b.t), (f"logged {a.phase} at {a.t:.3f} s ({a.reason}), replayed "
                                   f"{b.phase} at {b.t:.3f} s ({b.reason})")
    if len(logged) > len(replayed):
        a = logged[len(replayed)]
        return a.t, f"logged {a.phase} at {a.t:.3f} s ({a.reason}), not replayed"
    if len(replayed) > len(logged):
        b = replayed[len(logged)]
        return b.t, f"replayed {b.phase} at {b.t:.3f} s ({b.reason}), not logged"
    return None
