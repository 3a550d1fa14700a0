"""One trial: a scenario, a method and a seed, flown in the simulator with vision in the loop.

`run_trial` returns the trial record of DESIGN.md section 5 (the `trial.json` contract) and,
when asked, the recorded trajectories for plots and the MCAP flight log.
"""

from __future__ import annotations

import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from swarmhive.config import Scenario
from swarmhive.geometry import rot_z
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.phases import Phase
from swarmhive.sim.backend import SimBackend
from swarmhive.sim.world import DroneStatus

SETTLE_S = 1.0  # simulated time after the mission ends, for cut drones to come to rest


@dataclass
class TrialRecording:
    """Trajectories sampled at the control rate, for plots."""

    t: list[float] = field(default_factory=list)
    positions: list[np.ndarray] = field(default_factory=list)  # (N,3) each
    platform: list[np.ndarray] = field(default_factory=list)  # (3,) pad centre each
    platform_yaw: list[float] = field(default_factory=list)

    def arrays(self):
        return (np.array(self.t), np.array(self.positions), np.array(self.platform),
                np.array(self.platform_yaw))


def start_positions(scenario: Scenario, rng: np.random.Generator):
    """Where the swarm rests at t=0: on the floor, behind the robot, in a line across it.

    The leader sits in the middle of the line; the distance behind the robot is drawn per trial
    (the paper: up to 4 m), with a lateral jitter of the whole line.
    """
    start = scenario.start
    n = len(scenario.drones)
    lo, hi = start.distance_behind_m
    distance = rng.uniform(lo, hi)
    lateral = rng.uniform(-start.lateral_jitter_m, start.lateral_jitter_m)
    # Followers alternate left (+y) and right (-y) of the leader, in scenario order.
    offsets = np.zeros(n)
    k = 0
    for i in range(n):
        if i == scenario.leader_index:
            continue
        rank = k // 2 + 1
        offsets[i] = rank * start.spacing_m * (1 if k % 2 == 0 else -1)
        k += 1
    positions = np.column_stack([np.full(n, -distance), lateral + offsets, np.zeros(n)])
    return positions, np.zeros(n)


def _outcome(gs: GroundStation, status: np.ndarray, finished: bool) -> str:
    if np.any(status == DroneStatus.CRASHED):
        return "crashed"
    if gs.phase == Phase.LANDED and np.all(status == DroneStatus.LANDED_PAD):
        return "landed"
    if gs.phase == Phase.DONE or gs.phase == Phase.ABORT:
        return "aborted"
    retired = gs.health.retired
    if gs.phase == Phase.LANDED and retired.any() and np.all(
            status[~retired] == DroneStatus.LANDED_PAD):
        return "aborted"  # the drones that could be flown landed; the others landed blind
    if gs.phase == Phase.LANDED:
        return "crashed"  # motors cut over the pad but not every drone came to rest on it
    return "timeout"


def run_trial(scenario: Scenario, method: str, seed: int, *, flight_log=None,
              recording: TrialRecording | None = None, progress=None) -> dict:
    """Fly one trial. `flight_log` (logs.FlightLog) and `recording` are filled when given;
    `progress(fraction)` is called as the mission advances."""
    wall_start = time.perf_counter()
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])
    positions0, yaws0 = start_positions(scenario, rng)
    frame_sink = flight_log.log_camera_frame if flight_log is not None else None
    backend = SimBackend(scenario, seed, positions0, yaws0, frame_sink=frame_sink)
    gs = GroundStation(scenario, method)
    mission = scenario.mission
    dt = 1.0 / mission.control_rate_hz
    hard_stop = mission.time_limit_s + 40.0  # room for an abort's safe landing
    t = 0.0
    phases_logged = 0
    exception = None
    try:
        while not gs.finished and t < hard_stop:
            t += dt
            obs = backend.advance(t)
            command = gs.tick(obs)
            backend.send(command)
            if recording is not None:
                platform = backend.world.platform_state()
                recording.t.append(t)
                recording.positions.append(backend.world.positions.copy())
                recording.platform.append(platform.position.copy())
                recording.platform_yaw.append(platform.yaw)
            if flight_log is not None:
                _log_tick(flight_log, backend, gs, obs, command, phases_logged)
                phases_logged = len(gs.log.phases)
            if progress is not None:
                progress(min(t / mission.time_limit_s, 1.0))
    except Exception as err:  # noqa: BLE001 - recorded: the drones are still in the world
        frame = traceback.extract_tb(err.__traceback__)[-1]
        exception = (f"{type(err).__name__}: {err} (at {Path(frame.filename).name}:"
                     f"{frame.lineno})")
    finished = exception is None and gs.finished
    backend.advance(backend.now() + SETTLE_S)
    world = backend.world
    # Counted before close(), which cuts every motor: a drone still in the air here is one the
    # mission left flying (landed, cut and resting drones are not FLYING).
    left_flying = int(np.sum(np.asarray(world.status) == DroneStatus.FLYING))
    backend.close()
    record = _trial_record(scenario, method, seed, gs, world, finished)
    record["drones_left_flying"] = left_flying
    record["exception"] = exception
    if exception is not None:
        record["outcome"] = "error"
        record["error"] = exception
    record["sim_time_s"] = float(world.t)
    record["wall_time_s"] = time.perf_counter() - wall_start
    record["frames_rendered"] = backend.frames_rendered
    record["frames_detected"] = backend.frames_detected
    return record


