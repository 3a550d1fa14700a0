"""`swarmhive fly --backend cflib`: the ground station flying real (or SITL) Crazyflies.

`fly_hardware(...)` is what the CLI calls; it builds the backend from the swarm file, the
motion-capture spec and the camera address, then `run_hardware_trial` runs the same
`GroundStation` loop as the simulator's trial and writes `trial.json` (DESIGN.md section 5).
On hardware the platform is not tracked, so `touchdown_xy` and `landing_error_m` are null;
`landed` is "on the floor or pad with motors off", from motion capture.

Bad input (swarm file, mocap spec, unreachable drones or camera) raises
`HardwareInputError`, a `config.ScenarioError`, so the CLI prints one line and exits 2.
"""

from __future__ import annotations

import json
import logging
import os
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from swarmhive.config import Scenario, ScenarioError
from swarmhive.hardware.camera_node import CameraError, DetectionReceiver
from swarmhive.hardware.cflib_backend import CflibBackend, SafetyStop
from swarmhive.hardware.dry_run import dry_run
from swarmhive.hardware.link import LinkError
from swarmhive.hardware.mocap import MocapError, MotionCaptureSource
from swarmhive.hardware.swarm_file import SwarmFile, SwarmFileError, load_swarm_file
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.interface import Observations, SwarmCommand
from swarmhive.mission.phases import Phase

# Called after every tick with what the ground station received and sent (the flight log).
TickSink = Callable[[GroundStation, Observations, SwarmCommand], None]


class HardwareInputError(ScenarioError):
    """The lab setup is wrong or unreachable (one line): exit code 2."""


def fly_hardware(scenario: Scenario, method: str, out: Path, crazyflies: Path | None,
                 mocap: str | None, camera: str | None, dry_run_only: bool,
                 quiet: bool = False, tick_sink: TickSink | None = None) -> dict:
    """Connect, prepare and fly one mission on the swarm in `crazyflies` (or only check it).
    `tick_sink`: see run_hardware_trial."""
    if crazyflies is None:
        raise HardwareInputError("--crazyflies: the cflib backend needs a swarm file")
    if mocap is None:
        raise HardwareInputError("--mocap: the cflib backend needs TYPE:HOST motion capture")
    logging.getLogger("cflib").setLevel(logging.ERROR)  # link errors are reported by us, once
    poses = receiver = None
    try:
        swarm = _match_scenario(load_swarm_file(crazyflies), scenario)
        poses = MotionCaptureSource.from_spec(mocap, [d.rigid_body for d in swarm.drones])
        receiver = DetectionReceiver(camera) if camera else None
        backend = CflibBackend(swarm, poses, receiver)
    except (SwarmFileError, MocapError, LinkError, CameraError) as err:
        for source in (poses, receiver):
            if source is not None:
                source.close()  # the mocap thread must end before the interpreter does
        raise HardwareInputError(str(err)) from None
    out.mkdir(parents=True, exist_ok=True)
    if dry_run_only:
        try:
            report = dry_run(backend)
        finally:
            backend.close()
        if not quiet:
            print(report.text())
        (out / "dry_run.txt").write_text(report.text() + "\n")
        if not report.ok:
            raise HardwareInputError("dry run failed: " + "; ".join(
                c.line() for c in report.checks if not c.ok))
        return {"dry_run": [c.line() for c in report.checks]}
    try:
        backend.prepare()
    except LinkError as err:
        backend.close()
        raise HardwareInputError(str(err)) from None
    return run_hardware_trial(backend, scenario, method, out, tick_sink=tick_sink)


def _match_scenario(swarm: SwarmFile, scenario: Scenario) -> SwarmFile:
    """The swarm file's drones in the scenario's order; each must be the scenario's drone of
    that name, with the same role and vehicle."""
    by_name = {d.name: d for d in swarm.drones}
    expected = {d.name for d in scenario.drones}
    if set(by_name) != expected:
        raise SwarmFileError(f"swarm file drones {sorted(by_name)} are not the scenario's "
                             f"{sorted(expected)}")
    for spec in scenario.drones:
        entry = by_name[spec.name]
        if (entry.role, entry.vehicle) != (spec.role, spec.vehicle):
            raise SwarmFileError(f"robots.{spec.name}: role/vehicle {entry.role}/{entry.vehicle} "
                                 f"differ from the scenario's {spec.role}/{spec.vehicle}")
    return replace(swarm, drones=[by_name[spec.name] for spec in scenario.drones])


