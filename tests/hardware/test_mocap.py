"""Our motion-capture source on motioncapture's built-in `mock` system."""

from __future__ import annotations

import time

import numpy as np
import pytest

pytest.importorskip("motioncapture")

from swarmhive.hardware.mocap import MocapError, MotionCaptureSource, parse_mocap_spec  # noqa: E402

# mock bodies: name(x, y, z, qw, qx, qy, qz); cf2 is yawed by 90 degrees
BODIES = "cf1(1.0,2.0,0.5,1,0,0,0);cf2(-0.5,0.25,1.5,0.70710678,0,0,0.70710678);wand(0,0,0,1,0,0,0)"


def _frames(source, n, timeout_s=3.0):
    frames, deadline = [], time.monotonic() + timeout_s
    while len(frames) < n and time.monotonic() < deadline:
        time.sleep(0.02)
        frames += source.poll()
    return frames


def test_mock_bodies_map_to_drones_by_name_in_scipy_quaternion_order():
    source = MotionCaptureSource("mock", {"rigid_bodies": BODIES}, ["cf2", "cf1", "cf3"])
    try:
        frames = _frames(source, 5)
        assert len(frames) >= 5
        frame = frames[-1]
        np.testing.assert_allclose(frame.positions[0], [-0.5, 0.25, 1.5], atol=1e-6)
        np.testing.assert_allclose(frame.positions[1], [1.0, 2.0, 0.5], atol=1e-6)
        np.testing.assert_allclose(frame.quaternions[0], [0, 0, 0.70710678, 0.70710678],
                                   atol=1e-6)  # (x, y, z, w)
        np.testing.assert_allclose(frame.quaternions[1], [0, 0, 0, 1], atol=1e-6)
        assert frame.valid.tolist() == [True, True, False], "cf3 is not in the mock"
        assert source.missing_bodies() == ["cf3"]
    finally:
        source.close()


def test_mock_frames_are_stamped_on_arrival_with_our_clock_in_order():
    t0 = time.monotonic()
    source = MotionCaptureSource("mock", {"rigid_bodies": BODIES}, ["cf1"],
                                 clock=lambda: time.monotonic() - t0)
    try:
        frames = _frames(source, 10)
        stamps = np.array([f.t_capture for f in frames])
        assert np.all(np.diff(stamps) > 0)
        # the mock's default period is 10 ms (100 Hz, a Vicon's rate)
        assert np.median(np.diff(stamps)) == pytest.approx(0.01, abs=0.004)
        assert 0.0 < stamps[-1] <= time.monotonic() - t0
    finally:
        source.close()


def test_mocap_spec_and_connection_errors_are_one_line():
    assert parse_mocap_spec("vicon:192.168.1.10") == ("vicon", "192.168.1.10")
    assert parse_mocap_spec("mock") == ("mock", "")
    with pytest.raises(MocapError, match="mocap type 'kinect' unknown"):
        parse_mocap_spec("kinect:1.2.3.4")
