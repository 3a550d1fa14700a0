"""The topics only a lab flight has, from the hardware path's snapshots (hardware.telemetry).

    /hardware/telemetry  JSON  swarmhive.Telemetry, 10 Hz: per drone battery, onboard
                               estimate, link up, age, log rate, drops, cflib's link
                               statistics, and the safety state
    /tf                  foxglove.FrameTransforms  world -> <drone name>_onboard: each drone's
                               own estimate, beside its motion-capture frame <drone name>
    /hardware/safety     JSON  swarmhive.SafetyEvent: each safety event (also a Warning on /log)
    /camera/clock        JSON  swarmhive.CameraClock: each new estimate of the camera node's
                               clock offset
    /camera/image, /camera/annotations: the camera node's images and what it found in them

Channels are made on the first message of each, on the flight log's own context, so a
simulated flight's log (and its live view) never lists them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import foxglove
import numpy as np
from foxglove.messages import LogLevel

from swarmhive.logs.flight_log import FlightLog, _numbers
from swarmhive.logs.topics import (
    CAMERA_CLOCK_SCHEMA,
    CAMERA_CLOCK_TOPIC,
    ONBOARD_FRAME_SUFFIX,
    SAFETY_EVENT_SCHEMA,
    SAFETY_TOPIC,
    TELEMETRY_SCHEMA,
    TELEMETRY_TOPIC,
)

if TYPE_CHECKING:
    from swarmhive.hardware.camera_node import CameraFrame
    from swarmhive.hardware.telemetry import HardwareSnapshot, HardwareTelemetry


@dataclass(frozen=True)
class _SentTrack:
    """A detection the camera node sent, as logs.annotations reads a track."""

    tag_id: int
    corners_px: np.ndarray
    predicted: bool
    mode: str


class HardwareTopics:
    """Writes hardware snapshots into `flight_log`."""

    def __init__(self, flight_log: FlightLog) -> None:
        self.flight_log = flight_log
        self._channels: dict[str, foxglove.Channel] = {}

    def _channel(self, topic: str, schema: dict) -> foxglove.Channel:
        if topic not in self._channels:
            self._channels[topic] = foxglove.Channel(topic, schema=schema,
                                                     context=self.flight_log.context)
        return self._channels[topic]

    def log(self, snapshot: HardwareSnapshot) -> None:
        if snapshot.telemetry is not None:
            self.log_telemetry(snapshot.telemetry)
        for t, reason in snapshot.safety_events:
            self.log_safety_event(t, reason)
        for frame in snapshot.camera_frames:
            self.log_camera_frame(frame)
        if snapshot.camera_clock is not None:
            clock = snapshot.camera_clock
            self._channel(CAMERA_CLOCK_TOPIC, CAMERA_CLOCK_SCHEMA).log(
                {"t": float(snapshot.t), **clock.document()},
                log_time=self.flight_log.log_time_ns(snapshot.t))

    def log_telemetry(self, telemetry: HardwareTelemetry) -> None:
        log, t = self.flight_log, telemetry.t
        document = {
            "t": float(t), "drone_names": log.drone_names,
            "battery_v": _numbers(telemetry.battery_v),
            "onboard_position": _numbers(telemetry.onboard_positions),
            "onboard_quaternion": _numbers(telemetry.onboard_quaternions),
            "link_ok": np.asarray(telemetry.link_ok, bool).tolist(),
            "seconds_since_heard": _numbers(telemetry.seconds_since_heard),
            "log_rate_hz": _numbers(telemetry.log_rate_hz),
            "link_drops": np.asarray(telemetry.link_drops, int).tolist(),
            **{key: _numbers(values) for key, values in telemetry.link_stats.items()},
            "safety_state": telemetry.safety_state,
        }
        self._channel(TELEMETRY_TOPIC, TELEMETRY_SCHEMA).log(document,
                                                             log_time=log.log_time_ns(t))
        known = (np.isfinite(telemetry.onboard_positions).all(axis=1)
                 & np.isfinite(telemetry.onboard_quaternions).all(axis=1))
        if known.any():
            frames = [name + ONBOARD_FRAME_SUFFIX
                      for name, k in zip(log.drone_names, known, strict=True) if k]
            log.log_frames(t, frames, telemetry.onboard_positions[known],
                           telemetry.onboard_quaternions[known])

    def log_safety_event(self, t: float, reason: str) -> None:
        self._channel(SAFETY_TOPIC, SAFETY_EVENT_SCHEMA).log(
            {"t": float(t), "reason": reason}, log_time=self.flight_log.log_time_ns(t))
        self.flight_log.log_line(t, "safety", reason, LogLevel.Warning)

    def log_camera_frame(self, frame: CameraFrame) -> None:
        """The node's image and its annotations (the detection it sent with it)."""
        log = self.flight_log
        log.log_camera_jpeg(frame.t_capture, frame.jpeg, (frame.width, frame.height))
        d = frame.detection
        track = None if d is None else _SentTrack(d.tag_id, d.corners_px, d.predicted,
                                                  frame.mode or "full")
        log.log_camera_track(frame.t_capture, track, frame.roi_px)
