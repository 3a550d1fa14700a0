"""The retries spent on tag losses are given back once the track has held again
(MethodSpec.retries_back_after_track_s): a flight that loses the tag for a moment now and then,
and finds it each time, is not aborted for it; the paper's method counts every loss."""

from __future__ import annotations

from swarmhive.config import load_scenario
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.phases import Phase
from tests.mission.kinematic_world import KinematicWorld, start_line

LOSSES = 5  # more than mission.max_search_retries (3)


def _occluded(t: float) -> bool:
    """1.5 s without the tag (past the 1 s tag-lost time-out) every 4.5 s from 8 s on."""
    k, phase = divmod(t - 8.0, 4.5)
    return 0 <= k < LOSSES and phase < 1.5


def _fly(back_after_s: float | None):
    scenario = load_scenario()
    # A confidence bound no estimate meets: the flight tracks until the losses are over.
    spec = scenario.methods["predictive"].model_copy(
        update={"retries_back_after_track_s": back_after_s, "confidence_std_m": 1e-4})
    scenario = scenario.model_copy(update={"methods": {**scenario.methods, "t": spec}})
    world = KinematicWorld(scenario, start_line(scenario, distance_m=2.0),
                           occluded=_occluded, robot_speed_mps=0.5)
    gs = GroundStation(scenario.ground_station, "t")
    dt = 1.0 / scenario.mission.control_rate_hz
    t = 0.0
    while t < 8.0 + 4.5 * LOSSES + 2.0 and gs.phase != Phase.ABORT:
        t += dt
        world.send(gs.tick(world.advance(t)))
    return gs


def test_losses_the_search_recovers_from_do_not_exhaust_the_retries():
    gs = _fly(2.0)
    assert gs.log.retries == LOSSES  # every loss was searched for ...
    assert gs.phase == Phase.TRACK  # ... and found: tracking on
    assert not any("retries exhausted" in p.reason for p in gs.log.phases)


def test_counted_over_the_whole_flight_the_fourth_loss_aborts():
    gs = _fly(None)
    assert gs.phase == Phase.ABORT
    assert "retries exhausted" in gs.log.phases[-1].reason
    assert gs.log.retries == gs.config.mission.max_search_retries


def _glimpse_in_the_hold(t: float) -> bool:
    """Lost at 8.94 s (a second after the last fix), seen for 0.15 s as the hold begins to
    climb (8.98-9.13 s), then out of view until 13 s: the search begins (9.94 s) on an
    estimate still fresh from the glimpse."""
    return 8.0 <= t < 8.98 or 9.13 <= t < 13.0


def _fly_glimpse(found_needs_new_fix: bool):
    scenario = load_scenario()
    spec = scenario.methods["predictive"].model_copy(
        update={"found_needs_new_fix": found_needs_new_fix, "confidence_std_m": 1e-4})
    scenario = scenario.model_copy(update={"methods": {**scenario.methods, "t": spec}})
    world = KinematicWorld(scenario, start_line(scenario, distance_m=2.0),
                           occluded=_glimpse_in_the_hold)
    gs = GroundStation(scenario.ground_station, "t")
    dt = 1.0 / scenario.mission.control_rate_hz
    t = 0.0
    while t < 14.0:
        t += dt
        world.send(gs.tick(world.advance(t)))
    return gs


def test_a_search_finds_the_tag_only_on_a_fix_of_its_own():
    gs = _fly_glimpse(True)
    tracks = [p.t for p in gs.log.phases if p.phase == Phase.TRACK]
    assert not [t for t in tracks if 9.0 < t < 13.0]  # not on the glimpse ...
    assert tracks[-1] >= 13.0 and gs.phase == Phase.TRACK  # ... on the tag back in view
    assert gs.log.retries == 1
    # Found on the glimpse, the swarm tracks a tag out of view until the time-out runs out,
    # and spends a second retry.
    gs = _fly_glimpse(False)
    tracks = [p.t for p in gs.log.phases if p.phase == Phase.TRACK]
    assert [t for t in tracks if 9.0 < t < 13.0]
    assert gs.log.retries == 2
