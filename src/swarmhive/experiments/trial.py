"""One trial: a scenario, a method and a seed, flown in the simulator with vision in the loop.

`run_trial` returns the trial record (the `trial.json` contract, swarmhive/schemas) and, when
asked, the recorded trajectories for plots and the MCAP flight log. The flight itself is the
one flight loop (mission.runner.fly), scored with the simulator's truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from swarmhive.config import Scenario
from swarmhive.geometry import rot_z
from swarmhive.logs.recorder import GroundStationRecorder
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.interface import Observations, SwarmCommand
from swarmhive.mission.runner import FlightSink, fly
from swarmhive.sim.backend import SimBackend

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


class _Recorder:
    """A flight-loop sink filling a TrialRecording from the simulated world (the truth)."""

    def __init__(self, recording: TrialRecording, backend: SimBackend):
        self.recording, self.backend = recording, backend

    def __call__(self, gs: GroundStation, obs: Observations, command: SwarmCommand) -> None:
        world = self.backend.world
        platform = world.platform_state()
        self.recording.t.append(obs.t)
        self.recording.positions.append(world.positions.copy())
        self.recording.platform.append(platform.position.copy())
        self.recording.platform_yaw.append(platform.yaw)


def run_trial(scenario: Scenario, method: str, seed: int, *, flight_log=None,
              recording: TrialRecording | None = None, progress=None) -> dict:
    """Fly one trial. `flight_log` (logs.FlightLog) and `recording` are filled when given;
    `progress(fraction)` is called as the mission advances."""
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])
    positions0, yaws0 = start_positions(scenario, rng)
    frame_sink = flight_log.log_camera_frame if flight_log is not None else None
    backend = SimBackend(scenario, seed, positions0, yaws0, frame_sink=frame_sink)
    gs = GroundStation(scenario.ground_station, method)
    sinks: list[FlightSink] = []
    if recording is not None:
        sinks.append(_Recorder(recording, backend))
    if flight_log is not None:
        sinks.append(GroundStationRecorder(flight_log, scenario, method,
                                           world_poses=lambda: _world_poses(backend.world)))
    result = fly(backend, gs, sinks=sinks, truth=backend, settle_s=SETTLE_S, progress=progress)
    record = result.record(scenario.name, method, seed, scenario.robot.path.speed_mps)
    record["frames_rendered"] = backend.frames_rendered
    record["frames_detected"] = backend.frames_detected
    return record


def _world_poses(world):
    platform = world.platform_state()
    return world.positions, world.quaternions, platform.position, platform.yaw


def slot_world_positions(slots: np.ndarray, platform_position: np.ndarray, yaw: float):
    """Slots (N,2) on the pad -> world (N,3)."""
    xyz = np.column_stack([slots, np.zeros(len(slots))])
    return xyz @ rot_z(yaw).T + platform_position
