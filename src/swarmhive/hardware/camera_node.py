"""The leader's camera node (on its Raspberry Pi) and the ground station's receiver.

Node: grab a frame (picamera2 where installed, else an OpenCV capture device, or a video file
to replay a recorded or rendered flight), run the vision pipeline (`LeaderTracker.process`),
and publish one JSON message per processed frame on a ZeroMQ PUB socket:

    {"v": 2, "frame": int, "t_capture": float, "t_sent": float, "detected": bool,
     "clock_port": int, "roi_px": [4] or null,
     "tag_id": int, "mode": str, "position_m": [3], "rotation": [[3]x3], "corners_px": [[2]x4],
     "predicted": bool, "decision_margin": float}      (tag fields only when detected)

Every `frame_every`-th frame (`swarmhive camera-node --frame-every`, 0: none) also carries the
grey image as JPEG, a second part of the same ZeroMQ message with "image": {"format": "jpeg",
"width", "height"} in the first: for the flight log's /camera/image. At most
MAX_FRAME_RATE_HZ of them, and a JPEG over MAX_JPEG_BYTES is not sent (a frame of noise), so
the images never take the link from the detections.

Times are the node's own clock (time.time() on the Pi, s). The ground station maps them onto
its clock with the offset it measures against the node's clock server (`hardware.clock_sync`,
a two-way exchange on `clock_port`, announced in every message), so the two machines need not
be synced.
`t_capture` is the frame's mid-exposure where the camera says when it exposed it: picamera2's
SensorTimestamp and ExposureTime (`picamera2_capture_time`), OpenCV's V4L2 buffer time
(`v4l2_capture_time`); else the time the frame was read, later by readout, ISP and queueing.
A frame without a detection is still sent (a heartbeat), so the ground station can tell a
dead stream from a tag out of view. PUB drops messages for a slow subscriber rather than
queueing them, which is what a control loop wants: the newest detection, not a backlog.

Receiver: a SUB socket polled without blocking; each message becomes a
`mission.interface.TagDetection` with `t_arrival` stamped on receipt, both times converted to
the backend's clock; frames with an image are kept (`take_frames`) for the flight log.
Until the first clock exchange has completed (milliseconds after the first message) a
detection cannot be placed in time: the messages wait, and are handed over once it has.
"""

from __future__ import annotations

import json
import logging
import re
import time
from collections import deque
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from swarmhive.hardware.clock_sync import ClockClient, ClockOffset, ClockServer
from swarmhive.hardware.zmq_inbox import drain
from swarmhive.mission.interface import TagDetection

_log = logging.getLogger(__name__)

DEFAULT_ADDRESS = "tcp://*:5556"
MESSAGE_VERSION = 2
DEFAULT_FRAME_EVERY = 3  # 30 fps -> 10 images a second, as a simulated flight logs them
MAX_FRAME_RATE_HZ = 10.0  # images sent, whatever --frame-every says
MAX_JPEG_BYTES = 200_000  # a 640x480 grey frame at quality 80 is 30-60 kB
JPEG_QUALITY = 80
KEPT_FRAMES = 30  # images the receiver holds for a flight log that reads them late


class CameraError(RuntimeError):
    """The camera or video file could not be opened (one line)."""


def kernel_to_clock(t_kernel_s: float, kernel_now_s: float, clock_now_s: float) -> float:
    """A time on a kernel clock (CLOCK_BOOTTIME, CLOCK_MONOTONIC) on the node's clock, from
    both clocks read side by side now: `t_kernel_s` was `kernel_now_s - t_kernel_s` ago."""
    return clock_now_s - (kernel_now_s - t_kernel_s)


def picamera2_capture_time(metadata: Mapping[str, Any], boottime_now_s: float,
                           clock_now_s: float) -> float | None:
    """Mid-exposure of a picamera2 frame on the node's clock, from its request's metadata, or
    None where it has no SensorTimestamp.

    SensorTimestamp (ns, CLOCK_BOOTTIME) is when the Pi's CSI-2 receiver saw the frame start,
    the first row's readout, which ends that row's exposure; ExposureTime (us) is how long
    it was exposed. Rows of a rolling shutter are exposed one after another: this is the first
    row's mid-exposure (the tag's row is later by its share of the readout, a few ms)."""
    sensor_ns = metadata.get("SensorTimestamp")
    if not isinstance(sensor_ns, int | float) or sensor_ns <= 0:
        return None
    exposure_us = metadata.get("ExposureTime")
    exposure_s = 1e-6 * exposure_us if isinstance(exposure_us, int | float) else 0.0
    return kernel_to_clock(1e-9 * sensor_ns - 0.5 * exposure_s, boottime_now_s, clock_now_s)


