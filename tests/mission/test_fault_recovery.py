"""Where the ground station lands a drone it has given up (mission.health), and where it has
the others avoid it: a deaf drone straight below its last setpoint (its own failsafe), a drone
retired over a moving pad only once the robot has passed."""

import numpy as np
import pytest

from swarmhive.config import HealthSpec
from swarmhive.mission.health import SwarmHealth
from swarmhive.mission.interface import Mode, SwarmCommand

SPEC = HealthSpec()
BLIND_DESCENT_MPS = SPEC.blind_descent_mps
BLIND_PASS_MARGIN_S = SPEC.blind_pass_margin_s
LINK_FAILSAFE_S = SPEC.link_failsafe_s


def test_link_lost_drone_is_avoided_straight_below_its_last_setpoint():
    """Its own failsafe lands it from the setpoint it holds, even over the robot's rim: the
    ground station must not plan it (and have the others avoid it) moving out of the disc."""
    health = SwarmHealth(3, SPEC, keep_out_m=0.8, pad_safe_m=0.2)
    positions = np.array([[0.0, 0.0, 1.0], [0.0, 0.3, 1.0], [0.45, -0.2, 1.0]])  # 2: rim
    health.override(SwarmCommand(0.0, np.full(3, Mode.FULL_STATE), positions, np.zeros((3, 3)),
                                 np.zeros((3, 3)), np.zeros(3)), np.zeros(3))
    link = np.array([True, True, False])
    seen = np.zeros(3)
    assert health.update(0.0, seen, positions, link, np.ones(3, bool), np.zeros(2)) == []
    assert health.update(LINK_FAILSAFE_S, seen + LINK_FAILSAFE_S, positions, link,
                         np.ones(3, bool), np.zeros(2)) == [2]
    retirement = health.retirements[2]
    assert retirement.reason == "radio link lost" and retirement.move_s == 0.0
    assert np.allclose(retirement.spot, positions[2, :2])
    later = health.believed_positions(LINK_FAILSAFE_S + 1.0, positions)[2]
    assert later == pytest.approx([0.45, -0.2, 1.0 - BLIND_DESCENT_MPS], abs=1e-9)


def test_retired_drone_over_a_moving_pad_hovers_until_the_robot_has_passed():
    """Landing blind in place over a pad moving at 0.5 m/s put the drone on the rim (it tipped
    over): it holds its height until the robot's disc has left its spot, then descends."""
    keep_out = 0.8
    health = SwarmHealth(3, SPEC, keep_out_m=keep_out, pad_safe_m=0.2)
    seen = np.array([1.0, 1.0, 0.0])  # drone 2's mocap went stale
    positions = np.array([[0.0, 0.0, 1.0], [0.0, 0.3, 1.0], [0.1, -0.3, 1.0]])
    pad, velocity = np.array([0.0, 0.0]), np.array([0.5, 0.0])
    assert health.update(1.0, seen, positions, None, np.ones(3, bool), pad, velocity) == [2]
    retirement = health.retirements[2]
    # |(0.1, -0.3) - (0.5 t, 0)| = 0.8 when the robot has gone on: t = 1.68 s.
    passed = (0.1 + np.sqrt(keep_out**2 - 0.3**2)) / 0.5
    assert retirement.move_s == pytest.approx(passed + BLIND_PASS_MARGIN_S, abs=1e-6)
    assert np.allclose(retirement.spot, positions[2, :2])  # in place: no sideways move
    hovering = health.believed_positions(1.0 + passed, positions)[2]
    assert hovering == pytest.approx(positions[2], abs=1e-9)
    # The robot's disc, carried on, is clear of the spot when the descent starts.
    start_s = 1.0 + retirement.move_s
    assert np.hypot(*(positions[2, :2] - (pad + velocity * (start_s - 1.0)))) > keep_out
    assert health.believed_positions(start_s + 1.0, positions)[2, 2] == pytest.approx(0.7)


def test_retired_drone_over_a_static_pad_lands_in_place_at_once():
    health = SwarmHealth(3, SPEC, keep_out_m=0.8, pad_safe_m=0.2)
    positions = np.array([[0.0, 0.0, 1.0], [0.0, 0.3, 1.0], [0.1, -0.1, 1.0]])
    health.update(1.0, np.array([1.0, 1.0, 0.0]), positions, None, np.ones(3, bool),
                  np.zeros(2), np.zeros(2))
    assert health.retirements[2].move_s == 0.0


def _frames(paths, t0=0.0, dt=0.01, hidden=()):
    """MocapFrames of drones flying `paths` (list over time of (N,3)); `hidden` frame indices
    carry no valid sample (a dropout)."""
    from swarmhive.mission.interface import MocapFrame
    frames = []
    for k, p in enumerate(paths):
        n = len(p)
        valid = np.full(n, k not in hidden)
        frames.append(MocapFrame(t0 + k * dt, np.array(p, float), np.tile([0, 0, 0, 1.0], (n, 1)),
                                 valid))
    return frames


def test_a_swapped_pair_reappearing_after_a_dropout_is_rejected_but_real_flight_is_not():
    """Two drones 0.28 m apart fly +x at 1.2 m/s; a 0.2 s dropout hides them, and they come
    back with their rows exchanged. 0.28 m in 0.2 s is within the 4 m/s jump gate, but a
    sideways step their velocities could not have made: the kinematic gate rejects it.
    The same flight unswapped, and a hard 3.6 m/s^2 turn, pass."""
    def path(k, swap=False):
        x = 1.2 * 0.01 * k
        rows = [[x, 0.0, 1.0], [x, 0.28, 1.0]]
        return rows[::-1] if swap else rows

    hidden = range(20, 40)
    for swap, expect in ((False, 0), (True, 2)):
        health = SwarmHealth(2, SPEC, keep_out_m=1.0, pad_safe_m=0.3)
        for frame in _frames([path(k, swap and k >= 40) for k in range(60)], hidden=hidden):
            health.screen(frame, np.ones(2, bool))
        if expect:
            assert health.mocap_rejected >= expect  # both rows, at their reappearance
        else:
            assert health.mocap_rejected == 0
    turning = SwarmHealth(1, SPEC, keep_out_m=1.0, pad_safe_m=0.3)
    t = np.arange(200) * 0.01  # a 1 m/s drone turning on a 0.28 m radius: 3.6 m/s^2
    circle = [[[0.28 * np.sin(ti / 0.28), 0.28 * (1 - np.cos(ti / 0.28)), 1.0]] for ti in t]
    for frame in _frames(circle, hidden=range(100, 120)):
        turning.screen(frame, np.ones(1, bool))
    assert turning.mocap_rejected == 0
