"""ChArUco calibration (vision.calibration) recovers a known camera from rendered views, and
a calibrated camera is the one the ground station solves tag poses and logs with."""

from __future__ import annotations

import struct

import cv2
import numpy as np
import pytest
from foxglove.messages import Timestamp

from swarmhive.config import CameraCalibration, load_scenario
from swarmhive.logs.scene import camera_calibration
from swarmhive.sim.render import FrameRenderer, LeaderState, leader_pose_viewing_tag
from swarmhive.sim.robot import PlatformState
from swarmhive.vision import Camera, TagDetector
from swarmhive.vision.calibration import BoardFinder, CalibrationError, calibrate
from tests.logs.protobuf_wire import decode
from tests.vision.charuco_views import (
    BOARD,
    HEIGHT,
    TRUE_CAMERA,
    TRUE_DIST,
    TRUE_K,
    WIDTH,
    render_views,
)

# The target for a calibration on rendered views.
FOCAL_TOLERANCE = 0.005
PRINCIPAL_POINT_TOLERANCE_PX = 1.0


@pytest.fixture(scope="module")
def views():
    finder = BoardFinder(BOARD)
    found = [finder.find(frame, f"view {i}") for i, frame in enumerate(render_views())]
    assert all(v is not None for v in found), "every rendered view shows the board"
    return found


def test_calibration_recovers_the_rendering_camera(views):
    result = calibrate(views, WIDTH, HEIGHT)
    fx, fy, cx, cy = result.K[0, 0], result.K[1, 1], result.K[0, 2], result.K[1, 2]
    assert abs(fx / TRUE_K[0, 0] - 1) < FOCAL_TOLERANCE, fx
    assert abs(fy / TRUE_K[1, 1] - 1) < FOCAL_TOLERANCE, fy
    assert abs(cx - TRUE_K[0, 2]) < PRINCIPAL_POINT_TOLERANCE_PX, cx
    assert abs(cy - TRUE_K[1, 2]) < PRINCIPAL_POINT_TOLERANCE_PX, cy
    # The corners' sub-pixel error on these views is ~0.06 px: a fit of the right model
    # leaves about that; a wrong one (no distortion, a centred principal point) several px.
    assert result.rms_px < 0.2
    assert len(result.view_errors_px) == len(views) and np.all(result.view_errors_px < 0.3)
    # The distortion, judged where it acts: the fitted camera's undistortion of pixels across
    # the frame's inner part agrees with the true one's.
    fitted = Camera(result.K, result.dist, WIDTH, HEIGHT, 30.0, 0.008)
    grid = np.stack(np.meshgrid(np.linspace(60, WIDTH - 60, 9),
                                np.linspace(60, HEIGHT - 60, 7)), -1).reshape(-1, 2)
    rays_true, rays_fit = TRUE_CAMERA.rays(grid), fitted.rays(grid)
    # Measured: 0.26 px on OpenCV 5.1, 0.59-0.65 px on 4.8-4.12 (as far off as distortion
    # coefficients 10 % wrong); no distortion fitted at all is 6.1 px.
    bound_px = 0.5 if int(cv2.__version__.split(".")[0]) >= 5 else 0.7
    assert np.max(np.abs(rays_fit - rays_true)[:, :2] * TRUE_K[0, 0]) < bound_px


def test_views_report_their_corners_and_coverage(views):
    result = calibrate(views, WIDTH, HEIGHT)
    inner_corners = (BOARD.squares_x - 1) * (BOARD.squares_y - 1)
    assert all(6 <= v.corners <= inner_corners for v in views)
    assert all(0.05 < v.coverage < 0.6 for v in views)
    assert result.frame_coverage > 0.8  # the poses put the board in all four quadrants
    calibration = result.camera_file(BOARD)
    assert (calibration.width_px, calibration.height_px) == (WIDTH, HEIGHT)
    assert calibration.views == len(views) and calibration.board == BOARD
    assert calibration.rms_px == pytest.approx(result.rms_px)


def test_too_few_views_are_refused(views):
    with pytest.raises(CalibrationError, match="3 usable board views.*at least 8"):
        calibrate(views[:3], WIDTH, HEIGHT)


def test_an_image_without_the_board_is_no_view():
    finder = BoardFinder(BOARD)
    assert finder.find(np.full((HEIGHT, WIDTH), 120, np.uint8), "blank") is None


def _doubles(body: dict, name: str) -> np.ndarray:
    return np.array(struct.unpack(f"<{len(body[name][0]) // 8}d", body[name][0]))


def _calibrated_scenario():
    calibration = CameraCalibration(
        width_px=WIDTH, height_px=HEIGHT, fx_px=float(TRUE_K[0, 0]), fy_px=float(TRUE_K[1, 1]),
        cx_px=float(TRUE_K[0, 2]), cy_px=float(TRUE_K[1, 2]),
        distortion=tuple(float(v) for v in TRUE_DIST))
    return load_scenario().with_overrides(**{"camera.calibration": calibration.model_dump()})


def test_the_ground_station_solves_and_logs_with_the_calibrated_camera():
    scenario = _calibrated_scenario()
    camera = Camera.from_spec(scenario.camera)
    np.testing.assert_array_equal(camera.K, TRUE_K)
    np.testing.assert_array_equal(camera.dist, TRUE_DIST)
    message = camera_calibration(scenario.ground_station, Timestamp(sec=0, nsec=0))
    schema = message.get_schema()
    logged = decode(schema.data, schema.name, message.encode())
    np.testing.assert_array_equal(_doubles(logged, "K").reshape(3, 3), TRUE_K)
    np.testing.assert_array_equal(_doubles(logged, "D"), TRUE_DIST)

    # A tag seen by the calibrated camera (off-centre, distorted), 1.5 m away and off-axis:
    # the pose solved with the calibration is right; with the nominal camera it is not.
    renderer = FrameRenderer(scenario)
    pad = np.array([0.0, 0.0, 0.70])
    position, quat = leader_pose_viewing_tag(renderer, pad, 0.0, 1.5, np.radians(25.0))
    position = position + [0.0, 0.25, 0.15]  # the tag toward a corner, where distortion acts
    frame = renderer.render(LeaderState(position, quat, np.zeros(3), np.zeros(3)),
                            PlatformState(pad, 0.0, np.zeros(3), 0.0), np.random.default_rng(0))
    truth = renderer.tag_corners_cam(position, quat, pad, 0.0, np.zeros((1, 3)))[0]

    def error(with_camera: Camera) -> float:
        detections = TagDetector(with_camera, tag_size_m=scenario.tag.size_m).detect(frame)
        assert len(detections) == 1
        return float(np.linalg.norm(detections[0].position_m - truth))

    assert error(camera) < 0.01
    assert error(Camera.paper()) > 0.03