def v4l2_capture_time(position_ms: float, monotonic_now_s: float, clock_now_s: float,
                      max_age_s: float = 1.0) -> float | None:
    """An OpenCV V4L2 frame's buffer time on the node's clock, or None where it is none.

    On OpenCV's V4L2 backend CAP_PROP_POS_MSEC is the driver's buffer timestamp (CLOCK_MONOTONIC,
    ms); the driver says whether it marks the exposure's start or the frame's end (UVC cameras
    differ), so it is used as it is. 0 (before the first frame) or a time not within
    `max_age_s` before now (another clock) is not a capture time."""
    age_s = monotonic_now_s - 1e-3 * position_ms
    if position_ms <= 0 or not 0.0 <= age_s <= max_age_s:
        return None
    return clock_now_s - age_s


_OPENCV_LOG_LEVEL_ERROR = 2  # cv::utils::logging::LOG_LEVEL_ERROR, the same in both APIs


def _opencv_logging(cv2):
    """OpenCV's log-level functions: `cv2.utils.logging` (4.13 on), else the top-level
    `cv2.setLogLevel` / `getLogLevel` of the releases before (the floor, 4.8, has only
    these)."""
    return getattr(cv2.utils, "logging", None) or cv2


def opencv_frames(source: int | str, realtime: bool = True, fps: float | None = None,
                  clock: Callable[[], float] = time.time,
                  monotonic: Callable[[], float] = time.monotonic
                  ) -> Iterator[tuple[float, np.ndarray]]:
    """(t_capture s, grey frame uint8 HxW) from an OpenCV device index or a video file.

    For a file, `realtime` paces frames at the file's frame rate (or `fps`) so a replay runs
    at the speed it was recorded; t_capture is the time the frame was read. A live camera on
    OpenCV's V4L2 backend is stamped with its buffer time (`v4l2_capture_time`), any other
    with the read time (within a frame period or two of the exposure, plus the queue).
    """
    import cv2

    # A source that does not open is said in one line: not also in OpenCV's warnings, one
    # per backend it tried.
    logging_api = _opencv_logging(cv2)
    log_level = logging_api.getLogLevel()
    logging_api.setLogLevel(_OPENCV_LOG_LEVEL_ERROR)
    try:
        capture = cv2.VideoCapture(source)
    finally:
        logging_api.setLogLevel(log_level)
    if not capture.isOpened():
        raise CameraError(f"cannot open camera or video {source!r}")
    is_file = isinstance(source, str) and not source.isdigit()
    buffer_times = not is_file and capture.getBackendName() == "V4L2"
    stamped = None  # whether the last frame had a buffer time; logged when that changes
    period = 1.0 / (fps or capture.get(cv2.CAP_PROP_FPS) or 30.0)
    next_t = clock()
    try:
        while True:
            if is_file and realtime:
                time.sleep(max(0.0, next_t - clock()))
                next_t += period
            ok, image = capture.read()
            if not ok:
                return
            t_read = clock()
            t_capture = v4l2_capture_time(capture.get(cv2.CAP_PROP_POS_MSEC), monotonic(),
                                          t_read) if buffer_times else None
            if not is_file and stamped != (t_capture is not None):
                stamped = t_capture is not None
                _log.info("camera %r: frames stamped with %s", source,
                          "their V4L2 buffer time" if stamped else "the time they were read")
            gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
            yield (t_read if t_capture is None else t_capture), gray
    finally:
        capture.release()


def _boottime() -> float:
    return time.clock_gettime(time.CLOCK_BOOTTIME)


