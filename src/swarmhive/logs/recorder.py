"""The flight log of any backend: what the ground station saw and did, and the world if known.

`GroundStationRecorder(flight_log, scenario, method)` is a flight-loop sink
(mission.runner.fly): after every tick it writes the topics `swarmhive replay` needs (mission
config, observations, setpoints, phase changes) and, for Foxglove, the drones' poses (/tf), the
APF goals, each tag detection with the platform pose the ground station derived from it (or its
rejection), and the platform estimate. With `world_poses` (a simulator's truth) the drones and
the platform are drawn where they really are; without (hardware: the platform is not tracked)
the drones are drawn from the newest mocap frame of the tick.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from swarmhive.config import Scenario
from swarmhive.logs.flight_log import FlightLog
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.interface import Observations, SwarmCommand

# () -> (positions (N,3), quaternions (N,4), platform position (3,), platform yaw rad)
WorldPoses = Callable[[], tuple[np.ndarray, np.ndarray, np.ndarray, float]]


class GroundStationRecorder:
    """Logs one ground station's ticks to `flight_log`; any backend."""

    def __init__(self, flight_log: FlightLog, scenario: Scenario, method: str,
                 world_poses: WorldPoses | None = None) -> None:
        self.flight_log = flight_log
        self.scenario, self.method = scenario, method
        self.world_poses = world_poses
        self._phases_logged = 0

    def __call__(self, gs: GroundStation, obs: Observations, command: SwarmCommand) -> None:
        log, t = self.flight_log, obs.t
        log.log_ground_station_io(obs, command, self.scenario, self.method)
        if self.world_poses is not None:
            positions, quaternions, platform_position, platform_yaw = self.world_poses()
            log.log_drone_poses(t, positions, quaternions)
            log.log_platform_pose(t, platform_position, platform_yaw)
        elif obs.mocap:
            newest = obs.mocap[-1]  # stale rows (not valid) are drawn where last seen
            log.log_drone_poses(newest.t_capture, newest.positions, newest.quaternions)
        if gs.goals is not None:
            log.log_goals(t, gs.goals)
        for change in gs.log.phases[self._phases_logged:]:
            log.log_phase(change.t, change.phase.value, change.reason)
        self._phases_logged = len(gs.log.phases)
        for det, measurement in gs.ingested:
            log.log_detection(det.t_arrival, det.t_capture, det.tag_id, det.position_m,
                              det.rotation, det.predicted,
                              None if measurement is None else measurement.position,
                              None if measurement is None else measurement.yaw)
        if gs.last_estimate is not None:
            e = gs.last_estimate
            log.log_estimate(t, e.position, e.velocity, e.yaw)


class FlightLogFile:
    """A sink that opens `out/flight.mcap` on the first tick and puts it in place on
    `finish()`: a flight that never starts (a bad swarm file, a failed dry run) writes nothing,
    and one that ends in an exception still leaves its log, which is then most needed."""

    def __init__(self, out: Path, scenario: Scenario, method: str) -> None:
        self.out = out
        self.scenario, self.method = scenario, method
        self._partial = out / ".flight.mcap.partial"
        self._log: FlightLog | None = None
        self._recorder: GroundStationRecorder | None = None

    def __call__(self, gs: GroundStation, obs: Observations, command: SwarmCommand) -> None:
        if self._recorder is None:
            self.out.mkdir(parents=True, exist_ok=True)
            self._log = FlightLog(self._partial, [d.name for d in self.scenario.drones])
            self._recorder = GroundStationRecorder(self._log, self.scenario, self.method)
        self._recorder(gs, obs, command)

    def finish(self) -> Path | None:
        """Close the log and rename it into place; its path, or None if nothing was flown."""
        if self._log is None:
            return None
        self._log.close()
        self._log = None
        final = self.out / "flight.mcap"
        os.replace(self._partial, final)
        return final
