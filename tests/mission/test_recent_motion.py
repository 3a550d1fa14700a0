"""The check a descent begins on (mission.recent_motion): the platform's last half second
against what the estimate foresaw, on its own and in the ground station (kinematic world)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.estimation import PlatformEstimate, PlatformMeasurement
from swarmhive.mission.ground_station import GroundStation
from swarmhive.mission.phases import Phase
from swarmhive.mission.recent_motion import RecentMotion
from tests.mission.kinematic_world import KinematicWorld, start_line

DT = 0.02  # the ground station's tick


def estimate(t, position, velocity, yaw_rate=0.0):
    return PlatformEstimate(t, np.append(position, 0.0), np.append(velocity, 0.0), 0.0,
                            yaw_rate, np.eye(3) * 1e-4, True, 0.0)


def fix(t, position):
    return PlatformMeasurement(t, np.append(position, 0.0), 0.0)


def fly(check, truth, estimated, until_s):
    """Feed `check` a fix of `truth(t)` every other tick and `estimated(t)` as the estimate
    (the filter's view); the ticks at which it called the motion steady."""
    steady = []
    for k in range(1, int(until_s / DT) + 1):
        t = k * DT
        fixes = [fix(t - 0.01, truth(t - 0.01))] if k % 2 == 0 else []
        check.record(t, fixes, lambda t=t: estimated(t))
        if check.steady(t):
            steady.append(t)
    return steady


def line(t):
    return np.array([1.0 * t, 0.0])


def test_a_robot_driving_on_as_foreseen_is_steady_once_a_window_has_passed():
    check = RecentMotion(0.5, 0.03, 2)
    steady = fly(check, line, lambda t: estimate(t, line(t), [1.0, 0.0]), 2.0)
    assert steady and steady[0] == pytest.approx(0.5 + DT, abs=DT)  # a window's references
    assert len(steady) == len(np.arange(steady[0], 2.0 + 1e-9, DT))  # and every tick after


def test_a_circling_robot_is_foreseen_on_its_turn_not_on_a_straight_line():
    """1 m/s on a 1 m circle: in 0.5 s the pad leaves the tangent by 12 cm; the coordinated turn
    the estimate predicts with follows it."""
    def circle(t):
        return np.array([math.sin(t), 1.0 - math.cos(t)])

    def tangent(t):
        return np.array([math.cos(t), math.sin(t)])

    turning = fly(RecentMotion(0.5, 0.03, 2), circle,
                  lambda t: estimate(t, circle(t), tangent(t), yaw_rate=1.0), 3.0)
    straight = fly(RecentMotion(0.5, 0.03, 2), circle,
                   lambda t: estimate(t, circle(t), tangent(t), yaw_rate=0.0), 3.0)
    assert len(turning) > 100 and straight == []


def braking(t, t_brake=1.0, accel=2.0):
    """1 m/s along x, braking at `accel` from t_brake to a stop."""
    if t <= t_brake:
        return np.array([t, 0.0])
    dt = min(t - t_brake, 1.0 / accel)
    return np.array([t_brake + dt - 0.5 * accel * dt * dt, 0.0])


def test_a_robot_that_brakes_is_not_steady_until_its_stop_has_lasted_a_window():
    # The estimate lags the brake as a filter does: it keeps the old speed for 0.2 s.
    def lagging(t):
        seen = max(t - 0.2, 0.0)
        velocity = (braking(seen + 1e-3) - braking(seen)) / 1e-3
        return estimate(t, braking(t), velocity)

    steady = fly(RecentMotion(0.5, 0.03, 2), braking, lagging, 4.0)
    # 3 cm behind the foreseen line 0.17 s into the brake, the second such fix 0.04 s later.
    assert any(t < 1.0 for t in steady) and max(t for t in steady if t < 1.5) < 1.25
    # The brake ends at 1.5 s; the estimate stands still from 1.7 s, a window later: steady.
    again = [t for t in steady if t > 1.25]
    assert again[0] == pytest.approx(1.7 + 0.5, abs=0.1)
    assert len(again) == len(np.arange(again[0], 4.0 + 1e-9, DT))


def test_no_reference_old_enough_or_no_fix_since_is_not_steady():
    check = RecentMotion(0.5, 0.03, 2)
    for k in range(1, 20):  # 0.38 s of track: younger than the window
        t = k * DT
        check.record(t, [fix(t, line(t))], lambda t=t: estimate(t, line(t), [1.0, 0.0]))
    assert not check.steady(19 * DT)
    blind = RecentMotion(0.5, 0.03, 2)
    for k in range(1, 60):  # references, but no fix at all
        t = k * DT
        blind.record(t, [], lambda t=t: estimate(t, line(t), [1.0, 0.0]))
    assert not blind.steady(59 * DT)


class BrakingWorld(KinematicWorld):
    """The kinematic world's robot, braking at 2 m/s^2 to a stop from `t_brake`."""

    def __init__(self, *args, t_brake: float, **kwargs):
        super().__init__(*args, **kwargs)
        self.t_brake = t_brake

    def platform_position(self, t: float) -> np.ndarray:
        x, _ = braking(t, self.t_brake) if t > self.t_brake else (self.speed * t, 0.0)
        return np.array([x, 0.0, self.scenario.pad.height_m])


def descent_start(scenario, t_brake=None, must_land=True):
    gs = GroundStation(scenario.ground_station, "predictive")
    start = start_line(scenario)
    world = (KinematicWorld(scenario, start, robot_speed_mps=1.0) if t_brake is None
             else BrakingWorld(scenario, start, robot_speed_mps=1.0, t_brake=t_brake))
    t = 0.0
    while not gs.finished and t < 60.0:
        t += DT
        world.send(gs.tick(world.advance(t)))
    assert gs.phase == Phase.LANDED or not must_land
    return next(c.t for c in gs.log.phases if c.phase == Phase.DESCEND)


def test_a_descent_waits_for_a_robot_that_brakes_as_it_would_begin():
    scenario = load_scenario()
    t_brake = descent_start(scenario) - 0.4  # the brake begins as the descent would
    stopped = t_brake + 0.5
    assert descent_start(scenario, t_brake) >= stopped + 0.5  # its stop foreseen for a window
    # Without the check the descent begins in the brake, on the speed the robot had.
    # (The brake then takes the tag out of view, and fresh_fix_until_commit climbs the swarm
    # back from that descent: whether it lands is not this test's.)
    unchecked = scenario.with_overrides(**{"methods.predictive.steady_before_descent_s": None})
    assert descent_start(unchecked, t_brake, must_land=False) < stopped + 0.5