def picamera2_frames(width: int = 640, height: int = 480,
                     clock: Callable[[], float] = time.time
                     ) -> Iterator[tuple[float, np.ndarray]]:
    """Frames from the Pi Camera through picamera2 (the paper's 640x480 mode), each stamped
    at mid-exposure from its request's metadata (`picamera2_capture_time`)."""
    try:
        from picamera2 import Picamera2
    except ImportError:
        raise CameraError("picamera2 is not installed (apt install python3-picamera2)") from None
    camera = Picamera2()
    camera.configure(camera.create_video_configuration(
        main={"size": (width, height), "format": "YUV420"}))
    camera.start()
    try:
        while True:
            request = camera.capture_request()
            try:
                yuv = request.make_array("main")
                metadata = request.get_metadata()
            finally:
                request.release()  # the buffer goes back to the camera at once
            kernel_now, now = _boottime(), clock()
            t_capture = picamera2_capture_time(metadata, kernel_now, now)
            yield (now if t_capture is None else t_capture), np.ascontiguousarray(
                yuv[:height, :width])  # the Y plane is grey
    finally:
        camera.stop()


def encode_result(frame: int, t_capture: float, result, t_sent: float,
                  clock_port: int | None = None, roi_px=None,
                  image: tuple[int, int] | None = None) -> bytes:
    """One message for the PUB socket; `result` is a TrackResult or None (heartbeat);
    `roi_px` the region the detector searched (None: the whole frame); `image` (width,
    height) when a JPEG part follows."""
    message: dict[str, Any] = {"v": MESSAGE_VERSION, "frame": frame, "t_capture": t_capture,
                               "t_sent": t_sent, "detected": result is not None,
                               "roi_px": None if roi_px is None else [int(v) for v in roi_px]}
    if clock_port is not None:
        message["clock_port"] = int(clock_port)
    if image is not None:
        message["image"] = {"format": "jpeg", "width": int(image[0]), "height": int(image[1])}
    if result is not None:
        message["mode"] = str(result.mode)
    if result is not None:
        message.update(
            tag_id=int(result.tag_id),
            position_m=np.asarray(result.position_m, float).tolist(),
            rotation=np.asarray(result.rotation, float).tolist(),
            corners_px=np.asarray(result.corners_px, float).tolist(),
            predicted=bool(result.predicted), decision_margin=float(result.decision_margin))
    return json.dumps(message).encode()


def clock_address_for(address: str) -> str:
    """Where the node's clock server binds beside its PUB `address`: the next port
    (tcp://*:5556 -> tcp://*:5557), any free one where the PUB port is not a number, or a
    name beside it for a transport without ports (inproc://cam -> inproc://cam-clock)."""
    if not address.startswith("tcp://"):
        return address + "-clock"
    match = re.fullmatch(r"(tcp://.+):(\d+)", address)
    if match is None:
        return address.rsplit(":", 1)[0] + ":*"
    return f"{match.group(1)}:{int(match.group(2)) + 1}"


