"""The ground station's phases and fault exits, flown in a kinematic world (no physics, no
rendering) so each behaviour is checked in isolation and fast."""

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.interface import Mode, check_backend
from swarmhive.mission.phases import Phase
from tests.mission.kinematic_world import KinematicWorld, start_line


def fly(world: KinematicWorld, gs: GroundStation, max_t: float = 90.0) -> list[Phase]:
    dt = 1.0 / gs.config.mission.control_rate_hz
    t = 0.0
    while not gs.finished and t < max_t:
        t += dt
        world.send(gs.tick(world.advance(t)))
    return [change.phase for change in gs.log.phases]


def landing_errors(world: KinematicWorld, gs: GroundStation) -> np.ndarray:
    return np.linalg.norm(world.touchdown_xy - gs.formation.slots, axis=1)


@pytest.fixture
def scenario():
    return load_scenario()


def test_kinematic_world_passes_the_backend_conformance_check(scenario):
    check_backend(KinematicWorld(scenario, start_line(scenario)))


def test_static_platform_goes_through_every_phase_and_lands_on_the_slots(scenario):
    world = KinematicWorld(scenario, start_line(scenario))
    gs = GroundStation(scenario.ground_station, "paper")
    phases = fly(world, gs)
    assert phases[:4] == [Phase.SEARCH, Phase.TRACK, Phase.DESCEND, Phase.LANDED]
    assert world.landed.all()
    assert landing_errors(world, gs).max() < 0.05  # within the paper's static RMSE


class LosesTheFirstCuts(KinematicWorld):
    """A link that drops the first `lost` commands carrying each drone's cut: the drone flies
    on the setpoint it last heard (as a Crazyflie's commander holds it)."""

    def __init__(self, *args, lost: int = 2, **kwargs):
        super().__init__(*args, **kwargs)
        self.lost, self.cuts_heard = lost, {}

    def send(self, command):
        modes = np.asarray(command.modes).copy()
        for i in np.flatnonzero(modes == Mode.CUT):
            self.cuts_heard[i] = self.cuts_heard.get(i, 0) + 1
            if self.cuts_heard[i] <= self.lost:
                modes[i] = self.modes[i] if self.modes is not None else Mode.FULL_STATE
        super().send(command)
        self.modes = modes


@pytest.mark.parametrize("repeat_s, all_down", [(0.0, False), (0.5, True)])
def test_a_cut_lost_on_the_link_is_sent_again_until_the_mission_finishes(
        scenario, repeat_s, all_down):
    # Without the repeat the loop ends on the tick every drone is cut: the last drone cut
    # is sent its cut once and, that packet lost, hovers over the pad with its motors on.
    tuned = scenario.with_overrides(**{"mission.cut_repeat_s": repeat_s})
    world = LosesTheFirstCuts(tuned, start_line(tuned), lost=2)
    gs = GroundStation(tuned.ground_station, "paper")
    phases = fly(world, gs)
    assert phases[-1] == Phase.LANDED
    assert bool(world.landed.all()) is all_down
    if all_down:
        assert world.t - max(gs.log.cut_times.values()) >= 0.5 - 1e-9


def test_followers_take_the_left_and_right_slots(scenario):
    world = KinematicWorld(scenario, start_line(scenario))
    gs = GroundStation(scenario.ground_station, "paper")
    fly(world, gs)
    names = [d.name for d in scenario.drones]
    slots = dict(zip(names, gs.formation.slots, strict=True))
    assert slots["leader"] == pytest.approx([0.0, 0.0])
    assert slots["follower_2L"][1] > 0.1 and slots["follower_3R"][1] < -0.1


@pytest.mark.parametrize("method", ["paper", "predictive"])
def test_moving_platform_lands_within_the_paper_threshold(scenario, method):
    world = KinematicWorld(scenario, start_line(scenario), robot_speed_mps=1.0)
    gs = GroundStation(scenario.ground_station, method)
    fly(world, gs)
    assert gs.phase == Phase.LANDED
    assert landing_errors(world, gs).max() < 0.15


def test_predictive_removes_the_latency_lag_of_the_paper_method(scenario):
    errors = {}
    for method in ("paper", "predictive"):
        world = KinematicWorld(scenario, start_line(scenario), latency_s=0.1,
                               robot_speed_mps=1.0)
        gs = GroundStation(scenario.ground_station, method)
        fly(world, gs)
        errors[method] = landing_errors(world, gs).mean()
    # Hold-last lands about speed x latency = 10 cm behind; prediction removes most of it.
    assert errors["paper"] > 0.06
    assert errors["predictive"] < 0.5 * errors["paper"]


