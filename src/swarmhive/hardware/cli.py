"""`swarmhive fly --backend cflib`: the ground station flying real (or SITL) Crazyflies.

`fly_hardware(...)` is what the CLI calls; it builds the backend from the swarm file, the
motion-capture spec and the camera address, then `run_hardware_trial` runs the same
flight loop as the simulator's trial (mission.runner) and writes `trial.json`.
Unless the swarm file declares the platform's rigid body (`platform:`), the platform is not
tracked, so `touchdown_xy` and `landing_error_m` are null and `landed` is "on the floor or pad
with motors off", from motion capture; with it, a `PlatformScorer` scores the trial as in
simulation (hardware.platform_scoring). Unless `quiet`, a
live status line runs while the swarm flies and a summary is printed at the end
(hardware.status).

Several trials on the same links (no reconnect, no power cycle):

    backend.prepare(); run_hardware_trial(backend, ..., keep_open=True)
    backend.fly_to_start(); backend.prepare(); run_hardware_trial(backend, ...)

Bad input (swarm file, mocap spec, unreachable drones or camera) raises
`HardwareInputError`, a `config.ScenarioError`, so the CLI prints one line and exits 2.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable
from dataclasses import replace
from pathlib import Path

import numpy as np

from swarmhive.atomic_files import write_json_atomic
from swarmhive.config import Scenario, ScenarioError
from swarmhive.hardware.camera_node import CameraError, DetectionReceiver
from swarmhive.hardware.cflib_backend import CflibBackend
from swarmhive.hardware.dry_run import dry_run
from swarmhive.hardware.link import LinkError, default_toc_cache
from swarmhive.hardware.mocap import MocapError, MotionCaptureSource, PoseSource
from swarmhive.hardware.mocap_zmq import ZmqPoseSource
from swarmhive.hardware.platform_scoring import SETTLE_S, PlatformScorer
from swarmhive.hardware.status import FlightStatusLine, print_summary
from swarmhive.hardware.swarm_file import SwarmFile, SwarmFileError, load_swarm_file
from swarmhive.hardware.telemetry import HardwareSink, HardwareTap
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.runner import FlightSink, fly


class HardwareInputError(ScenarioError):
    """The lab setup is wrong or unreachable (one line): exit code 2."""


def fly_hardware(scenario: Scenario, method: str, out: Path, crazyflies: Path | None,
                 mocap: str | None, camera: str | None, dry_run_only: bool,
                 quiet: bool = False, tick_sink: FlightSink | None = None,
                 hardware_sink: HardwareSink | None = None) -> dict:
    """Connect, prepare and fly one mission on the swarm in `crazyflies` (or only check it).
    `tick_sink`, `hardware_sink`: see run_hardware_trial."""
    if crazyflies is None:
        raise HardwareInputError("--crazyflies: the cflib backend needs a swarm file")
    if mocap is None:
        raise HardwareInputError("--mocap: the cflib backend needs TYPE:HOST motion capture")
    backend, scorer = connect_lab(scenario, crazyflies, mocap, camera, method=method)
    out.mkdir(parents=True, exist_ok=True)
    if dry_run_only:
        try:
            report = dry_run(backend, scorer=scorer)
        finally:
            backend.close()
            if scorer is not None:
                scorer.close()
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
        if scorer is not None:
            scorer.close()
        raise HardwareInputError(str(err)) from None
    status = None if quiet else FlightStatusLine(backend.batteries)
    try:
        record = run_hardware_trial(backend, scenario, method, out, tick_sink=tick_sink,
                                    sinks=[] if status is None else [status], scorer=scorer,
                                    hardware_sink=hardware_sink)
    finally:
        if status is not None:
            status.stop()
        if scorer is not None:
            scorer.close()
    if not quiet:
        print_summary(record)
    return record


def connect_lab(scenario: Scenario, crazyflies: Path, mocap: str, camera: str | None, *,
                method: str | None = None) -> tuple[CflibBackend, PlatformScorer | None]:
    """Open the swarm file's links, the motion capture and the camera (HardwareInputError, one
    line, for what is wrong or unreachable). With the swarm file's `platform:`, also the
    scorer, on a motion-capture stream of its own: the backend's holds the drones only. With
    `method`, its search must fit the swarm file's geofence (`search_inside_fence`)."""
    logging.getLogger("cflib").setLevel(logging.ERROR)  # link errors are reported by us, once
    poses = receiver = scoring = None
    try:
        swarm = _match_scenario(load_swarm_file(crazyflies), scenario)
        if method is not None:
            search_inside_fence(swarm, scenario, method)
        bodies = [d.rigid_body for d in swarm.drones]
        poses = pose_source_from_spec(mocap, bodies)
        if swarm.platform is not None:
            scoring = pose_source_from_spec(mocap, [*bodies, swarm.platform.rigid_body])
        receiver = DetectionReceiver(camera) if camera else None
        backend = CflibBackend(swarm, poses, receiver, rw_cache=default_toc_cache())
    except (SwarmFileError, MocapError, LinkError, CameraError) as err:
        for source in (poses, scoring, receiver):
            if source is not None:
                source.close()  # the mocap thread must end before the interpreter does
        raise HardwareInputError(str(err)) from None
    if scoring is None or swarm.platform is None:
        return backend, None
    if hasattr(scoring, "bind_clock"):
        scoring.bind_clock(backend.now)
    gs_config = scenario.ground_station
    return backend, PlatformScorer(scoring, swarm.platform, len(swarm.drones), gs_config.pad,
                                   gs_config.mission.on_pad_height_tolerance_m,
                                   backend.starts[:, 2])


