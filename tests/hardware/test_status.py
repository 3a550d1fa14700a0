"""The operator's view of a lab flight: the end-of-flight summary (the live line is checked in
a real flight, tests/hardware/test_sitl_two_missions.py)."""

from __future__ import annotations

import io

from rich.console import Console

from swarmhive.hardware.status import print_summary, summary_lines


def _record(**changes) -> dict:
    record = {
        "scenario": "paper", "method": "paper", "outcome": "landed", "tick_overruns": 3,
        "drones": [
            {"name": "leader", "landed": True, "landing_error_m": 0.034},
            {"name": "follower_2L", "landed": True, "landing_error_m": None},
            {"name": "follower_3R", "landed": False, "landing_error_m": None}],
        "battery_min_v": [3.91, 3.72, None], "link_drops": [0, 2, 1],
        "safety_events": [{"t": 1.0, "reason": "x"}]}
    record.update(changes)
    return record


def test_summary_gives_outcome_landings_lowest_battery_drops_and_overruns():
    lines = summary_lines(_record())
    assert lines[0] == "paper / paper on the cflib backend: landed"
    assert "leader" in lines[1] and "landed, 3.4 cm off its slot" in lines[1]
    assert "battery min 3.91 V" in lines[1] and "link drops 0" in lines[1]
    assert "landed;" in lines[2], "no landing error without a tracked robot"
    assert "not landed" in lines[3] and "battery min -" in lines[3]
    assert "  min battery 3.72 V" in lines
    assert lines[-1] == "  tick overruns 3; link drops 3; safety events 1"


def test_summary_names_the_safety_stop_and_prints_plain():
    screen = io.StringIO()
    print_summary(_record(outcome="aborted", safety_stop="motion capture silent"),
                  Console(file=screen, width=200))
    assert screen.getvalue().splitlines()[0].endswith("aborted (motion capture silent)")