def _trial_record(scenario, method, seed, gs, world, finished) -> dict:
    status = np.asarray(world.status)
    drones = []
    for i, spec in enumerate(scenario.drones):
        slot = gs.formation.slots[i]
        landed = bool(status[i] == DroneStatus.LANDED_PAD)
        touchdown = world.touchdown_xy[i]
        has_touchdown = landed and np.all(np.isfinite(touchdown))
        drones.append({
            "name": spec.name,
            "role": spec.role,
            "landed": landed,
            "slot_xy": [float(slot[0]), float(slot[1])],
            "touchdown_xy": [float(touchdown[0]), float(touchdown[1])] if has_touchdown else None,
            "landing_error_m": float(np.linalg.norm(touchdown - slot)) if has_touchdown else None,
        })
    landing_times = [world.touchdown_time[i] for i in range(len(drones)) if drones[i]["landed"]]
    outcome = _outcome(gs, status, finished)
    return {
        "scenario": scenario.name,
        "method": method,
        "seed": int(seed),
        "platform_speed_mps": float(scenario.robot.path.speed_mps),
        "outcome": outcome,
        "drones": drones,
        "min_separation_m": float(world.min_separation_m),
        "collisions": len(world.collisions),
        "time_to_land_s": float(max(landing_times)) if outcome == "landed" else None,
        "phases": [{"t": round(p.t, 3), "phase": p.phase.value, "reason": p.reason}
                   for p in gs.log.phases],
        "retries": gs.log.retries,
        "rejected_detections": gs.log.rejected_detections,
        "measurements": len(gs.log.measurements),
        "retired": [{"drone": scenario.drones[i].name, "t": round(r.t, 3), "reason": r.reason}
                    for i, r in sorted(gs.health.retirements.items())],
        "mocap_rejected": gs.health.mocap_rejected,
        "platform_rejected": gs.platform_gate.rejected,
    }


def _log_tick(flight_log, backend, gs, obs, command, phases_logged) -> None:
    t = obs.t
    world = backend.world
    # What the ground station was built from and what it received and sent: enough for
    # `swarmhive replay` to rerun it tick by tick (logs.replay).
    flight_log.log_ground_station_io(obs, command, gs.scenario, gs.method_name)
    flight_log.log_drone_poses(t, world.positions, world.quaternions)
    platform = world.platform_state()
    flight_log.log_platform_pose(t, platform.position, platform.yaw)
    if gs.goals is not None:
        flight_log.log_goals(t, gs.goals)
    for change in gs.log.phases[phases_logged:]:
        flight_log.log_phase(change.t, change.phase.value, change.reason)
    for det, measurement in zip(obs.detections, _measurements_for(gs, obs), strict=False):
        flight_log.log_detection(det.t_arrival, det.t_capture, det.tag_id, det.position_m,
                                 det.rotation, det.predicted, measurement.position,
                                 measurement.yaw)
    if gs.last_estimate is not None:
        e = gs.last_estimate
        flight_log.log_estimate(t, e.position, e.velocity, e.yaw)


def _measurements_for(gs, obs):
    """The platform measurements made from this tick's detections (same order, accepted ones)."""
    k = len(obs.detections)
    return gs.log.measurements[-k:] if k else []


def slot_world_positions(slots: np.ndarray, platform_position: np.ndarray, yaw: float):
    """Slots (N,2) on the pad -> world (N,3)."""
    xyz = np.column_stack([slots, np.zeros(len(slots))])
    return xyz @ rot_z(yaw).T + platform_position
