"""`swarmhive replay LOG.mcap --out DIR`: rerun a flight's ground station on its logged inputs.

The log is read and checked (logs.log_reader) before anything is written; the verdict goes to
stdout and `DIR/replay.json`, written under a temporary name and renamed into place.

    replay.json: {"log": str, "scenario": str, "method": str, "overrides": [str],
                  "ticks": int, "t_first": float, "t_last": float, "identical": bool,
                  "max_position_diff_m": float, "max_position_diff_t": float,
                  "max_velocity_diff_mps": float,
                  "max_acceleration_diff_mps2": float, "max_yaw_diff_rad": float,
                  "mode_mismatches": int,
                  "first_divergence": {"tick": int, "t": float, "what": str, "detail": str}
                                      | null,
                  "phases_identical": bool,
                  "phases_logged": [{"t", "phase", "reason"}], "phases_replayed": [...],
                  "wall_time_s": float}
"""

from __future__ import annotations

import time
from pathlib import Path

from swarmhive.atomic_files import write_json_atomic
from swarmhive.config import Scenario
from swarmhive.logs.log_reader import LoggedFlight
from swarmhive.logs.replay import ReplayResult, replay_flight


def run_replay(flight: LoggedFlight, scenario: Scenario, overrides: list[str], out: Path,
               quiet: bool = False) -> dict:
    """Replay `flight` with `scenario` (the logged one, or it with `overrides` applied), write
    out/replay.json and print the verdict unless `quiet`. Returns the replay.json document."""
    wall_start = time.perf_counter()
    result = replay_flight(flight, scenario)
    document = {"log": str(flight.path), "scenario": flight.scenario.name,
                "method": flight.method, "overrides": list(overrides), **result.as_dict(),
                "wall_time_s": time.perf_counter() - wall_start}
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / "replay.json", document)
    if not quiet:
        print(verdict(flight, result, overrides))
    return document


def verdict(flight: LoggedFlight, result: ReplayResult, overrides: list[str]) -> str:
    """A few lines: ticks replayed, largest setpoint differences, phases, first divergence."""
    changed = f" with {', '.join(overrides)}" if overrides else ""
    head = "identical" if result.identical else "diverges"
    lines = [
        f"replayed {result.ticks} ticks ({result.t_first:.2f}-{result.t_last:.2f} s) of "
        f"{flight.scenario.name}/{flight.method}{changed}: {head}",
        f"max setpoint difference: position {result.max_position_diff_m:.3g} m"
        f"{f' (at {result.max_position_diff_t:.2f} s)' if result.max_position_diff_m else ''}, "
        "velocity "
        f"{result.max_velocity_diff_mps:.3g} m/s (acceleration "
        f"{result.max_acceleration_diff_mps2:.3g} m/s^2, yaw {result.max_yaw_diff_rad:.3g} rad, "
        f"{result.mode_mismatches} mode mismatches)",
    ]
    sequence = " -> ".join(p.phase for p in result.phases_replayed) or "none"
    if result.phases_identical:
        lines.append(f"phases: identical ({sequence})")
    else:
        def timed(phases):
            return " -> ".join(f"{p.phase} {p.t:.2f} s" for p in phases) or "none"
        lines.append(f"phases: logged {timed(result.phases_logged)}; replayed "
                     f"{timed(result.phases_replayed)}")
    divergence = result.first_divergence
    if divergence is not None:
        lines.append(f"first divergence at t = {divergence.t:.3f} s (tick {divergence.tick}): "
                     f"{divergence.what}: {divergence.detail}")
    return "\n".join(lines)