def pose_source_from_spec(spec: str, body_names: list[str]) -> PoseSource:
    """`--mocap`: 'zmq:tcp://HOST:PORT' (a motion-capture bridge, or `swarmhive sitl`) or a
    motioncapture library system, TYPE:HOST."""
    if spec.startswith("zmq:"):
        return ZmqPoseSource(spec.removeprefix("zmq:"), body_names)
    return MotionCaptureSource.from_spec(spec, body_names)


def search_inside_fence(swarm: SwarmFile, scenario: Scenario, method: str) -> None:
    """Refuse (SwarmFileError, one line naming the setting) a spiral search that would fly out
    of the swarm file's geofence: every goal of it lies within mission.search_radius_m of the
    mean of the drones' initial positions, at mission.search_spiral_height_m above the
    highest. The fence would clip such goals, or land the swarm (breach_action "land")."""
    spec = scenario.methods.get(method)
    if spec is None or spec.search_pattern != "spiral":
        return
    mission, fence = scenario.mission, swarm.safety
    starts = np.array([d.initial_position for d in swarm.drones], dtype=float)
    centre = starts[:, :2].mean(axis=0)
    room = float(min(np.min(centre - np.asarray(fence.fence_min_m[:2])),
                     np.min(np.asarray(fence.fence_max_m[:2]) - centre)))
    if mission.search_radius_m > room:
        raise SwarmFileError(
            f"mission.search_radius_m: {mission.search_radius_m:g} m around the take-off centre "
            f"({centre[0]:.2f}, {centre[1]:.2f}) reaches out of the geofence, which leaves "
            f"{max(room, 0.0):.2f} m (a smaller radius, or take off nearer the middle)")
    top = float(starts[:, 2].max()) + mission.search_spiral_height_m
    if top > fence.fence_max_m[2]:
        raise SwarmFileError(f"mission.search_spiral_height_m: the search flies at {top:.2f} m, "
                             f"above the geofence's top ({fence.fence_max_m[2]:g} m)")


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
                       tick_sink: FlightSink | None = None, *,
                       sinks: Iterable[FlightSink] = (), keep_open: bool = False,
                       scorer: PlatformScorer | None = None,
                       hardware_sink: HardwareSink | None = None) -> dict:
    """The one flight loop (mission.runner.fly) on a prepared backend; writes `out/trial.json`
    when given. `tick_sink(gs, obs, command)` is called after every tick: the flight log
    (logs.recorder.FlightLogFile; hardware may not import logs, so it is passed in); `sinks`
    too (the status line). `hardware_sink` gets what only a lab flight has after each tick
    (hardware.telemetry.HardwareTap: battery, onboard estimate, links, safety events, the
    camera's images and clock) and once more after the landing. trial.json's
    `camera_clock` is the camera node's clock offset as last measured (null without one).

    Closes the backend at the end (landing whoever is still airborne), or with `keep_open`
    only ends the flight (the same landing, motors stopped, links open for the next trial).
    Without a `scorer` the platform is not tracked: landing errors are null, and separations
    come from the ground station's motion capture. With one (hardware.platform_scoring) the
    trial is scored as in simulation, in the platform frame."""
    gs = GroundStation(scenario.ground_station, method)
    tap = None if hardware_sink is None else HardwareTap(backend, hardware_sink)
    all_sinks: list[FlightSink] = [*([] if tick_sink is None else [tick_sink]),
                                   *([] if tap is None else [tap]), *sinks]
    if scorer is not None:
        scorer.begin()
        all_sinks.append(scorer)
    # Unscored, "landed" is judged from motion capture: where the drones came to rest, not
    # where they were when their motors were cut (touchdown_height_m above the pad, and a
    # drone cut over the pad's edge falls off it). The scorer settles itself.
    result = fly(backend, gs, sinks=all_sinks, truth=scorer, close=not keep_open,
                 settle_s=SETTLE_S if scorer is None else 0.0)
    if keep_open:
        backend.end_flight()
    if tap is not None:
        tap.flush(telemetry_due=False)
    clock = None if backend.detections is None else backend.detections.clock_offset
    result.extra.update(backend="cflib", safety_events=[
        {"t": round(ts, 3), "reason": r} for ts, r in backend.safety.events],
        camera_clock=None if clock is None else clock.document(),
        **backend.flight_stats())
    record = result.record(scenario.name, method, seed, scenario.robot.path.speed_mps)
    if scorer is not None:
        record.update(scorer.record_fields(record))
    if out is not None:
        write_json_atomic(out / "trial.json", record)
    return record
