"""The pure safety monitor: fence, speed limits, Ctrl-C, watchdogs (no hardware, no clock)."""

from __future__ import annotations

import numpy as np
import pytest

from swarmhive.hardware.safety import SafetyLimits, SafetyMonitor, SafetyState
from swarmhive.mission.interface import Mode, SwarmCommand

LIMITS = SafetyLimits(fence_min_m=(-2.0, -2.0, 0.0), fence_max_m=(2.0, 2.0, 2.0),
                      max_speed_mps=1.0, max_accel_mps2=3.0, mocap_timeout_s=0.3,
                      detection_timeout_s=1.0, link_timeout_s=0.5)


def command(positions, velocities=None, accelerations=None) -> SwarmCommand:
    positions = np.asarray(positions, float)
    n = len(positions)
    return SwarmCommand(0.0, np.full(n, Mode.FULL_STATE), positions,
                        np.zeros((n, 3)) if velocities is None else np.asarray(velocities, float),
                        np.zeros((n, 3)) if accelerations is None else np.asarray(accelerations),
                        np.zeros(n))


def flying_monitor(limits=LIMITS, n=2) -> SafetyMonitor:
    monitor = SafetyMonitor(limits, n)
    monitor.start_flight(0.0)
    return monitor


def test_setpoints_are_clipped_into_the_fence_and_to_the_speed_limits():
    monitor = flying_monitor()
    out = monitor.filter_command(0.1, command([[3.0, 0.0, 1.0], [0.0, -5.0, 2.5]],
                                              velocities=[[3.0, 4.0, 0.0], [0.3, 0.0, 0.0]],
                                              accelerations=[[0.0, 0.0, 6.0], [0, 0, 0]]))
    np.testing.assert_allclose(out.positions, [[2.0, 0.0, 1.0], [0.0, -2.0, 2.0]])
    np.testing.assert_allclose(out.velocities[0], [0.6, 0.8, 0.0], atol=1e-12)  # 1 m/s, same dir
    np.testing.assert_allclose(out.velocities[1], [0.3, 0.0, 0.0])  # under the limit: kept
    np.testing.assert_allclose(out.accelerations[0], [0.0, 0.0, 3.0], atol=1e-12)
    assert monitor.state == SafetyState.NOMINAL, "clip mode clips, it does not land"


def test_setpoint_outside_the_fence_lands_the_swarm_in_land_mode():
    limits = SafetyLimits(**{**LIMITS.__dict__, "breach_action": "land"})
    monitor = flying_monitor(limits)
    monitor.filter_command(0.1, command([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]))
    assert monitor.state == SafetyState.NOMINAL
    monitor.filter_command(0.2, command([[0.0, 0.0, 1.0], [0.0, 2.5, 1.0]]))
    assert monitor.state == SafetyState.LANDING and "geofence" in monitor.reason


def test_drone_measured_outside_the_fence_beyond_the_tolerance_lands_the_swarm():
    monitor = flying_monitor()
    inside_tolerance = np.array([[2.2, 0.0, 1.0], [0.0, 0.0, 1.0]])  # 0.2 m < 0.3 m
    assert monitor.check(0.1, inside_tolerance) == SafetyState.NOMINAL
    monitor.mocap_arrived(0.1)
    outside = np.array([[2.4, 0.0, 1.0], [0.0, 0.0, 1.0]])
    assert monitor.check(0.2, outside) == SafetyState.LANDING


def test_ctrl_c_once_lands_twice_cuts():
    monitor = flying_monitor()
    assert monitor.interrupt(1.0) == SafetyState.LANDING
    assert monitor.interrupt(1.5) == SafetyState.CUT
    assert [reason for _, reason in monitor.events] == [
        "interrupted (Ctrl-C): landing all", "interrupted twice (Ctrl-C): motors cut"]


