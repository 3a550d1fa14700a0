"""The predictive method's approach in an opened formation, and its coasting on the platform
prediction while the tag is lost, in the kinematic world (tests/mission/kinematic_world.py)."""

from __future__ import annotations

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.phases import Phase
from tests.mission.kinematic_world import KinematicWorld, start_line


def fly_recording(world, gs, max_t=60.0):
    """Fly; per tick (t, phase, leader distance to its goal, goals (N,3))."""
    dt = 1.0 / gs.config.mission.control_rate_hz
    t, trace = 0.0, []
    while not gs.finished and t < max_t:
        t += dt
        world.send(gs.tick(world.advance(t)))
        if gs.goals is not None:
            far = float(np.linalg.norm(world.positions[gs.leader, :2] - gs.goals[gs.leader, :2]))
            trace.append((t, gs.phase, far, gs.goals.copy()))
    return trace


def follower_spread(goals, gs):
    """Largest follower-goal distance from the leader's goal, over the pad slot's own (m/m)."""
    offsets = np.linalg.norm(goals[:, :2] - goals[gs.leader, :2], axis=1)
    slots = np.linalg.norm(gs.formation.slots - gs.formation.slots[gs.leader], axis=1)
    followers = np.arange(gs.n) != gs.leader
    return float(np.max(offsets[followers] / slots[followers]))


def test_the_formation_opens_on_the_approach_and_closes_to_the_pad_slots_on_arrival():
    scenario = load_scenario()
    world = KinematicWorld(scenario, start_line(scenario, distance_m=4.0), robot_speed_mps=1.0)
    gs = GroundStation(scenario.ground_station, "predictive")
    trace = fly_recording(world, gs)
    spread = scenario.methods["predictive"].approach_spread
    far = [follower_spread(g, gs) for _, phase, d, g in trace if phase == Phase.TRACK and d > 1.5]
    descent = [follower_spread(g, gs) for _, phase, _, g in trace if phase == Phase.DESCEND]
    assert far and np.allclose(far, 1.0 + spread, rtol=1e-6)
    assert descent and np.allclose(descent, 1.0, rtol=1e-6)
    assert gs.phase == Phase.LANDED
    paper = GroundStation(scenario.ground_station, "paper")  # the paper's fixed slots throughout
    paper_trace = fly_recording(KinematicWorld(scenario, start_line(scenario, distance_m=4.0),
                                               robot_speed_mps=1.0), paper)
    assert all(follower_spread(g, paper) == pytest.approx(1.0)
               for _, phase, _, g in paper_trace if phase == Phase.TRACK)


@pytest.mark.parametrize("method", ["paper", "predictive"])
def test_while_the_tag_is_lost_only_the_predictive_method_follows_the_predicted_platform(method):
    scenario = load_scenario()

    def occluded(t):  # lost for 2 s in the middle of the chase
        return 5.0 < t < 7.0

    world = KinematicWorld(scenario, start_line(scenario, distance_m=3.0), occluded=occluded,
                           robot_speed_mps=1.0)
    gs = GroundStation(scenario.ground_station, method)
    trace = fly_recording(world, gs)
    hold = [(t, g[gs.leader]) for t, phase, _, g in trace if phase == Phase.HOLD]
    assert len(hold) > 10
    (t0, g0), (t1, g1) = hold[0], hold[-1]
    moved = (g1[0] - g0[0]) / (t1 - t0)  # m/s along the robot's line
    if method == "predictive":
        assert moved == pytest.approx(1.0, abs=0.15)  # kept pace with the unseen robot
        # ...in the opened formation: away from the pad, the pad's layout is too tight.
        opened = 1.0 + scenario.methods[method].approach_spread
        assert all(follower_spread(g, gs) == pytest.approx(opened)
                   for _, phase, _, g in trace if phase == Phase.HOLD)
    else:
        assert moved == pytest.approx(0.0, abs=1e-9)  # the paper holds where it was
    assert gs.phase == Phase.LANDED


def test_a_stale_track_neither_starts_nor_continues_a_descent():
    """Confidence is judged on the estimate predicted to now: once the fixes stop, its
    covariance grows, and the predictive method neither descends on it nor keeps descending."""
    scenario = load_scenario()
    first = GroundStation(scenario.ground_station, "predictive")
    fly_recording(KinematicWorld(scenario, start_line(scenario), robot_speed_mps=1.0), first)
    t_descend = next(c.t for c in first.log.phases if c.phase == Phase.DESCEND)

    def occluded(t):  # the tag vanishes just before the descent would have begun
        return t_descend - 0.3 < t < t_descend + 0.7

    gs = GroundStation(scenario.ground_station, "predictive")
    world = KinematicWorld(scenario, start_line(scenario), occluded=occluded,
                           robot_speed_mps=1.0)
    trace = fly_recording(world, gs)
    stale = [phase for t, phase, _, _ in trace if t_descend < t < t_descend + 0.7]
    assert Phase.DESCEND not in stale
    assert gs.phase == Phase.LANDED  # it descends once the tag is back


def test_the_formation_closes_up_only_once_the_swarm_moves_with_the_pad():
    """A leader at its slot while the swarm still closes on the pad at speed keeps the
    formation open (method.approach_settle_s): the pad's layout leaves 9 cm between bodies,
    less than a drone's tracking error while it brakes from 2 m/s. Closed again for the
    descent, which starts only once every drone moves with its slot."""
    scenario = load_scenario()
    method = scenario.methods["predictive"]
    world = KinematicWorld(scenario, start_line(scenario, distance_m=4.0), robot_speed_mps=1.0)
    gs = GroundStation(scenario.ground_station, "predictive")
    dt = 1.0 / gs.config.mission.control_rate_hz
    t, before, rows = 0.0, world.positions.copy(), []
    while not gs.finished and t < 60.0:
        t += dt
        world.send(gs.tick(world.advance(t)))
        relative = (world.positions - before)[:, :2] / dt - [1.0, 0.0]  # the pad: 1 m/s, +x
        before = world.positions.copy()
        if gs.goals is not None and gs.phase in (Phase.TRACK, Phase.DESCEND):
            far = float(np.linalg.norm(world.positions[gs.leader, :2]
                                       - gs.goals[gs.leader, :2]))
            fastest = float(np.linalg.norm(relative, axis=1).max())
            rows.append((gs.phase, far, fastest, follower_spread(gs.goals, gs)))
    # The spread the leader's distance alone gives (the arrival's linear closing), and the one
    # that also counts the swarm's speed relative to the pad (velocities here from the world's
    # positions, the ground station's from motion capture: a few cm/s apart while braking).
    threshold = gs.config.mission.landing_threshold_m

    def spread_for(reach_m):
        reach = (reach_m - threshold) / method.approach_spread_range_m
        return 1.0 + method.approach_spread * float(np.clip(reach, 0.0, 1.0))

    track = [(far, fastest, spread) for phase, far, fastest, spread in rows
             if phase == Phase.TRACK]
    catching_up = [far + method.approach_settle_s * max(fastest - method.settle_speed_mps, 0.0)
                   for far, fastest, _ in track]
    assert np.allclose([spread for *_, spread in track],
                       [spread_for(reach) for reach in catching_up], atol=0.1)
    wider = [spread_for(reach) - spread_for(far)
             for (far, _, _), reach in zip(track, catching_up, strict=True)]
    assert max(wider) > 0.5  # the leader near its slot while the swarm still closed at speed
    descent = [spread for phase, _, _, spread in rows if phase == Phase.DESCEND]
    assert descent and np.allclose(descent, 1.0, rtol=1e-6)
    assert gs.phase == Phase.LANDED
