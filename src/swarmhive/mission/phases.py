"""Flight phases of the landing mission and the events that move between them.

    TAKEOFF -> SEARCH -> TRACK -> DESCEND -> LANDED
                 ^  \\      |  ^     |
                 |   \\     v  |     v (out of threshold, platform manoeuvring: climb back)
                 +---- HOLD (tag lost: hold, climb, search again; bounded retries)
    any phase --(time-out, retries exhausted)--> ABORT (safe landing away from the robot)

The phase names and the transitions follow the paper (track from a fixed altitude, descend in
formation within the landing threshold, motors off at touchdown) and the precision-landing
state machines of PX4 and ArduPilot (search, retry after a time-out, abort to a safe spot).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum


class Phase(StrEnum):
    TAKEOFF = "takeoff"
    SEARCH = "search"
    TRACK = "track"
    DESCEND = "descend"
    HOLD = "hold"
    LANDED = "landed"
    ABORT = "abort"
    DONE = "done"  # aborted mission finished: every drone on the floor, motors off


@dataclass(frozen=True)
class PhaseChange:
    t: float
    phase: Phase
    reason: str


TERMINAL = frozenset({Phase.LANDED, Phase.DONE})