class CameraNode:
    """Publishes the tracker's result for every frame of `frames` on `address` (PUB bind),
    every `frame_every`-th frame with its image (0: never), and answers the ground station's
    clock exchange on `clock_address` (default: `clock_address_for(address)`). `clock` is
    the node's clock, the one `frames` are stamped with."""

    def __init__(self, frames: Iterator[tuple[float, np.ndarray]], tracker,
                 address: str = DEFAULT_ADDRESS, clock: Callable[[], float] = time.time,
                 context=None, frame_every: int = DEFAULT_FRAME_EVERY,
                 clock_address: str | None = None):
        import zmq

        if frame_every < 0:
            raise ValueError(f"--frame-every: must be 0 (no images) or more, got {frame_every}")
        self.frames, self.tracker, self.clock = frames, tracker, clock
        self.frame_every = frame_every
        self._zmq = zmq
        self._context = context or zmq.Context.instance()
        self.socket = self._context.socket(zmq.PUB)
        self.socket.setsockopt(zmq.SNDHWM, 10)
        self.socket.setsockopt(zmq.LINGER, 0)
        self.socket.bind(address)
        self.clock_server = ClockServer(clock_address or clock_address_for(address), clock,
                                        self._context)
        self.frames_processed = 0
        self.detections_sent = 0
        self.images_sent = 0
        self.images_too_large = 0
        self._last_image_t = -np.inf

    def run(self, max_frames: int | None = None, should_stop: Callable[[], bool] = lambda: False
            ) -> None:
        """Process and publish until the frames end, `max_frames`, or `should_stop()`."""
        for t_capture, gray in self.frames:
            if should_stop() or (max_frames is not None and self.frames_processed >= max_frames):
                break
            result = self.tracker.process(gray, t_capture)
            roi = getattr(self.tracker, "last_roi", None)
            jpeg = self._image(gray)
            size = (gray.shape[1], gray.shape[0]) if jpeg is not None else None
            message = encode_result(self.frames_processed, t_capture, result, self.clock(),
                                    self.clock_server.port, roi, size)
            if jpeg is None:
                self.socket.send(message)
            else:
                self.socket.send_multipart([message, jpeg])
                self.images_sent += 1
            self.frames_processed += 1
            self.detections_sent += result is not None

    def _image(self, gray: np.ndarray) -> bytes | None:
        """This frame as JPEG, if it is one to send (every n-th, within the rate and size)."""
        if not self.frame_every or self.frames_processed % self.frame_every:
            return None
        now = self.clock()
        if now - self._last_image_t < 1.0 / MAX_FRAME_RATE_HZ:
            return None
        import cv2

        ok, jpeg = cv2.imencode(".jpg", gray, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        if not ok or jpeg.nbytes > MAX_JPEG_BYTES:
            self.images_too_large += 1
            return None
        self._last_image_t = now
        return jpeg.tobytes()

    def close(self) -> None:
        self.clock_server.close()
        self.socket.close()

    @classmethod
    def from_scenario(cls, scenario, frames, address: str = DEFAULT_ADDRESS,
                      frame_every: int = DEFAULT_FRAME_EVERY) -> CameraNode:
        """The paper's pipeline (AprilTag 3 + optical flow) configured from a Scenario."""
        from swarmhive.vision import Camera, FlowMotionBound, LeaderTracker, TagDetector

        camera = Camera.from_spec(scenario.camera)
        detector = TagDetector.from_scenario(camera, scenario)
        return cls(frames, LeaderTracker(camera, detector, scenario.vision,
                                         motion_bound=FlowMotionBound.from_sections(scenario)),
                   address, frame_every=frame_every)


@dataclass(frozen=True)
class CameraFrame:
    """An image the node sent, for the flight log: the node's frame number, its capture time
    (backend clock), the JPEG,
    its size (px), the detection in it (None: no tag), how the tracker found it ("roi",
    "full", "flow"; None: no tag) and the region it searched ((x0, y0, x1, y1); None: the
    whole frame)."""

    frame: int
    t_capture: float
    jpeg: bytes
    width: int
    height: int
    detection: TagDetection | None
    mode: str | None
    roi_px: tuple[int, int, int, int] | None


class DetectionReceiver:
    """The ground station's end: SUB-connects to the camera node at `address`, and measures
    the node's clock against `wall_clock` through the clock server it announces.

    `clock` is the backend's clock (s); a node time is put on the ground station's wall clock
    by the measured offset, then on the backend clock by the offset between `wall_clock` and
    `clock` at receipt.
    """

    def __init__(self, address: str, clock: Callable[[], float] = time.monotonic,
                 wall_clock: Callable[[], float] = time.time, context=None):
        import zmq

        self._zmq = zmq
        self.clock, self.wall_clock = clock, wall_clock
        self._context = context or zmq.Context.instance()
        self.address = address.replace("tcp://*", "tcp://127.0.0.1")
        self.socket = self._context.socket(zmq.SUB)
        self.socket.setsockopt(zmq.SUBSCRIBE, b"")
        self.socket.setsockopt(zmq.LINGER, 0)
        self.socket.connect(self.address)
        self.messages_received = 0
        self.last_message_t: float | None = None  # backend clock
        self.bad_messages = 0
        # Messages held until the node's clock is measured (milliseconds after the first);
        # should it never be, the oldest are dropped, their detections counted here.
        self._waiting: deque[tuple[dict, list, float, Callable[[float], float]]] = deque(
            maxlen=KEPT_FRAMES * 10)
        self.detections_before_clock = 0
        self.clock_client: ClockClient | None = None
        self._unsynced_warned = False
        self._frames: deque[CameraFrame] = deque(maxlen=KEPT_FRAMES)

    @property
    def clock_offset(self) -> ClockOffset | None:
        """The node's clock minus the ground station's wall clock, as last measured."""
        return None if self.clock_client is None else self.clock_client.offset

    def _start_clock(self, port: int) -> None:
        host = self.address.rsplit(":", 1)[0]
        self.clock_client = ClockClient(f"{host}:{port}", self.wall_clock, self._context)

    def _node_to_wall(self, message: dict | None) -> Callable[[float], float] | None:
        """How node times go onto the ground station's wall clock; None while the node's
        clock is announced (by `message`, or an earlier one) but not measured yet."""
        port = None if message is None else message.get("clock_port")
        if isinstance(port, int) and self.clock_client is None:
            self._start_clock(port)
        if self.clock_client is not None:
            offset = self.clock_client.offset
            return None if offset is None else offset.to_ground
        if not self._unsynced_warned:  # a node that announces no clock server
            _log.warning("camera node %s announces no clock server: its times are taken as "
                         "the ground station's (keep both synced with chrony/NTP)",
                         self.address)
            self._unsynced_warned = True
        return lambda t: t

    def poll(self) -> list[TagDetection]:
        """Detections received since the last call (heartbeats only update `last_message_t`).
        Messages that came before the node's clock was measured are handed over once it is."""
        detections: list[TagDetection] = []
        to_wall = self._node_to_wall(None) if self._waiting else None
        if to_wall is not None:
            while self._waiting:
                self._take(*self._waiting.popleft(), to_wall, detections)
        for parts, t_arrival, to_backend in drain(self.socket, self._zmq, self.clock,
                                                  self.wall_clock, multipart=True):
            try:
                message = json.loads(parts[0])
                float(message["t_capture"])
            except (ValueError, KeyError, TypeError):
                self.bad_messages += 1
                continue
            self.messages_received += 1
            self.last_message_t = t_arrival
            to_wall = self._node_to_wall(message)
            if to_wall is None:
                if len(self._waiting) == self._waiting.maxlen:
                    self.detections_before_clock += bool(self._waiting[0][0].get("detected"))
                self._waiting.append((message, parts, t_arrival, to_backend))
                continue
            self._take(message, parts, t_arrival, to_backend, to_wall, detections)
        return detections

    def _take(self, message: dict, parts: list, t_arrival: float,
              to_backend: Callable[[float], float], to_wall: Callable[[float], float],
              detections: list[TagDetection]) -> None:
        """One message's detection (into `detections`) and image (kept), its times mapped."""
        t_capture = to_backend(to_wall(float(message["t_capture"])))
        detection = None
        try:
            if message.get("detected"):
                detection = TagDetection(
                    t_capture=t_capture, t_arrival=t_arrival, tag_id=int(message["tag_id"]),
                    position_m=np.asarray(message["position_m"], float),
                    rotation=np.asarray(message["rotation"], float),
                    corners_px=np.asarray(message["corners_px"], float),
                    predicted=bool(message["predicted"]),
                    decision_margin=float(message["decision_margin"]))
                detections.append(detection)
            if isinstance(message.get("image"), dict) and len(parts) > 1:
                roi = message.get("roi_px")
                self._frames.append(CameraFrame(
                    int(message["frame"]), t_capture, bytes(parts[1]),
                    int(message["image"]["width"]), int(message["image"]["height"]),
                    detection, None if detection is None else str(message.get("mode", "full")),
                    None if roi is None else (int(roi[0]), int(roi[1]), int(roi[2]),
                                              int(roi[3]))))
        except (ValueError, KeyError, TypeError):
            self.bad_messages += 1

    def take_frames(self) -> list[CameraFrame]:
        """The images received since the last call (the newest KEPT_FRAMES at most)."""
        frames = list(self._frames)
        self._frames.clear()
        return frames

    def bind_clock(self, clock: Callable[[], float]) -> None:
        """Stamp arrivals with `clock` (s) from now on: the backend binds its own clock."""
        self.clock = clock

    def close(self) -> None:
        if self.clock_client is not None:
            self.clock_client.close()
        self.socket.close()


def run_node(scenario, source: str = "picamera2", address: str = DEFAULT_ADDRESS,
             realtime: bool = True, frame_every: int = DEFAULT_FRAME_EVERY) -> CameraNode:
    """`swarmhive camera-node`: run the node on the leader's Pi until the frames end (a video
    file) or Ctrl-C; returns the node, with its counts. `source`: picamera2, an OpenCV device
    index ("0") or a video file (paced at its frame rate unless not `realtime`);
    `frame_every`: send every n-th frame's image (0: none)."""
    if source == "picamera2":
        frames = picamera2_frames(scenario.camera.width_px, scenario.camera.height_px)
    else:
        frames = opencv_frames(int(source) if source.isdigit() else source, realtime=realtime)
    node = CameraNode.from_scenario(scenario, frames, address, frame_every)
    try:
        node.run()
    except KeyboardInterrupt:
        pass
    finally:
        node.close()
    return node
