"""The flight log of a backend that has no world to look at: what the ground station saw and did.

On hardware the ground station's inputs and outputs are all there is to log (the platform is not
tracked). `GroundStationRecorder(flight_log)` is called after every tick, `recorder(gs, obs,
command)`, and writes the topics `swarmhive replay` needs (mission config, observations,
setpoints, phase changes) and, for Foxglove, the drones' mocap poses (/tf, from the newest frame
of the tick), the APF goals and the platform estimate. `hardware.cli.run_hardware_trial` takes
it as its `tick_sink`.
"""

from __future__ import annotations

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
