"""The flight log of a backend that has no world to look at: what the ground station saw and did.

On hardware the ground station's inputs and outputs are all there is to log (the platform is not
tracked). `GroundStationRecorder(flight_log)` is called after every tick, `recorder(gs, obs,
command)`, and writes the topics `swarmhive replay` needs (mission config, observations,
setpoints, phase changes) and, for Foxglove, the drones' mocap poses (/tf, from the newest frame
of the tick), the APF goals and the platform estimate. `hardware.cli.run_hardware_trial` takes
it as its `tick_sink`.
"""

from __future__ import annotations

import os
from pathlib import Path

from swarmhive.logs.flight_log import FlightLog
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.interface import Observations, SwarmCommand


class GroundStationRecorder:
    """Logs one ground station's ticks to `flight_log`; any backend."""

    def __init__(self, flight_log: FlightLog) -> None:
        self.flight_log = flight_log
        self._phases_logged = 0

    def __call__(self, gs: GroundStation, obs: Observations, command: SwarmCommand) -> None:
        log, t = self.flight_log, obs.t
        log.log_ground_station_io(obs, command, gs.scenario, gs.method_name)
        for change in gs.log.phases[self._phases_logged:]:
            log.log_phase(change.t, change.phase.value, change.reason)
        self._phases_logged = len(gs.log.phases)
        if obs.mocap:
            newest = obs.mocap[-1]  # stale rows (not valid) are drawn where last seen
            log.log_drone_poses(newest.t_capture, newest.positions, newest.quaternions)
        if gs.goals is not None:
            log.log_goals(t, gs.goals)
        if gs.last_estimate is not None:
            e = gs.last_estimate
            log.log_estimate(t, e.position, e.velocity, e.yaw)


class FlightLogFile:
    """A tick sink that opens `out/flight.mcap` on the first tick and puts it in place on
    `finish()`: a flight that never starts (a bad swarm file, a failed dry run) writes nothing,
    and one that ends in an exception still leaves its log, which is then most needed."""

    def __init__(self, out: Path, drone_names: list[str]) -> None:
        self.out = out
        self.drone_names = list(drone_names)
        self._partial = out / ".flight.mcap.partial"
        self._log: FlightLog | None = None
        self._recorder: GroundStationRecorder | None = None

    def __call__(self, gs: GroundStation, obs: Observations, command: SwarmCommand) -> None:
        if self._log is None:
            self.out.mkdir(parents=True, exist_ok=True)
            self._log = FlightLog(self._partial, self.drone_names)
            self._recorder = GroundStationRecorder(self._log)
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
