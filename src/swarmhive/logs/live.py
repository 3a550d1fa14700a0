"""`swarmhive fly --live`: the flight served to Foxglove while it flies.

`serve(flight_log, options)` starts foxglove-sdk's WebSocket server (the Foxglove WebSocket
protocol, subprotocol foxglove.websocket.v1) on the flight log's own Context: a viewer that
connects sees exactly the log's channels and gets every message as it is written to the file.
Open it in Foxglove with "Open connection" -> "Foxglove WebSocket" at the printed address.

`RealTimePacer(rate)` is a flight-loop sink that holds a simulated flight back to `rate`
simulated seconds per wall-clock second (1: real time); a slower simulation is never sped up.
A hardware backend runs on the wall clock already and needs none.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import foxglove

from swarmhive.logs.flight_log import FlightLog
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.interface import Observations, SwarmCommand

DEFAULT_PORT = 8765  # the Foxglove WebSocket protocol's customary port


@dataclass(frozen=True)
class LiveOptions:
    """Where to serve (`port` 0: any free port) and how fast a simulation flies."""

    host: str = "127.0.0.1"
    port: int = DEFAULT_PORT
    rate: float = 1.0  # simulated seconds per wall-clock second

    def __post_init__(self) -> None:
        if not 0 <= self.port <= 65535:
            raise ValueError(f"--live-port: {self.port} is not a TCP port (0 to 65535)")
        if not 0.01 <= self.rate <= 100:
            raise ValueError(f"--live-rate: {self.rate:g} is outside 0.01 to 100")


def serve(flight_log: FlightLog, options: LiveOptions) -> foxglove.WebSocketServer:
    """A WebSocket server for `flight_log`'s channels; call `.stop()` when the flight ends."""
    return foxglove.start_server(name="swarmhive", host=options.host, port=options.port,
                                 context=flight_log.context)


class RealTimePacer:
    """Sleeps in the flight loop until the wall clock has caught up with backend time / rate.

    The first tick sets the origin; `clock` and `sleep` are the wall clock's (s)."""

    def __init__(self, rate: float, clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        if rate <= 0:
            raise ValueError(f"RealTimePacer: rate must be positive, got {rate}")
        self.rate = float(rate)
        self.clock, self.sleep = clock, sleep
        self._origin: tuple[float, float] | None = None  # (backend t, wall t)

    def __call__(self, gs: GroundStation, obs: Observations, command: SwarmCommand) -> None:
        now = self.clock()
        if self._origin is None:
            self._origin = (obs.t, now)
            return
        due = self._origin[1] + (obs.t - self._origin[0]) / self.rate
        if due > now:
            self.sleep(due - now)
