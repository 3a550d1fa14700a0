"""What a lab flight adds to its flight log: the drones' own state, the links, the safety
events, the leader camera's images and its clock.

`HardwareTap(backend, sink)` is a flight-loop sink (mission.runner.FlightSink) that hands
`sink` a `HardwareSnapshot` after a tick when there is something new: each drone's telemetry
every `period_s` (the drones log at 10 Hz), the safety monitor's new events, the camera's
images and a new estimate of the camera node's clock. The hardware path never imports the
flight log: `sink` is passed in (logs.recorder.FlightLogFile.log_hardware).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from swarmhive.hardware.clock_sync import ClockOffset

if TYPE_CHECKING:
    from swarmhive.hardware.camera_node import CameraFrame
    from swarmhive.hardware.cflib_backend import CflibBackend
    from swarmhive.hardware.safety import SafetyMonitor
    from swarmhive.mission.ground_station import GroundStation
    from swarmhive.mission.interface import Observations, SwarmCommand

TELEMETRY_PERIOD_S = 0.1  # the drones' state log period (hardware.link.LOG_PERIOD_MS)
# Ten log periods: over one, a packet a few ms late reads 0 Hz and the next 20 Hz.
LOG_RATE_WINDOW_S = 1.0
LINK_STATS = ("latency_ms", "link_quality_pct", "uplink_rssi_dbm", "uplink_rate_hz",
              "downlink_rate_hz")


@dataclass(frozen=True)
class HardwareTelemetry:
    """Every drone at backend time `t`, arrays over drones in the swarm's order: battery (V),
    onboard estimate (positions (N, 3) m, quaternions (N, 4) x, y, z, w; world frame, nan
    before the first log), link up, seconds since the drone was last heard (nan: never),
    state logs received per second over the last LOG_RATE_WINDOW_S (nan: the first), times each
    link went down this flight, and cflib's link statistics by name (LINK_STATS, (N,) each,
    nan where the link does not report it)."""

    t: float
    battery_v: np.ndarray
    onboard_positions: np.ndarray
    onboard_quaternions: np.ndarray
    link_ok: np.ndarray
    seconds_since_heard: np.ndarray
    log_rate_hz: np.ndarray
    link_drops: np.ndarray
    link_stats: dict[str, np.ndarray]
    safety_state: str


@dataclass(frozen=True)
class HardwareSnapshot:
    """What is new at backend time `t` since the last snapshot (each part empty or None when
    nothing is)."""

    t: float
    telemetry: HardwareTelemetry | None = None
    safety_events: list[tuple[float, str]] = field(default_factory=list)  # (t, reason)
    camera_frames: list[CameraFrame] = field(default_factory=list)
    camera_clock: ClockOffset | None = None

    def __bool__(self) -> bool:
        return bool(self.telemetry is not None or self.safety_events or self.camera_frames
                    or self.camera_clock is not None)


HardwareSink = Callable[[HardwareSnapshot], None]


class LogRate:
    """Each drone's state logs received per second over the trailing `window_s`: the counts
    at each call are kept back to the newest one at least `window_s` old (since the first
    call while the flight is younger than that)."""

    def __init__(self, window_s: float = LOG_RATE_WINDOW_S) -> None:
        self.window_s = window_s
        self._history: deque[tuple[float, np.ndarray]] = deque()

    def __call__(self, t: float, counts: np.ndarray) -> np.ndarray:
        history = self._history
        if history and (t < history[-1][0] or np.any(counts < history[-1][1])):
            history.clear()  # a clock or a counter that went back: a new flight's links
        elif history and t == history[-1][0]:
            history.pop()  # the same instant read again: its newer counts replace it
        history.append((t, counts))
        while len(history) > 2 and history[1][0] <= t - self.window_s:
            history.popleft()
        t0, counts0 = history[0]
        if t <= t0:
            return np.full(len(counts), np.nan)
        return (counts - counts0) / (t - t0)


def read_telemetry(backend: CflibBackend, t: float, log_rate: LogRate) -> HardwareTelemetry:
    """The backend's drones now; `log_rate` keeps their state-log counts between calls."""
    states = [link.onboard_state() for link in backend.links]
    rate = log_rate(t, np.array([s[4] for s in states], float))
    heard = np.array([np.nan if k.last_log_t is None else t - k.last_log_t
                      for k in backend.links])
    stats = {key: np.array([s[3][key] for s in states]) for key in LINK_STATS}
    telemetry = HardwareTelemetry(
        t=t, battery_v=np.array([s[2] for s in states], float),
        onboard_positions=np.array([s[0] for s in states], float),
        onboard_quaternions=np.array([s[1] for s in states], float),
        link_ok=backend.link_ok(t), seconds_since_heard=heard, log_rate_hz=rate,
        link_drops=backend.safety.link_drops.copy(), link_stats=stats,
        safety_state=str(backend.safety.state.value))
    return telemetry


class HardwareTap:
    """Hands `sink` what is new after each tick of a flight on `backend`."""

    def __init__(self, backend: CflibBackend, sink: HardwareSink,
                 period_s: float = TELEMETRY_PERIOD_S) -> None:
        self.backend, self.sink, self.period_s = backend, sink, period_s
        self._log_rate = LogRate()
        self._next_t = -np.inf  # telemetry is due: on a schedule, so ticks' jitter averages out
        self._first_t: float | None = None  # the first tick's: images before it are not kept
        self._monitor: SafetyMonitor | None = None  # the flight's (new at each prepare())
        self._events_sent = 0
        self._clock_sent: ClockOffset | None = None

    def __call__(self, gs: GroundStation, obs: Observations, command: SwarmCommand) -> None:
        self.flush(obs.t)

    def flush(self, t: float | None = None, telemetry_due: bool = True) -> None:
        """Hand over what is new now; after the last tick (the landing's events and images,
        the links closed) with `telemetry_due` False."""
        backend = self.backend
        t = backend.now() if t is None else t
        if self._first_t is None:
            self._first_t = t
        telemetry = None
        if telemetry_due and t >= self._next_t:
            telemetry = read_telemetry(backend, t, self._log_rate)
            self._next_t = max(self._next_t + self.period_s, t)
        monitor = backend.safety
        if monitor is not self._monitor:
            self._monitor, self._events_sent = monitor, 0
        events = list(monitor.events[self._events_sent:])
        self._events_sent += len(events)
        receiver = backend.detections
        frames = [] if receiver is None else [
            f for f in receiver.take_frames() if f.t_capture >= self._first_t]
        clock = receiver.clock_offset if receiver is not None else None
        if clock is not None and clock == self._clock_sent:
            clock = None
        elif clock is not None:
            self._clock_sent = clock
        snapshot = HardwareSnapshot(t, telemetry, events, frames, clock)
        if snapshot:
            self.sink(snapshot)