def test_mocap_silence_beyond_its_bound_lands_but_not_before_takeoff():
    grounded = SafetyMonitor(LIMITS, 2)
    grounded.mocap_arrived(0.0)
    assert grounded.check(10.0) == SafetyState.NOMINAL, "watchdogs sleep until takeoff"
    monitor = flying_monitor()
    monitor.mocap_arrived(1.0)
    monitor.detection_arrived(1.0)
    assert monitor.check(1.29) == SafetyState.NOMINAL
    assert monitor.check(1.31) == SafetyState.LANDING
    assert "motion capture silent" in monitor.reason


def test_detection_silence_lands_only_when_the_camera_stream_is_watched():
    for watched, expected in ((True, SafetyState.LANDING), (False, SafetyState.NOMINAL)):
        monitor = SafetyMonitor(LIMITS, 2, watch_detections=watched)
        monitor.start_flight(0.0)
        for k in range(1, 16):  # mocap keeps arriving at 10 Hz for 1.5 s, the camera never
            monitor.mocap_arrived(0.1 * k)
            monitor.check(0.1 * k)
        assert monitor.state == expected


def test_link_down_longer_than_its_bound_lands_and_a_blip_does_not():
    monitor = flying_monitor()
    for t, ok in ((0.1, [True, True]), (0.2, [True, False]), (0.5, [True, True])):
        monitor.mocap_arrived(t)
        monitor.detection_arrived(t)
        monitor.links(t, np.array(ok))
        assert monitor.check(t) == SafetyState.NOMINAL, "a 0.3 s blip is tolerated"
    for t in (0.6, 0.9, 1.15):
        monitor.mocap_arrived(t)
        monitor.detection_arrived(t)
        monitor.links(t, np.array([False, True]))
        monitor.check(t)
    assert monitor.state == SafetyState.LANDING and "drone 0" in monitor.reason


def test_limits_are_checked_on_construction():
    with pytest.raises(ValueError, match="breach_action"):
        SafetyLimits(breach_action="hover")
    with pytest.raises(ValueError, match="fence_min_m"):
        SafetyLimits(fence_min_m=(0, 0, 0), fence_max_m=(1, 1, 0))


def _streaming(monitor: SafetyMonitor, seconds: float, t: float = 0.0) -> float:
    """Motion capture and the camera arriving at every 10 ms check for `seconds`; the end time."""
    for _ in range(round(seconds / 0.01)):
        t += 0.01
        monitor.mocap_arrived(t)
        monitor.detection_arrived(t)
        monitor.check(t)
    return t


def test_a_stall_of_the_monitor_itself_is_not_motion_capture_silence():
    """Checked every 10 ms, then not for 0.4 s (the process froze): motion capture that was
    streaming until the freeze has not been silent for the monitor's 0.3 s timeout."""
    monitor = flying_monitor()
    t = _streaming(monitor, 0.5)
    t += 0.4  # the freeze
    assert monitor.check(t) == SafetyState.NOMINAL
    monitor.mocap_arrived(t)  # frames read once awake again
    assert monitor.check(t + 0.01) == SafetyState.NOMINAL


def test_motion_capture_silent_while_the_monitor_runs_still_lands_the_swarm():
    monitor = flying_monitor()
    t = _streaming(monitor, 0.5)
    t += 0.4  # a freeze, and then motion capture never comes back
    monitor.check(t)
    for _ in range(40):  # 0.4 s of awake checks without a frame
        t += 0.01
        monitor.detection_arrived(t)
        monitor.check(t)
    assert monitor.state == SafetyState.LANDING and "motion capture silent" in monitor.reason


def test_a_stale_camera_message_does_not_move_its_last_sign_of_life_back():
    """Between two flights nobody polls the camera receiver: the first check of the next
    flight may hand the monitor a message older than its takeoff, which must not count as a
    camera silent since then."""
    monitor = SafetyMonitor(LIMITS, 2)
    monitor.start_flight(20.0)
    monitor.detection_arrived(12.0)  # the receiver's newest stamp, from the last flight
    monitor.mocap_arrived(20.5)
    assert monitor.check(20.5, np.zeros((2, 3))) == SafetyState.NOMINAL
    assert monitor.last_detection_t == 20.0
