"""The one flight loop: a backend, a ground station and sinks in; a `FlightResult` out.

    result = fly(backend, GroundStation(scenario.ground_station, "paper"), sinks=[recorder],
                 truth=backend)            # truth: only a simulator (or a scoring mocap) has it
    record = result.record(scenario_name, method, seed, platform_speed_mps)   # trial.json

The simulator, the lab (cflib) and software in the loop all fly through `fly`. Each tick the
loop asks the backend for what arrived until the tick's time, hands it to the ground station
and sends the command back; every sink sees (ground station, observations, command). On a
real-time backend a tick can come late (a slow tick, a stalled process): the schedule is then
re-anchored on the backend's clock, the missed ticks are counted as overruns and skipped,
never fired in a burst. The outcome of the flight is decided here only (`decide_outcome`).

Ground truth (touchdown points, crashes, true separations) reaches scoring only through the
optional `GroundTruth` the caller passes; without one the record keeps what the ground station
itself saw (motion capture), and landing errors are null.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.interface import Backend, BackendStop, MocapFrame, Observations, SwarmCommand
from swarmhive.mission.phases import Phase

FlightSink = Callable[[GroundStation, Observations, SwarmCommand], None]


@dataclass(frozen=True)
class TruthSnapshot:
    """What only the world knows, read once at the end of a flight (arrays over drones)."""

    landed_on_pad: np.ndarray  # (N,) bool: resting on the pad, motors off
    crashed: np.ndarray  # (N,) bool
    flying: np.ndarray  # (N,) bool: still in the air (before the backend closes)
    touchdown_xy: np.ndarray  # (N, 2) m, platform frame; nan where none
    touchdown_time_s: np.ndarray  # (N,) s, backend clock; nan where none
    min_separation_m: float  # smallest surface-to-surface distance over the flight
    collisions: int


class GroundTruth(Protocol):
    """A world that can score a flight: the simulator implements it (`SimBackend.truth`)."""

    def truth(self) -> TruthSnapshot: ...


@dataclass
class FlightResult:
    """How a flight went. `outcome` is one of landed, aborted, crashed, timeout, error."""

    outcome: str
    ground_station: GroundStation
    t_start: float
    t_end: float
    ticks: int
    overruns: int  # ticks skipped because the loop came late (real-time backends)
    landed: np.ndarray  # (N,) bool: resting on the pad (truth, or its height in mocap)
    truth: TruthSnapshot | None
    min_separation_m: float  # from truth when given, else from motion capture
    collisions: int
    stop_reason: str | None = None  # the backend stopped the flight (a lab's safety stop)
    exception: str | None = None  # what the loop raised, "Type: message (at file:line)"
    wall_time_s: float = 0.0
    extra: dict = field(default_factory=dict)  # backend-specific keys for the record

    def record(self, scenario: str, method: str, seed: int, platform_speed_mps: float) -> dict:
        """The trial.json document (its schema is shipped in swarmhive/schemas)."""
        gs = self.ground_station
        truth = self.truth
        drones = []
        for i, spec in enumerate(gs.config.drones):
            slot = gs.formation.slots[i]
            touchdown = None if truth is None else truth.touchdown_xy[i]
            has_touchdown = (touchdown is not None and bool(self.landed[i])
                             and bool(np.all(np.isfinite(touchdown))))
            drones.append({
                "name": spec.name, "role": spec.role, "landed": bool(self.landed[i]),
                "slot_xy": [float(slot[0]), float(slot[1])],
                "touchdown_xy": ([float(touchdown[0]), float(touchdown[1])]
                                 if has_touchdown and touchdown is not None else None),
                "landing_error_m": (float(np.linalg.norm(touchdown - slot))
                                    if has_touchdown and touchdown is not None else None),
            })
        time_to_land = None
        if self.outcome == "landed":
            if truth is not None:
                time_to_land = float(np.max(truth.touchdown_time_s[self.landed]))
            elif gs.log.cut_times and gs.t_start is not None:
                time_to_land = float(max(gs.log.cut_times.values()) - gs.t_start)
        record = {
            "scenario": scenario, "method": method, "seed": int(seed),
            "platform_speed_mps": float(platform_speed_mps), "outcome": self.outcome,
            "drones": drones, "min_separation_m": float(self.min_separation_m),
            "collisions": int(self.collisions), "time_to_land_s": time_to_land,
            "phases": [{"t": round(p.t, 3), "phase": p.phase.value, "reason": p.reason}
                       for p in gs.log.phases],
            "retries": gs.log.retries,
            "rejected_detections": gs.log.rejected_detections,
            "measurements": len(gs.log.measurements),
            "retired": [{"drone": gs.config.drones[i].name, "t": round(r.t, 3),
                         "reason": r.reason}
                        for i, r in sorted(gs.health.retirements.items())],
            "mocap_rejected": gs.health.mocap_rejected,
            "platform_rejected": gs.platform_gate.rejected,
            "tick_overruns": self.overruns,
        }
        if truth is not None:
            record["drones_left_flying"] = int(np.sum(truth.flying))
        record["exception"] = self.exception
        if self.exception is not None:
            record["error"] = self.exception
        if self.stop_reason is not None:
            record["safety_stop"] = self.stop_reason
        record["sim_time_s"] = float(self.t_end - self.t_start)
        record["wall_time_s"] = float(self.wall_time_s)
        record.update(self.extra)
        return record


def decide_outcome(gs: GroundStation, landed: np.ndarray, crashed: np.ndarray | None,
                   stop_reason: str | None, exception: str | None) -> str:
    """The flight's outcome, from the phase the ground station ended in and which drones came
    to rest where they should (`landed`, (N,) bool) or broke (`crashed`, truth only)."""
    if exception is not None:
        return "error"
    if crashed is not None and np.any(crashed):
        return "crashed"
    if stop_reason is not None:
        return "aborted"
    if gs.phase == Phase.LANDED and np.all(landed):
        return "landed"
    if gs.phase in (Phase.DONE, Phase.ABORT):
        return "aborted"
    retired = gs.health.retired
    if gs.phase == Phase.LANDED and retired.any() and np.all(landed[~retired]):
        return "aborted"  # the drones that could be flown landed; the others landed blind
    if gs.phase == Phase.LANDED:
        return "crashed"  # motors cut over the pad but not every drone came to rest on it
    return "timeout"


class MocapWatch:
    """Separations and the last valid pose of every drone, from the frames the ground station
    received: the record of a flight without ground truth."""

    def __init__(self, radii: np.ndarray):
        self.radii = radii
        self.min_clearance = np.inf
        self.collisions = 0
        self._touching: np.ndarray | None = None
        self.last_positions = np.full((len(radii), 3), np.nan)
        self._pairs = np.triu_indices(len(radii), 1)  # every frame's pairs: built once

    def __call__(self, gs: GroundStation, obs: Observations, command: SwarmCommand) -> None:
        self.see(obs.mocap)

    def see(self, frames: Iterable[MocapFrame]) -> None:
        """Take motion-capture frames, in the order they were captured."""
        for frame in frames:
            self.last_positions[frame.valid] = frame.positions[frame.valid]
            if len(self.radii) < 2:
                continue
            i, j = self._pairs
            gaps = np.linalg.norm(frame.positions[i] - frame.positions[j], axis=1)
            clearance = gaps - self.radii[i] - self.radii[j]
            seen = frame.valid[i] & frame.valid[j]
            if not seen.any():
                continue
            self.min_clearance = min(self.min_clearance, float(clearance[seen].min()))
            touching = (clearance < 0.0) & seen
            if self._touching is not None:
                self.collisions += int(np.count_nonzero(touching & ~self._touching))
            self._touching = touching


def fly(backend: Backend, gs: GroundStation, *, sinks: Iterable[FlightSink] = (),
        truth: GroundTruth | None = None, settle_s: float = 0.0,
        progress: Callable[[float], None] | None = None,
        close: bool = True) -> FlightResult:
    """Fly `gs`'s mission on `backend` until it finishes or its time limit (plus
    mission.abort_landing_margin_s) passes. `settle_s`: backend time run after the mission
    (cut drones come to rest) before the truth is read; without a truth, once every motor is
    off, its frames are where the drones came to rest (on the pad or not). Closes the backend
    at the end (landing whoever is still airborne) unless `close` is False. Never raises for
    what happens in flight: an exception in the loop is the outcome "error", with the drones
    still in the backend's hands."""
    wall_start = time.perf_counter()
    mission = gs.config.mission
    dt = 1.0 / mission.control_rate_hz
    t_start = backend.now()
    t = t_start
    deadline = t_start + mission.time_limit_s + mission.abort_landing_margin_s
    watch = MocapWatch(gs.radii)
    sinks = [watch, *sinks]
    ticks = overruns = 0
    stop_reason = exception = None
    try:
        try:
            while not gs.finished and t < deadline:
                t += dt
                late = backend.now() - t
                if late > dt:  # the loop fell behind: skip the ticks it missed, don't burst
                    skipped = int(late // dt)
                    t += skipped * dt
                    overruns += skipped
                try:
                    obs = backend.advance(t)
                except BackendStop as stop:
                    stop_reason = stop.reason
                    break
                command = gs.tick(obs)
                backend.send(command)
                ticks += 1
                for sink in sinks:
                    sink(gs, obs, command)
                if progress is not None:
                    progress(min((t - t_start) / mission.time_limit_s, 1.0))
        except Exception as err:  # noqa: BLE001 - recorded: the drones are still in the world
            frame = traceback.extract_tb(err.__traceback__)[-1]
            exception = (f"{type(err).__name__}: {err} (at {Path(frame.filename).name}:"
                         f"{frame.lineno})")
        if settle_s > 0 and (truth is not None or gs.cut.all()):
            # Only once every motor is off: the loop no longer sends setpoints. Without a truth
            # the frames of the settle are where the cut drones came to rest.
            try:
                settled = backend.advance(backend.now() + settle_s)
            except BackendStop:
                pass  # a safety stop after the landing: the drones are down, the frames lost
            else:
                watch.see(settled.mocap)
        t_end = backend.now()
        snapshot = truth.truth() if truth is not None else None
    finally:
        if close:
            backend.close()
    if snapshot is not None:
        landed = snapshot.landed_on_pad
        crashed = snapshot.crashed
        min_separation, collisions = snapshot.min_separation_m, snapshot.collisions
    else:
        landed = _resting_on_the_pad(gs, watch.last_positions, stop_reason is not None)
        crashed = None
        min_separation = watch.min_clearance if np.isfinite(watch.min_clearance) else 1e9
        collisions = watch.collisions
    outcome = decide_outcome(gs, landed, crashed, stop_reason, exception)
    return FlightResult(outcome, gs, t_start, t_end, ticks, overruns, landed, snapshot,
                        min_separation, collisions, stop_reason, exception,
                        time.perf_counter() - wall_start)


def _resting_on_the_pad(gs: GroundStation, positions: np.ndarray, stopped: bool) -> np.ndarray:
    """(N,) bool: motors off (cut by the ground station, or by a backend's safety stop) with
    the last valid pose within mission.on_pad_height_tolerance_m of the pad's height. The pad
    is not tracked, so where on it is unknown; a drone on the floor is not landed, as in the
    simulator's truth."""
    z = positions[:, 2]
    tolerance = gs.config.mission.on_pad_height_tolerance_m
    on_pad = np.isfinite(z) & (np.abs(z - gs.config.pad.height_m) < tolerance)
    return on_pad & (gs.cut | stopped)
