"""A frozen ground station is not a silent motion capture (mission.awake_clock, health)."""

import numpy as np

from swarmhive.config import HealthSpec
from swarmhive.mission.awake_clock import AwakeClock
from swarmhive.mission.health import SwarmHealth


def test_gaps_longer_than_the_bound_count_as_the_bound():
    clock = AwakeClock(max_gap_s=0.1)
    for t in (0.0, 0.02, 0.04, 0.54, 0.56):  # a 0.5 s stall between 0.04 and 0.54
        clock.tick(t)
    assert clock.frozen_s == 0.4
    assert clock.silence(0.56, 0.04) == 0.12  # 0.52 s of wall time, 0.12 s awake
    assert abs(clock.silence(0.56, 0.02) - 0.14) < 1e-12


def test_a_stall_is_charged_to_what_was_captured_before_it_not_after():
    clock = AwakeClock(max_gap_s=0.1)
    for t in (0.0, 0.02, 0.04, 0.54):  # stalled from 0.04; frozen 0.14 .. 0.54
        clock.tick(t)
    # captured just after the last check before the stall, read on waking: 0.1 s awake
    assert abs(clock.silence(0.54, 0.041) - 0.099) < 1e-12
    # captured while it was frozen: no awake time has passed since
    assert clock.silence(0.54, 0.3) == 0.0
    # arrays as scalars, and a stream never seen is silent for ever
    since = np.array([0.02, 0.041, 0.3, -np.inf])
    expected = [clock.silence(0.54, s) for s in since[:3]]
    assert np.allclose(clock.silence(0.54, since)[:3], expected)
    assert clock.silence(0.54, since)[3] == np.inf


def _health_after(gap_s: float, unseen_after_s: float) -> list[int]:
    """Three drones seen at every 20 ms tick up to 1 s; then the ground station is frozen for
    `gap_s`, and drone 2 is seen no more for `unseen_after_s` of ticks after it wakes."""
    health = SwarmHealth(3, HealthSpec())
    positions = np.zeros((3, 3))
    retired: list[int] = []
    last_seen = np.zeros(3)
    t = 0.0
    for _ in range(50):
        t += 0.02
        last_seen[:] = t
        retired += health.update(t, last_seen.copy(), positions, None, np.ones(3, bool))
    t += gap_s
    end = t + unseen_after_s
    while t <= end:
        last_seen[:2] = t
        retired += health.update(t, last_seen.copy(), positions, None, np.ones(3, bool))
        t += 0.02
    return retired


def test_a_ground_station_stall_does_not_retire_drones_whose_frames_are_late():
    # Frozen 0.4 s (> mocap_stale_s = 0.3 s); drone 2's frames resume 0.1 s after it wakes.
    assert _health_after(gap_s=0.4, unseen_after_s=0.08) == []


def test_a_frame_captured_before_a_stall_and_read_after_it_does_not_retire_the_swarm():
    # Seen in SITL under load: the ground station froze 0.42 s; on waking, its first tick read
    # only the frame captured 1 ms after its last tick (ZeroMQ's I/O thread had been frozen
    # too, the backlog came a tick later). That frame was not stale: it predates the stall.
    health = SwarmHealth(3, HealthSpec())
    positions, watch = np.zeros((3, 3)), np.ones(3, bool)
    retired: list[int] = []
    t = 0.0
    for _ in range(50):
        t += 0.02
        retired += health.update(t, np.full(3, t - 0.01), positions, None, watch)
    captured_before_stall = t + 0.001
    t += 0.42
    retired += health.update(t, np.full(3, captured_before_stall), positions, None, watch)
    t += 0.02
    retired += health.update(t, np.full(3, t - 0.01), positions, None, watch)
    assert retired == []


def test_a_drone_unseen_while_the_ground_station_runs_is_retired():
    assert _health_after(gap_s=0.02, unseen_after_s=0.4) == [2]
    assert _health_after(gap_s=0.4, unseen_after_s=0.4) == [2]