def run_hardware_trial(backend: CflibBackend, scenario: Scenario, method: str,
                       out: Path | None = None, seed: int = 0,
                       tick_sink: TickSink | None = None) -> dict:
    """The ground-station loop on a prepared backend; writes `out/trial.json` when given.
    `tick_sink(gs, obs, command)` is called after every tick: the flight log
    (logs.recorder.GroundStationRecorder; hardware may not import logs, so it is passed in).

    Always closes the backend (landing whoever is still airborne)."""
    wall_start = time.perf_counter()
    gs = GroundStation(scenario, method)
    mission = scenario.mission
    dt = 1.0 / mission.control_rate_hz
    t_start = backend.now()
    t = t_start
    deadline = t_start + mission.time_limit_s + 40.0  # room for an abort's landing
    radii = gs.radii
    initial = np.array([link.entry.initial_position for link in backend.links])
    min_clearance, touching = _clearances(initial, radii)
    collisions = 0
    safety_reason = None
    last_positions = None
    try:
        while not gs.finished and t < deadline:
            t += dt
            try:
                obs = backend.advance(t)
            except SafetyStop as stop:
                safety_reason = stop.reason
                break
            command = gs.tick(obs)
            backend.send(command)
            if tick_sink is not None:
                tick_sink(gs, obs, command)
            for frame in obs.mocap:
                last_positions = frame.positions
                clearance, now_touching = _clearances(frame.positions, radii)
                min_clearance = min(min_clearance, clearance)
                collisions += int(np.count_nonzero(now_touching & ~touching))  # new contacts
                touching = now_touching
    finally:
        backend.close()
    modes_off = np.array([link.motors_off for link in backend.links])
    on_surface = (np.zeros(len(backend.links), bool) if last_positions is None else
                  last_positions[:, 2] < scenario.pad.height_m + 0.1)
    record = _record(scenario, method, seed, gs, safety_reason, on_surface & modes_off)
    record.update(min_separation_m=float(min_clearance), collisions=collisions,
                  sim_time_s=float(t - t_start), wall_time_s=time.perf_counter() - wall_start,
                  safety_events=[{"t": round(ts, 3), "reason": r}
                                 for ts, r in backend.safety.events])
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        partial = out / ".trial.json.partial"
        partial.write_text(json.dumps(record, indent=1, allow_nan=False))
        os.replace(partial, out / "trial.json")
    return record


def _clearances(positions: np.ndarray, radii: np.ndarray) -> tuple[float, np.ndarray]:
    """Smallest surface-to-surface distance between drones (m, bodies as spheres of `radii`)
    and which pairs (upper triangle, flattened) touch."""
    n = len(positions)
    if n < 2:
        return 1e9, np.zeros(0, dtype=bool)
    i, j = np.triu_indices(n, 1)
    clearance = np.linalg.norm(positions[i] - positions[j], axis=1) - radii[i] - radii[j]
    return float(clearance.min()), clearance < 0.0


def _record(scenario, method, seed, gs: GroundStation, safety_reason, landed) -> dict:
    if safety_reason is not None:
        outcome = "aborted"
    elif gs.phase == Phase.LANDED and np.all(landed):
        outcome = "landed"
    elif gs.phase in (Phase.DONE, Phase.ABORT):
        outcome = "aborted"
    else:
        outcome = "timeout"
    drones = [{"name": spec.name, "role": spec.role, "landed": bool(landed[i]),
               "slot_xy": [float(v) for v in gs.formation.slots[i][:2]],
               "touchdown_xy": None, "landing_error_m": None}  # the pad is not tracked
              for i, spec in enumerate(scenario.drones)]
    record = {"scenario": scenario.name, "method": method, "seed": int(seed),
              "platform_speed_mps": float(scenario.robot.path.speed_mps), "outcome": outcome,
              "drones": drones, "time_to_land_s": None,
              "backend": "cflib",
              "phases": [{"t": round(p.t, 3), "phase": p.phase.value, "reason": p.reason}
                         for p in gs.log.phases]}
    if safety_reason is not None:
        record["safety_stop"] = safety_reason
    if np.all(gs.cut) and outcome == "landed":
        record["time_to_land_s"] = float(max(gs.log.cut_times.values()) - gs.t_start)
    return record

