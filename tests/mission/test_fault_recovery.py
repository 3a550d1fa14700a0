"""Where the ground station lands a drone it has given up (mission.health), and where it has
the others avoid it: a deaf drone where motion capture sees it (whatever its firmware does),
or, unseen, straight below its last setpoint; a drone retired over a moving pad only once the
robot has passed."""

import numpy as np
import pytest

from swarmhive.config import HealthSpec
from swarmhive.mission.health import SwarmHealth
from swarmhive.mission.interface import MocapFrame, Mode, SwarmCommand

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


def test_deaf_drone_seen_by_motion_capture_is_avoided_where_it_is_and_down_once_resting():
    """A stock Crazyflie without its link levels out and coasts, then its motors stop and it
    falls. The ground station assumes none of that: it watches. The drone is an obstacle where
    motion capture puts it (not on a modelled descent), it is not down while it hovers still
    in the air, and it is down once it has rested on the floor for blind_settle_s."""
    health = SwarmHealth(3, SPEC, keep_out_m=0.8, pad_safe_m=0.2, surfaces_z=(0.7,))
    link = np.array([True, True, False])
    quaternions = np.tile([0.0, 0.0, 0.0, 1.0], (3, 1))
    floor = np.zeros(3)

    def tick(t: float, positions: np.ndarray) -> None:
        health.screen(MocapFrame(t, positions, quaternions, np.ones(3, bool)))
        health.update(t, np.full(3, t), positions, link, np.ones(3, bool))

    def where(t: float) -> np.ndarray:
        """Drone 2 drifts at 0.3 m/s at 1 m until 2.5 s, hovers still until 3.5 s, falls (1 m
        in 0.45 s) and rests on the floor."""
        x = -1.0 + 0.3 * min(t, 2.5)
        z = 1.0 if t < 3.5 else max(0.0, 1.0 - 0.5 * 9.81 * (t - 3.5) ** 2)
        return np.array([[0.0, 0.0, 1.0], [0.0, 0.3, 1.0], [x, -0.5, z]])

    ts = np.arange(0.0, 7.0, 0.01)
    for t in ts[ts < LINK_FAILSAFE_S + 0.005]:
        tick(float(t), where(float(t)))
    assert 2 in health.retirements and health.retirements[2].reason == "radio link lost"
    for t in ts[ts >= LINK_FAILSAFE_S + 0.005]:
        t = float(t)
        positions = where(t)
        tick(t, positions)
        believed = health.believed_positions(t, positions)
        assert np.allclose(believed[2], positions[2]), f"t={t:.2f}: not where it is seen"
        down = health.all_down(t, floor, positions)
        if t < 3.5 + 0.45 + SPEC.blind_settle_s - 0.05:
            assert not down, f"t={t:.2f}: down while still in the air or just landed"
    assert down, "resting on the floor for blind_settle_s: down"
    # Lost by motion capture too: the blind model stands in (its last setpoint, descending).
    late = 7.0 + SPEC.mocap_stale_s + 0.1
    health.update(late, np.full(3, 7.0), where(7.0), link, np.ones(3, bool))
    assert not np.allclose(health.believed_positions(late, where(7.0))[2], where(7.0)[2])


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


@pytest.mark.parametrize("drone_xy, pad_velocity", [
    ((0.1, -0.3), (0.5, 0.0)),  # over a moving pad: hovers until it has passed, then descends
    ((0.5, -0.2), (0.0, 0.0)),  # inside the keep-out beside a standing pad: moves out first
    ((0.1, -0.1), (0.0, 0.0)),  # over a standing pad: lands in place
])
def test_an_unseen_retired_drone_moves_for_the_braking_cap_as_it_is_believed_to(drone_xy,
                                                                                 pad_velocity):
    """Its motion capture lost, what its history reads (here a drone carried off at 1.5 m/s)
    is not its motion: the planner is told the velocity of the blind landing, the rate of
    change of believed_positions, while the drones still seen keep their measured one."""
    health = SwarmHealth(3, SPEC, keep_out_m=0.8, pad_safe_m=0.2)
    positions = np.array([[0.0, 0.0, 1.0], [0.0, 0.3, 1.0], [*drone_xy, 1.0]])
    health.update(1.0, np.array([1.0, 1.0, 0.0]), positions, None, np.ones(3, bool),
                  np.zeros(2), np.array(pad_velocity))
    assert 2 in health.retirements
    measured = np.array([[0.2, 0.0, 0.0], [0.2, 0.0, 0.0], [1.5, 0.0, 0.0]])
    assert health.believed_velocities(1.5, None) is None
    h, moved = 1e-4, False
    for t in np.arange(1.01, 6.0, 0.05):
        believed = health.believed_velocities(t, measured)
        np.testing.assert_array_equal(believed[:2], measured[:2])
        rate = (health.believed_positions(t + h, positions)[2]
                - health.believed_positions(t - h, positions)[2]) / (2 * h)
        np.testing.assert_allclose(believed[2], rate, atol=1e-6, err_msg=f"t={t:.2f}")
        moved |= bool(np.any(rate != 0.0))
    assert moved  # it did descend (or move) within the window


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
