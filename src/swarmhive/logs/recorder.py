"""The flight log of any backend: what the ground station saw and did, and the world if known.

`GroundStationRecorder(flight_log, scenario, method)` is a flight-loop sink
(mission.runner.fly): after every tick it writes the topics `swarmhive replay` needs (mission
config, observations, setpoints, phase changes) and, for Foxglove, the drones' poses (/tf), the
APF goals, each tag detection with the platform pose the ground station derived from it (or its
rejection), and the platform estimate. With `world_poses` (a simulator's truth) the drones and
the platform are drawn where they really are; without (hardware: the platform is not tracked)
the drones are drawn from the newest mocap frame of the tick.

Once a second (and on the first tick) it logs the static scene (logs.scene): the camera's
calibration and mount, the drones, robot, pad, slots and tag, the pad drawn on the platform's
true pose where known, else on the ground station's estimate. Every tick it logs each drone's
horizontal distance from its slot (/mission/slot_error), placed with the same pad pose.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import foxglove
import numpy as np

from swarmhive.config import Scenario
from swarmhive.geometry import rot_z
from swarmhive.logs.flight_log import ESTIMATE_FRAME, PLATFORM_FRAME, FlightLog
from swarmhive.logs.hardware_topics import HardwareTopics
from swarmhive.logs.live import LiveOptions, serve
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.interface import Observations, SwarmCommand

if TYPE_CHECKING:
    from swarmhive.hardware.telemetry import HardwareSnapshot

# () -> (positions (N,3), quaternions (N,4), platform position (3,), platform yaw rad)
WorldPoses = Callable[[], tuple[np.ndarray, np.ndarray, np.ndarray, float]]
SCENE_PERIOD_S = 1.0  # how often the static scene is logged again (backend time)


def slot_errors(positions: np.ndarray, slots_xy: np.ndarray, pad_position: np.ndarray,
                pad_yaw: float) -> np.ndarray:
    """Horizontal distance (N,) m of each drone (positions (N, 3), world) from its slot
    (slots_xy (N, 2), platform frame) on a pad at `pad_position` (3,) with heading `pad_yaw`."""
    slots_world = np.asarray(slots_xy, float) @ rot_z(pad_yaw)[:2, :2].T + pad_position[:2]
    return np.linalg.norm(np.asarray(positions, float)[:, :2] - slots_world, axis=1)


class GroundStationRecorder:
    """Logs one ground station's ticks to `flight_log`; any backend."""

    def __init__(self, flight_log: FlightLog, scenario: Scenario, method: str,
                 world_poses: WorldPoses | None = None) -> None:
        self.flight_log = flight_log
        self.scenario, self.method = scenario, method
        self.world_poses = world_poses
        self._phases_logged = 0
        self._next_scene_t = -np.inf

    def __call__(self, gs: GroundStation, obs: Observations, command: SwarmCommand) -> None:
        log, t = self.flight_log, obs.t
        log.log_ground_station_io(obs, command, self.scenario, self.method)
        if t >= self._next_scene_t:
            pad_frame = PLATFORM_FRAME if self.world_poses is not None else ESTIMATE_FRAME
            log.log_scene(t, gs.config, gs.formation.slots, pad_frame)
            self._next_scene_t = t + SCENE_PERIOD_S
        positions = pad = None
        if self.world_poses is not None:
            positions, quaternions, platform_position, platform_yaw = self.world_poses()
            log.log_drone_poses(t, positions, quaternions)
            log.log_platform_pose(t, platform_position, platform_yaw)
            pad = (np.asarray(platform_position, float), float(platform_yaw), "truth")
        elif obs.mocap:
            newest = obs.mocap[-1]  # stale rows (not valid) are drawn where last seen
            log.log_drone_poses(newest.t_capture, newest.positions, newest.quaternions)
            positions = np.where(newest.valid[:, None], newest.positions, np.nan)
        if pad is None and gs.last_estimate is not None:
            pad = (np.asarray(gs.last_estimate.position, float), float(gs.last_estimate.yaw),
                   "estimate")
        if positions is not None and pad is not None:
            errors = slot_errors(positions, gs.formation.slots, pad[0], pad[1])
            log.log_slot_errors(t, errors, pad[2])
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
    """A sink that opens `out/name` (flight.mcap) on the first tick and puts it in place on
    `finish()`: a flight that never starts (a bad swarm file, a failed dry run) writes nothing,
    and one that ends in an exception still leaves its log, which is then most needed.
    `log_hardware` is the hardware path's snapshot sink (logs.hardware_topics)."""

    def __init__(self, out: Path, scenario: Scenario, method: str,
                 live: LiveOptions | None = None, name: str = "flight.mcap") -> None:
        self.out, self.name = out, name
        self.scenario, self.method = scenario, method
        self.live = live  # serve the log to Foxglove while it is written (logs.live)
        self._server: foxglove.WebSocketServer | None = None
        self._partial = out / f".{name}.partial"
        self._log: FlightLog | None = None
        self._recorder: GroundStationRecorder | None = None
        self._hardware: HardwareTopics | None = None

    def __call__(self, gs: GroundStation, obs: Observations, command: SwarmCommand) -> None:
        if self._recorder is None:
            self.out.mkdir(parents=True, exist_ok=True)
            self._log = FlightLog(self._partial, [d.name for d in self.scenario.drones],
                                  backend_start_s=obs.t)
            if self.live is not None:
                self._server = serve(self._log, self.live)
                print(f"live: ws://{self.live.host}:{self._server.port}", flush=True)
            self._recorder = GroundStationRecorder(self._log, self.scenario, self.method)
        self._recorder(gs, obs, command)

    def log_hardware(self, snapshot: HardwareSnapshot) -> None:
        """A lab flight's telemetry, safety events, camera images and clock; before the
        first tick (no log yet) it is dropped."""
        if self._log is None:
            return
        if self._hardware is None:
            self._hardware = HardwareTopics(self._log)
        self._hardware.log(snapshot)

    def finish(self) -> Path | None:
        """Close the log and rename it into place; its path, or None if nothing was flown."""
        if self._server is not None:
            self._server.stop()
            self._server = None
        if self._log is None:
            return None
        self._log.close()
        self._log, self._hardware = None, None
        final = self.out / self.name
        os.replace(self._partial, final)
        return final