def test_lost_tag_holds_searches_again_and_aborts_to_a_safe_landing(scenario):
    def occluded(t):  # the tag is seen for the first 2.5 s only, then never again
        return t > 2.5

    world = KinematicWorld(scenario, start_line(scenario, distance_m=4.0), occluded=occluded)
    gs = GroundStation(scenario.ground_station, "paper")
    phases = fly(world, gs)
    assert Phase.HOLD in phases and Phase.SEARCH in phases[1:]
    assert gs.log.retries == scenario.mission.max_search_retries
    assert phases[-2:] == [Phase.ABORT, Phase.DONE]
    assert gs.cut.all()
    # The safe spot is away from the robot: every drone ends farther from the pad than 1 m.
    pad = world.platform_position(world.t)
    assert np.all(np.linalg.norm(world.positions[:, :2] - pad[:2], axis=1) > 1.0)


def test_time_out_aborts_to_a_safe_landing(scenario):
    scenario = scenario.with_overrides(**{"mission.time_limit_s": 4.0})
    world = KinematicWorld(scenario, start_line(scenario, distance_m=4.0))
    gs = GroundStation(scenario.ground_station, "paper")
    phases = fly(world, gs)
    assert Phase.ABORT in phases and phases[-1] == Phase.DONE
    assert any(c.reason == "time-out" for c in gs.log.phases)


def test_swarm_pushed_out_of_threshold_during_descent_climbs_back_to_track(scenario):
    world = KinematicWorld(scenario, start_line(scenario))
    gs = GroundStation(scenario.ground_station, "paper")
    dt = 1.0 / scenario.mission.control_rate_hz
    t, gust = 0.0, {"from": None}
    step = world._step

    def gusty_step():  # a gust drives the swarm back at 3 m/s for 0.4 s, inside the world's
        step()         # own steps (a push between mocap frames would read as a jump)
        if gust["from"] is not None and 0.0 <= world.t - gust["from"] < 0.4:
            world.positions[:, 0] -= 3.0 * world.dt

    world._step = gusty_step
    while not gs.finished and t < 90:
        t += dt
        command = gs.tick(world.advance(t))
        if gs.phase == Phase.DESCEND and gust["from"] is None and t - gs.phase_since > 0.2:
            gust["from"] = t
        world.send(command)
    phases = [c.phase for c in gs.log.phases]
    descend = phases.index(Phase.DESCEND)
    assert phases[descend + 1] == Phase.TRACK
    assert phases[-1] == Phase.LANDED


def test_a_late_burst_of_detections_is_absorbed(scenario):
    world = KinematicWorld(scenario, start_line(scenario), robot_speed_mps=0.5)
    original_advance = world.advance
    held = []

    def bursty_advance(until_t):
        obs = original_advance(until_t)
        if 6.0 < until_t < 7.0:  # the link stalls for a second ...
            held.extend(obs.detections)
            return type(obs)(obs.t, obs.mocap, [], obs.link_ok)
        if held and until_t >= 7.0:  # ... then delivers everything at once
            burst = held + list(obs.detections)
            held.clear()
            return type(obs)(obs.t, obs.mocap, burst, obs.link_ok)
        return obs

    world.advance = bursty_advance
    gs = GroundStation(scenario.ground_station, "predictive")
    fly(world, gs)
    assert gs.phase == Phase.LANDED
    assert landing_errors(world, gs).max() < 0.15


def test_the_braking_cap_counts_tracking_lag_as_the_method_says(scenario):
    paper = GroundStation(scenario.ground_station, "paper").planner
    assert (paper.lag_margin, paper.lag_yield_floor, paper.lag_steady_s) == (0.0, 1.0, 0.0)
    for method in ("predictive", "imm"):
        planner = GroundStation(scenario.ground_station, method).planner
        assert (planner.lag_margin, planner.lag_deadband_m, planner.lag_yield_floor,
                planner.lag_steady_s) == (3.0, 0.075, 0.1, 5.0)
    tuned = scenario.with_overrides(**{"methods.paper.tracking_lag_margin": 1.5,
                                       "methods.paper.tracking_lag_deadband_m": 0.02,
                                       "methods.paper.tracking_lag_yield_floor": 0.5,
                                       "methods.paper.tracking_lag_steady_s": 2.0})
    planner = GroundStation(tuned.ground_station, "paper").planner
    assert (planner.lag_margin, planner.lag_deadband_m, planner.lag_yield_floor,
            planner.lag_steady_s) == (1.5, 0.02, 0.5, 2.0)


