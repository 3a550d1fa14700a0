"""The leader's camera node replaying a rendered flight from a video file over ZeroMQ."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")
pytest.importorskip("zmq")

from swarmhive.config import load_scenario  # noqa: E402
from swarmhive.geometry import quat_from_yaw  # noqa: E402
from swarmhive.hardware.camera_node import CameraError, CameraNode, DetectionReceiver, opencv_frames  # noqa: E402
from swarmhive.sim.render import FrameRenderer, LeaderState  # noqa: E402
from swarmhive.sim.world import World  # noqa: E402
from tests.hardware.conftest import free_tcp_port  # noqa: E402

N_TAG_FRAMES, N_BLANK_FRAMES = 20, 5


def rendered_flight(scenario) -> list[np.ndarray]:
    """The leader approaching the pad from 1.85 m, then looking away (no tag in view)."""
    world = World(scenario, np.random.default_rng(0), np.array(
        [[-1.5, 0.0, 0.0], [-1.8, 0.3, 0.0], [-1.8, -0.3, 0.0]]), np.zeros(3))
    pad = world.platform_state(0.0)
    renderer, rng = FrameRenderer(scenario), np.random.default_rng(1)
    frames = []
    for k in range(N_TAG_FRAMES + N_BLANK_FRAMES):
        yaw = 0.0 if k < N_TAG_FRAMES else np.pi
        position = np.array([-1.5 + 0.01 * k, 0.0, 1.0])
        leader = LeaderState(position, quat_from_yaw(yaw), np.zeros(3), np.zeros(3))
        frames.append(renderer.render(leader, pad, rng))
    return frames


def test_replayed_video_detections_arrive_as_tag_detections_with_capture_times(tmp_path):
    scenario = load_scenario()
    frames = rendered_flight(scenario)
    video = str(tmp_path / "leader.avi")
    writer = cv2.VideoWriter(video, cv2.VideoWriter_fourcc(*"MJPG"), 30, (640, 480), False)
    for frame in frames:
        writer.write(frame)
    writer.release()
    # what the same pipeline finds on the frames before compression
    reference = CameraNode.from_scenario(scenario, iter([]), "inproc://reference")
    expected = [reference.tracker.process(f, k / 30) for k, f in enumerate(frames)]
    reference.close()
    expected_positions = [r.position_m for r in expected if r is not None]

    address = f"tcp://127.0.0.1:{free_tcp_port()}"
    t0 = time.monotonic()
    receiver = DetectionReceiver(address, clock=lambda: time.monotonic() - t0)
    node = CameraNode.from_scenario(scenario, opencv_frames(video, realtime=True), address)
    time.sleep(0.3)  # let the SUB connect before the first frame (ZeroMQ slow joiner)
    thread = threading.Thread(target=node.run, daemon=True)
    thread.start()
    detections, deadline = [], time.monotonic() + 5.0
    while (receiver.messages_received < len(frames) and time.monotonic() < deadline):
        detections += receiver.poll()
        time.sleep(0.01)
    thread.join(timeout=2.0)
    detections += receiver.poll()
    node.close()
    receiver.close()

    assert node.frames_processed == len(frames)
    assert receiver.messages_received == len(frames), "one message per frame, heartbeats too"
    assert len(detections) == len(expected_positions) >= N_TAG_FRAMES - 2
    assert not any(d.predicted for d in detections[:3])
    for detection, position in zip(detections, expected_positions, strict=True):
        # JPEG compression moves corners by a fraction of a pixel: < 1 cm at 1.8 m
        assert np.linalg.norm(detection.position_m - position) < 0.01
        assert 1.5 < detection.position_m[2] < 2.0  # along the optical axis: ~1.85 m away
        assert detection.rotation.shape == (3, 3) and detection.corners_px.shape == (4, 2)
        assert 0.0 <= detection.t_capture <= detection.t_arrival
        assert detection.t_arrival - detection.t_capture < 0.5, "latency on the backend clock"


def test_missing_video_is_a_one_line_camera_error(tmp_path):
    with pytest.raises(CameraError, match="cannot open camera or video"):
        next(opencv_frames(str(tmp_path / "none.avi")))
