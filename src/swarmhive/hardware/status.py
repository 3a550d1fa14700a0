"""What an operator sees of a lab flight: one live status line while it flies, a summary after.

    status = FlightStatusLine(backend.batteries)   # a mission.runner FlightSink
    record = run_hardware_trial(backend, scenario, method, out, tick_sink=status)
    status.stop()
    print_summary(record)

The line (phase, flight time, age of the newest tag fix, each drone's horizontal distance to
its slot on the pad, each battery) is rendered with rich a few times a second, in place on a
terminal; the ground station's tick only formats a string when a refresh is due.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from rich.console import Console

    from swarmhive.mission.ground_station import GroundStation
    from swarmhive.mission.interface import Observations, SwarmCommand


def status_text(gs: GroundStation, t: float, batteries_v: list[float]) -> str:
    """One line: phase, time since takeoff, tag age, distance to slot per drone, batteries."""
    names = [d.name for d in gs.config.drones]
    flown = 0.0 if gs.t_start is None else t - gs.t_start
    measurements = gs.log.measurements
    tag = f"{t - measurements[-1].t_capture:.2f} s" if measurements else "never"
    estimate = gs.last_estimate
    positions = gs.mocap.positions
    if estimate is not None:
        slots = gs.formation.goals(estimate.position, estimate.yaw)
        distances = np.linalg.norm(positions[:, :2] - slots[:, :2], axis=1)
        slot = " ".join(f"{n} {d:.2f}" if np.isfinite(d) else f"{n} -"
                        for n, d in zip(names, distances, strict=True)) + " m"
    else:
        slot = "no estimate"
    battery = " ".join("-" if not np.isfinite(v) else f"{v:.2f}" for v in batteries_v)
    return (f"{gs.phase.value:<8} {flown:5.1f} s | tag {tag} | to slot: {slot} | "
            f"battery {battery} V")


class FlightStatusLine:
    """A FlightSink rendering `status_text` at `rate_hz` on `console` (rich's default: the
    terminal) while the flight flies; `batteries()` gives each drone's voltage (V, nan where
    unknown). `stop()` leaves the last line on screen."""

    def __init__(self, batteries: Callable[[], list[float]], console: Console | None = None,
                 rate_hz: float = 4.0):
        from rich.live import Live

        self.batteries = batteries
        self.period_s = 1.0 / rate_hz
        self.live = Live("", console=console, auto_refresh=False, transient=False)
        self._next_t = -np.inf
        self._started = False
        self.renders = 0

    def __call__(self, gs: GroundStation, obs: Observations, command: SwarmCommand) -> None:
        if obs.t < self._next_t:
            return
        self._next_t = obs.t + self.period_s
        if not self._started:
            self.live.start()
            self._started = True
        from rich.text import Text

        text = status_text(gs, obs.t, self.batteries())
        self.live.update(Text(text, no_wrap=True, overflow="ellipsis"), refresh=True)
        self.renders += 1

    def stop(self) -> None:
        if self._started:
            self.live.stop()
            self._started = False


def summary_lines(record: dict) -> list[str]:
    """The end-of-flight summary: outcome, each drone's landing (error where known), the
    lowest battery, link drops, tick overruns, safety events."""
    lines = [f"{record['scenario']} / {record['method']} on the cflib backend: "
             f"{record['outcome']}" + (f" ({record['safety_stop']})"
                                       if record.get("safety_stop") else "")]
    batteries = record.get("battery_min_v") or [None] * len(record["drones"])
    drops = record.get("link_drops") or [0] * len(record["drones"])
    for drone, vbat, drop in zip(record["drones"], batteries, drops, strict=True):
        error = drone["landing_error_m"]
        landing = ("landed" if drone["landed"] else "not landed") + (
            f", {100 * error:.1f} cm off its slot" if error is not None else "")
        battery = "-" if vbat is None else f"{vbat:.2f} V"
        lines.append(f"  {drone['name']:<14} {landing}; battery min {battery}; "
                     f"link drops {drop}")
    known = [v for v in batteries if v is not None]
    lines.append(f"  min battery {min(known):.2f} V" if known else "  min battery -")
    lines.append(f"  tick overruns {record['tick_overruns']}; link drops {sum(drops)}; "
                 f"safety events {len(record.get('safety_events', []))}")
    return lines


def print_summary(record: dict, console: Console | None = None) -> None:
    from rich.console import Console

    console = console or Console()
    for line in summary_lines(record):
        console.print(line, highlight=False, markup=False)