def test_at_the_pad_the_lag_margin_never_opens_a_pair(scenario):
    # While the swarm descends onto its slots, the planner is told that a drone's lag may
    # hold a pair's closing but not push it apart (off the pad's edge); elsewhere it may.
    world = KinematicWorld(scenario, start_line(scenario))
    gs = GroundStation(scenario.ground_station, "predictive")
    told = []
    step = gs.planner.step

    def recording_step(*args, **kwargs):
        told.append((gs.phase, kwargs["lag_opens_pairs"]))
        return step(*args, **kwargs)

    gs.planner.step = recording_step
    phases = fly(world, gs)
    assert Phase.DESCEND in phases and world.landed.all()
    assert {opens for phase, opens in told if phase is Phase.DESCEND} == {False}
    assert {opens for phase, opens in told if phase is Phase.TRACK} == {True}


def test_unknown_method_is_refused(scenario):
    with pytest.raises(ValueError, match="unknown method"):
        GroundStation(scenario.ground_station, "magic")


def test_a_descent_starts_only_on_a_fresh_decoded_fix_not_on_flow_carried_poses(scenario):
    """From 1 s to 12 s every pose the leader sends is flow-carried (the decoder found nothing,
    the optical flow carried the outline): the swarm tracks on them but does not start its
    descent until decoded fixes come back. Turn the rule off (an age bound of a day) and it
    descends on the carried poses."""
    from dataclasses import replace

    from tests.mission.kinematic_world import KinematicWorld

    class FlowOnly(KinematicWorld):
        def advance(self, until_t):
            obs = super().advance(until_t)
            carried = [replace(d, predicted=True) if 1.0 < d.t_capture < 12.0 else d
                       for d in obs.detections]
            return replace(obs, detections=carried)

    def first_descent(config) -> float:
        world = FlowOnly(config, start_line(config))
        gs = GroundStation(config.ground_station, "paper")
        fly(world, gs)
        return next(p.t for p in gs.log.phases if p.phase == Phase.DESCEND)

    assert first_descent(scenario) > 12.0
    lax = scenario.with_overrides(**{"mission.descent_fix_max_age_s": 86400.0})
    assert first_descent(lax) < 12.0


def test_a_descent_without_fresh_fixes_climbs_back_before_the_commit(scenario):
    """The decoder finds nothing for 1.5 s from just after the descent begins (the robot has
    left the leader's view): with `fresh_fix_until_commit` the swarm climbs back to the
    tracking height before it reaches the commit height, and descends again on fresh fixes;
    without it the descent goes on, on the prediction alone, and lands."""
    from dataclasses import replace

    class Blind(KinematicWorld):
        window = (np.inf, np.inf)

        def advance(self, until_t):
            obs = super().advance(until_t)
            start, end = self.window
            seen = [d for d in obs.detections if not start < d.t_capture < end]
            return replace(obs, detections=seen)

    def flown(config, window):
        world = Blind(config, start_line(config))
        world.window = window
        gs = GroundStation(config.ground_station, "paper")
        fly(world, gs)
        return gs, world

    gs, _ = flown(scenario, (np.inf, np.inf))
    begun = next(p.t for p in gs.log.phases if p.phase == Phase.DESCEND)
    window = (begun + 0.02, begun + 1.5)
    strict = scenario.with_overrides(**{"methods.paper.fresh_fix_until_commit": True})
    gs, world = flown(strict, window)
    phases = [p.phase for p in gs.log.phases]
    back = next(p for p in gs.log.phases if p.phase == Phase.TRACK and p.t > begun)
    assert back.reason == "no fresh fix before the commit: climbing back"
    assert back.t - window[0] <= strict.mission.descent_fix_max_age_s + 0.05
    assert phases[-2:] == [Phase.DESCEND, Phase.LANDED] and world.landed.all()
    assert gs.log.phases[-2].t > window[1]  # the second descent on fresh fixes
    gs, world = flown(scenario, window)
    assert [p.phase for p in gs.log.phases][-2:] == [Phase.DESCEND, Phase.LANDED]
    assert gs.log.phases[-2].t == begun  # the one descent, finished blind
    # the paper's rule for `paper`; the predictive methods climb back
    assert not scenario.ground_station.methods["paper"].fresh_fix_until_commit
    assert all(scenario.ground_station.methods[m].fresh_fix_until_commit
               for m in ("predictive", "imm"))


