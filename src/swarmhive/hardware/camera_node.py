"""The leader's camera node (on its Raspberry Pi) and the ground station's receiver.

Node: grab a frame (picamera2 where installed, else an OpenCV capture device, or a video file
to replay a recorded or rendered flight), run the vision pipeline (`LeaderTracker.process`),
and publish one JSON message per processed frame on a ZeroMQ PUB socket:

    {"v": 1, "frame": int, "t_capture": float, "t_sent": float, "detected": bool,
     "tag_id": int, "position_m": [3], "rotation": [[3]x3], "corners_px": [[2]x4],
     "predicted": bool, "decision_margin": float}      (tag fields only when detected)

Times are the Pi's wall clock (time.time(), s; keep Pi and ground PC synced with chrony/NTP).
A frame without a detection is still sent (a heartbeat), so the ground station can tell a
dead stream from a tag out of view. PUB drops messages for a slow subscriber rather than
queueing them, which is what a control loop wants: the newest detection, not a backlog.

Receiver: a SUB socket polled without blocking; each message becomes a
`mission.interface.TagDetection` with `t_arrival` stamped on receipt, both times converted to
the backend's clock.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator

import numpy as np

from swarmhive.hardware.zmq_inbox import drain
from swarmhive.mission.interface import TagDetection

DEFAULT_ADDRESS = "tcp://*:5556"
MESSAGE_VERSION = 1


class CameraError(RuntimeError):
    """The camera or video file could not be opened (one line)."""


def opencv_frames(source: int | str, realtime: bool = True, fps: float | None = None,
                  clock: Callable[[], float] = time.time) -> Iterator[tuple[float, np.ndarray]]:
    """(t_capture s, grey frame uint8 HxW) from an OpenCV device index or a video file.

    For a file, `realtime` paces frames at the file's frame rate (or `fps`) so a replay runs
    at the speed it was recorded; t_capture is the time the frame was read (mid-exposure of a
    live camera is within a frame period of that).
    """
    import cv2

    capture = cv2.VideoCapture(source)
    if not capture.isOpened():
        raise CameraError(f"cannot open camera or video {source!r}")
    is_file = isinstance(source, str) and not source.isdigit()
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
            t_capture = clock()
            gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
            yield t_capture, gray
    finally:
        capture.release()


def picamera2_frames(width: int = 640, height: int = 480,
                     clock: Callable[[], float] = time.time
                     ) -> Iterator[tuple[float, np.ndarray]]:
    """Frames from the Pi Camera through picamera2 (the paper's 640x480 mode)."""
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
            yuv = camera.capture_array("main")
            yield clock(), np.ascontiguousarray(yuv[:height, :width])  # the Y plane is grey
    finally:
        camera.stop()


def encode_result(frame: int, t_capture: float, result, t_sent: float) -> bytes:
    """One message for the PUB socket; `result` is a TrackResult or None (heartbeat)."""
    message = {"v": MESSAGE_VERSION, "frame": frame, "t_capture": t_capture, "t_sent": t_sent,
               "detected": result is not None}
    if result is not None:
        message.update(
            tag_id=int(result.tag_id),
            position_m=np.asarray(result.position_m, float).tolist(),
            rotation=np.asarray(result.rotation, float).tolist(),
            corners_px=np.asarray(result.corners_px, float).tolist(),
            predicted=bool(result.predicted), decision_margin=float(result.decision_margin))
    return json.dumps(message).encode()


class CameraNode:
    """Publishes the tracker's result for every frame of `frames` on `address` (PUB bind)."""

    def __init__(self, frames: Iterator[tuple[float, np.ndarray]], tracker,
                 address: str = DEFAULT_ADDRESS, clock: Callable[[], float] = time.time,
                 context=None):
        import zmq

        self.frames, self.tracker, self.clock = frames, tracker, clock
        self._context = context or zmq.Context.instance()
        self.socket = self._context.socket(zmq.PUB)
        self.socket.setsockopt(zmq.SNDHWM, 10)
        self.socket.setsockopt(zmq.LINGER, 0)
        self.socket.bind(address)
        self.frames_processed = 0
        self.detections_sent = 0

    def run(self, max_frames: int | None = None, should_stop: Callable[[], bool] = lambda: False
            ) -> None:
        """Process and publish until the frames end, `max_frames`, or `should_stop()`."""
        for t_capture, gray in self.frames:
            if should_stop() or (max_frames is not None and self.frames_processed >= max_frames):
                break
            result = self.tracker.process(gray, t_capture)
            self.socket.send(encode_result(self.frames_processed, t_capture, result, self.clock()))
            self.frames_processed += 1
            self.detections_sent += result is not None

    def close(self) -> None:
        self.socket.close()

    @classmethod
    def from_scenario(cls, scenario, frames, address: str = DEFAULT_ADDRESS) -> CameraNode:
        """The paper's pipeline (AprilTag 3 + optical flow) configured from a Scenario."""
        from swarmhive.vision import Camera, FlowMotionBound, LeaderTracker, TagDetector

        camera = Camera.from_spec(scenario.camera)
        detector = TagDetector(camera, tag_size_m=scenario.tag.size_m,
                               tag_ids=(scenario.tag.tag_id,), family=scenario.tag.family,
                               quad_decimate=scenario.vision.quad_decimate,
                               threads=scenario.vision.threads)
        return cls(frames, LeaderTracker(camera, detector, scenario.vision,
                                     motion_bound=FlowMotionBound.from_sections(scenario)), address)


class DetectionReceiver:
    """The ground station's end: SUB-connects to the camera node at `address`.

    `clock` is the backend's clock (s); the node's wall-clock times are mapped onto it by the
    offset between `wall_clock` and `clock` at receipt.
    """

    def __init__(self, address: str, clock: Callable[[], float] = time.monotonic,
                 wall_clock: Callable[[], float] = time.time, context=None):
        import zmq

        self._zmq = zmq
        self.clock, self.wall_clock = clock, wall_clock
        self._context = context or zmq.Context.instance()
        self.socket = self._context.socket(zmq.SUB)
        self.socket.setsockopt(zmq.SUBSCRIBE, b"")
        self.socket.setsockopt(zmq.LINGER, 0)
        self.socket.connect(address.replace("tcp://*", "tcp://127.0.0.1"))
        self.messages_received = 0
        self.last_message_t: float | None = None  # backend clock
        self.bad_messages = 0

    def poll(self) -> list[TagDetection]:
        """Detections received since the last call (heartbeats only update `last_message_t`)."""
        detections: list[TagDetection] = []
        for raw, t_arrival, to_backend in drain(self.socket, self._zmq, self.clock,
                                                self.wall_clock):
            try:
                message = json.loads(raw)
                t_capture = to_backend(float(message["t_capture"]))
            except (ValueError, KeyError, TypeError):
                self.bad_messages += 1
                continue
            self.messages_received += 1
            self.last_message_t = t_arrival
            if message.get("detected"):
                detections.append(TagDetection(
                    t_capture=t_capture, t_arrival=t_arrival, tag_id=int(message["tag_id"]),
                    position_m=np.asarray(message["position_m"], float),
                    rotation=np.asarray(message["rotation"], float),
                    corners_px=np.asarray(message["corners_px"], float),
                    predicted=bool(message["predicted"]),
                    decision_margin=float(message["decision_margin"])))
        return detections

    def bind_clock(self, clock: Callable[[], float]) -> None:
        """Stamp arrivals with `clock` (s) from now on: the backend binds its own clock."""
        self.clock = clock

    def close(self) -> None:
        self.socket.close()


def run_node(scenario, source: str = "picamera2", address: str = DEFAULT_ADDRESS,
             realtime: bool = True) -> CameraNode:
    """`swarmhive camera-node`: run the node on the leader's Pi until the frames end (a video
    file) or Ctrl-C; returns the node, with its counts. `source`: picamera2, an OpenCV device
    index ("0") or a video file (paced at its frame rate unless not `realtime`)."""
    if source == "picamera2":
        frames = picamera2_frames(scenario.camera.width_px, scenario.camera.height_px)
    else:
        frames = opencv_frames(int(source) if source.isdigit() else source, realtime=realtime)
    node = CameraNode.from_scenario(scenario, frames, address)
    try:
        node.run()
    except KeyboardInterrupt:
        pass
    finally:
        node.close()
    return node
