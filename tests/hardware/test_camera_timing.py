"""The camera node's capture stamps: a frame's own time from the camera, mapped onto the
node's clock. The metadata below is the dictionary picamera2's `request.get_metadata()`
returns (libcamera controls: SensorTimestamp in ns of CLOCK_BOOTTIME, ExposureTime in us)."""

from __future__ import annotations

import pytest

from swarmhive.hardware.camera_node import (
    kernel_to_clock,
    picamera2_capture_time,
    v4l2_capture_time,
)

BOOT_NOW_S = 5000.0  # CLOCK_BOOTTIME when the frame is handed over
WALL_NOW_S = 1_700_000_000.25  # the node's clock (time.time()) read beside it


def test_a_kernel_time_keeps_its_age_on_the_node_clock():
    assert kernel_to_clock(4999.96, BOOT_NOW_S, WALL_NOW_S) == pytest.approx(WALL_NOW_S - 0.04)


def test_picamera2_frames_are_stamped_at_mid_exposure_before_their_readout():
    # Readout began 35 ms before the frame reached the node (ISP and queue); 8 ms exposure.
    metadata = {"SensorTimestamp": int((BOOT_NOW_S - 0.035) * 1e9), "ExposureTime": 8000,
                "FrameDuration": 33333, "AnalogueGain": 2.0}
    stamp = picamera2_capture_time(metadata, BOOT_NOW_S, WALL_NOW_S)
    assert stamp == pytest.approx(WALL_NOW_S - 0.035 - 0.004, abs=1e-6)


def test_a_longer_exposure_moves_the_stamp_back_by_half_of_it():
    base = {"SensorTimestamp": int((BOOT_NOW_S - 0.02) * 1e9)}
    short = picamera2_capture_time({**base, "ExposureTime": 2000}, BOOT_NOW_S, WALL_NOW_S)
    long = picamera2_capture_time({**base, "ExposureTime": 20000}, BOOT_NOW_S, WALL_NOW_S)
    assert short is not None and long is not None
    assert short - long == pytest.approx(0.009, abs=1e-6)


@pytest.mark.parametrize("metadata", [{}, {"SensorTimestamp": 0}, {"ExposureTime": 8000},
                                      {"SensorTimestamp": None}])
def test_metadata_without_a_sensor_time_gives_no_stamp(metadata):
    assert picamera2_capture_time(metadata, BOOT_NOW_S, WALL_NOW_S) is None


def test_a_v4l2_buffer_time_is_mapped_from_the_monotonic_clock():
    monotonic_now = 812.5
    stamp = v4l2_capture_time((monotonic_now - 0.045) * 1000.0, monotonic_now, WALL_NOW_S)
    assert stamp == pytest.approx(WALL_NOW_S - 0.045, abs=1e-6)


@pytest.mark.parametrize("position_ms", [0.0, -1.0, 813_000.0, 2_000.0])
def test_a_position_that_is_no_recent_monotonic_time_is_not_a_stamp(position_ms):
    # before the first frame (0), later than now, or 810 s old: not this frame's capture
    assert v4l2_capture_time(position_ms, 812.5, WALL_NOW_S) is None