def test_a_flat_battery_in_flight_lands_that_drone_and_the_others_land_on_the_pad(scenario):
    """The backend reports follower_3R's battery flat 3 s into the flight (a cflib backend
    does once pm.vbat has stayed under voltage_critical for battery_critical_hold_s): it is
    retired, landed blind and cut; the mission goes on for the others, who land on their
    slots."""
    from dataclasses import replace

    world = KinematicWorld(scenario, start_line(scenario))
    gs = GroundStation(scenario.ground_station, "paper")
    flat = [d.name for d in scenario.drones].index("follower_3R")
    dt = 1.0 / gs.config.mission.control_rate_hz
    t = 0.0
    while not gs.finished and t < 90.0:
        t += dt
        obs = world.advance(t)
        critical = np.zeros(world.n, dtype=bool)
        critical[flat] = t >= 3.0 - 1e-9
        world.send(gs.tick(replace(obs, battery_critical=critical)))
    retirement = gs.health.retirements[flat]
    assert retirement.reason == "battery critical" and retirement.t == pytest.approx(3.0, abs=dt)
    assert gs.phase == Phase.LANDED and gs.finished
    assert world.modes[flat] == Mode.CUT
    assert world.positions[flat, 2] < 0.05, "landed (blind) on the floor, motors cut"
    others = np.arange(world.n) != flat
    assert landing_errors(world, gs)[others].max() < 0.05


@pytest.mark.parametrize("on_course", [True, False])
def test_a_drone_drifting_off_its_slot_at_the_threshold_holds_the_descent_back(scenario,
                                                                                 on_course):
    # A follower 8 cm from its slot (inside the 10 cm landing threshold), drifting at
    # 0.1 m/s relative to it (inside settle_speed_mps): carried on to the touchdown it lands
    # 11 cm off if it drifts away, 5 cm if it drifts back. With settle_on_course the first
    # is not settled; without it (the speed alone judged) both are.
    config = scenario.with_overrides(
        **{"methods.predictive.settle_on_course": on_course}).ground_station
    gs = GroundStation(config, "predictive")
    slots = np.array([[0.0, 0.0], [0.0, 0.28], [0.0, -0.28]])
    gs._goals_xy = slots
    gs._slot_velocities = np.tile([1.0, 0.0, 0.0], (3, 1))
    positions = np.column_stack([slots, np.full(3, config.pad.height_m + 0.2)])
    positions[1, 1] += 0.08
    for drift, settled in ((0.1, not on_course), (-0.1, True)):
        velocities = gs._slot_velocities.copy()
        velocities[1, 1] += drift
        gs._measured_velocities = lambda t, v=velocities: v
        assert gs._within(positions, config.mission.landing_threshold_m)
        assert gs._settled(0.0, positions) is settled


@pytest.mark.parametrize("method", ["paper", "predictive"])
def test_the_floor_over_the_pad_never_drops_below_the_configured_pad(scenario, method):
    # The floor follows the pad as the camera sees it only upward: a seen pad 8 cm low (an
    # estimate that ran off) keeps the floor at the configured pad plus half the tracking
    # height; a pad seen higher than configured raises it.
    from swarmhive.estimation.base import PlatformEstimate

    gs = GroundStation(scenario.ground_station, method)
    gs.phase = Phase.TRACK
    mission, pad_z = gs.config.mission, gs.config.pad.height_m
    margin = mission.floor_share_of_track_height * mission.track_height_above_pad_m

    def seen_at(z):
        return PlatformEstimate(0.0, np.array([0.0, 0.0, z]), np.zeros(3), 0.0, 0.0,
                                np.eye(3) * 1e-4, True, 0.0)

    assert gs._floor_z(seen_at(pad_z - 0.08)) == pytest.approx(pad_z + margin)
    assert gs._floor_z(seen_at(pad_z + 0.05)) == pytest.approx(pad_z + 0.05 + margin)
    gs.phase = Phase.DESCEND
    assert gs._floor_z(seen_at(pad_z)) is None  # landing: no floor
