"""One trial: a scenario, a method and a seed, flown in the simulator with vision in the loop.

`run_trial` returns the trial record (the `trial.json` contract, swarmhive/schemas) and, when
asked, the recorded trajectories for plots and the MCAP flight log. The flight itself is the
one flight loop (mission.runner.fly), scored with the simulator's truth. A randomized
scenario's world (config.randomize) is drawn here, from the trial's own seed, so the draw is
the same whichever process or executor flies the trial.
"""

from __future__ import annotations

from collections.abc import Sequence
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
    """Where the swarm rests at t=0 and its yaws: on the floor, in a line across the direction
    to the robot, at the start's bearing from the robot's heading (behind it by default).

    The leader sits in the middle of the line; the distance from the robot is drawn per trial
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
    behind = np.column_stack([np.full(n, -distance), lateral + offsets, np.zeros(n)])
    # The line laid out behind the robot, turned about it to the start's bearing from the
    # robot's heading.
    positions = behind @ rot_z(scenario.robot.heading_rad + start.bearing_rad - np.pi).T
    # The drones face the way the robot drives at t=0 (the paper: both along +x). The tag faces
    # backward from the pad's rear edge, so it is seen only from behind the robot: beside or
    # ahead of it, the swarm sees it once the robot has driven past.
    return positions, np.full(n, scenario.robot.heading_rad)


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
              recording: TrialRecording | None = None, progress=None,
              extra_sinks: Sequence[FlightSink] = ()) -> dict:
    """Fly one trial. `flight_log` (logs.FlightLog) and `recording` are filled when given;
    `progress(fraction)` is called as the mission advances; `extra_sinks` see every tick
    after the log (e.g. logs.live.RealTimePacer)."""
    scenario, drawn = scenario.drawn(seed)  # a randomized scenario's world, from the seed
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])
    positions0, yaws0 = start_positions(scenario, rng)
    frame_sink = flight_log.log_camera_frame if flight_log is not None else None
    track_sink = flight_log.log_camera_track if flight_log is not None else None
    backend = SimBackend(scenario, seed, positions0, yaws0, frame_sink=frame_sink,
                         track_sink=track_sink)
    gs = GroundStation(scenario.ground_station, method)
    sinks: list[FlightSink] = []
    if recording is not None:
        sinks.append(_Recorder(recording, backend))
    if flight_log is not None:
        sinks.append(GroundStationRecorder(flight_log, scenario, method,
                                           world_poses=lambda: _world_poses(backend.world)))
    sinks.extend(extra_sinks)
    result = fly(backend, gs, sinks=sinks, truth=backend, settle_s=SETTLE_S, progress=progress)
    record = result.record(scenario.name, method, seed, scenario.robot.path.speed_mps)
    record["frames_rendered"] = backend.frames_rendered
    record["frames_detected"] = backend.frames_detected
    record.update(_drawn_fields(scenario, drawn))
    return record


def drawn_record_fields(scenario: Scenario, seed: int) -> dict:
    """The `classes` (and, drawn, `drawn`) fields of the trial of `seed` on `scenario`, as
    run_trial writes them: for the record of a trial that raised, so it can be re-flown."""
    concrete, drawn = scenario.drawn(seed)
    return _drawn_fields(concrete, drawn)


def _drawn_fields(concrete: Scenario, drawn: dict) -> dict:
    fields: dict = {"classes": trial_classes(concrete)}
    if drawn:
        fields["drawn"] = drawn
    return fields


# Path kinds by class, for tables grouped by the kind of motion the swarm lands on.
_PATH_CLASSES = {"stationary": "stationary", "line": "line", "arc": "curve", "circle": "curve",
                 "s_curve": "curve", "stop_and_go": "stop_and_go", "waypoints": "waypoints"}


def trial_classes(scenario: Scenario) -> dict:
    """The classes of a concrete scenario's trial: its path kind, the path's class (a robot at
    0 m/s is stationary, whatever its path), whether the robot stops for good, and where the
    swarm starts: behind the robot (bearing within 45 degrees of its tail), ahead of it (within
    45 degrees of its nose) or beside it."""
    path, start = scenario.robot.path, scenario.start
    path_class = "stationary" if path.speed_mps == 0 else _PATH_CLASSES[path.kind]
    bearing = abs(float(np.angle(np.exp(1j * start.bearing_rad))))  # |wrapped|, 0 to pi
    where = "ahead" if bearing <= np.pi / 4 else "behind" if bearing >= 3 * np.pi / 4 else "beside"
    return {"path_kind": path.kind, "path": path_class, "start": where,
            "stops_for_good": scenario.faults.robot_brake_at_s is not None}


def _world_poses(world):
    platform = world.platform_state()
    return world.positions, world.quaternions, platform.position, platform.yaw


def slot_world_positions(slots: np.ndarray, platform_position: np.ndarray, yaw: float):
    """Slots (N,2) on the pad -> world (N,3)."""
    xyz = np.column_stack([slots, np.zeros(len(slots))])
    return xyz @ rot_z(yaw).T + platform_position
