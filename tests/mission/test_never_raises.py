"""The ground station never raises: whatever it is shown (the tag never seen, seen once, lost
in any phase, motion-capture gaps), `tick` returns setpoints, the mission ends with every
drone cut, and the phases follow the machine's transitions. Random observation sequences on
the kinematic world (no physics, no rendering), through the one flight loop."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from swarmhive.config import load_scenario
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.interface import Observations
from swarmhive.mission.phases import Phase
from swarmhive.mission.runner import fly
from tests.mission.kinematic_world import KinematicWorld, start_line

SCENARIO = load_scenario().with_overrides(**{"mission.time_limit_s": 12.0,
                                             "mission.abort_landing_margin_s": 25.0,
                                             "mission.search_timeout_s": 3.0})

# Every transition the phase machine may make (a retry re-enters SEARCH or HOLD).
LEGAL = {
    Phase.TAKEOFF: {Phase.SEARCH, Phase.ABORT},
    Phase.SEARCH: {Phase.TRACK, Phase.SEARCH, Phase.HOLD, Phase.ABORT},
    Phase.TRACK: {Phase.DESCEND, Phase.HOLD, Phase.SEARCH, Phase.ABORT},
    Phase.DESCEND: {Phase.TRACK, Phase.HOLD, Phase.SEARCH, Phase.LANDED, Phase.ABORT},
    Phase.HOLD: {Phase.SEARCH, Phase.HOLD, Phase.ABORT},
    Phase.ABORT: {Phase.DONE},
    Phase.LANDED: set(),
    Phase.DONE: set(),
}


class GappyWorld(KinematicWorld):
    """The kinematic world with the tag hidden in `occluded` windows and drone i's motion
    capture missing in its `gaps` windows ((drone, start, end) s)."""

    def __init__(self, *args, gaps=(), **kwargs):
        super().__init__(*args, **kwargs)
        self.gaps = list(gaps)

    def advance(self, until_t: float) -> Observations:
        obs = super().advance(until_t)
        frames = []
        for frame in obs.mocap:
            valid = frame.valid.copy()
            for drone, start, end in self.gaps:
                if start <= frame.t_capture < end:
                    valid[drone] = False
            frames.append(replace(frame, valid=valid))
        return replace(obs, mocap=frames)


windows = st.lists(st.tuples(st.floats(0.0, 14.0), st.floats(0.05, 6.0)), max_size=3)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(method=st.sampled_from(["paper", "predictive"]),
       speed=st.sampled_from([0.0, 0.5, 1.5]),
       distance=st.floats(1.0, 5.0),
       occlusions=windows,
       gaps=st.lists(st.tuples(st.integers(0, 2), st.floats(0.0, 14.0), st.floats(0.05, 1.0)),
                     max_size=3),
       never_seen=st.booleans())
# A drone retired for its lost motion capture, then carried off by the world: its history's
# 1.5 m/s, given to the braking cap, kept the last drone's abort landing from ever finishing.
@example(method="predictive", speed=1.5, distance=1.0, occlusions=[(0.0, 3.0)],
         gaps=[(0, 0.0, 1.0), (1, 5.0, 1.0)], never_seen=False)
def test_ground_station_never_raises_and_always_ends_with_every_drone_cut(
        method, speed, distance, occlusions, gaps, never_seen):
    def occluded(t: float) -> bool:
        return never_seen or any(start <= t < start + length for start, length in occlusions)

    world = GappyWorld(SCENARIO, start_line(SCENARIO, distance), occluded=occluded,
                       robot_speed_mps=speed,
                       gaps=[(d, s, s + length) for d, s, length in gaps])
    gs = GroundStation(SCENARIO.ground_station, method)
    result = fly(world, gs)
    assert result.exception is None, result.exception
    assert gs.finished and gs.cut.all(), [p.phase for p in gs.log.phases]
    phases = [Phase.TAKEOFF] + [change.phase for change in gs.log.phases]
    for before, after in zip(phases, phases[1:], strict=False):
        assert after in LEGAL[before], f"{before.value} -> {after.value} in {phases}"
    assert phases[-1] in (Phase.LANDED, Phase.DONE)
    if never_seen:
        assert Phase.TRACK not in phases and phases[-1] == Phase.DONE
    assert np.isfinite(result.min_separation_m)
