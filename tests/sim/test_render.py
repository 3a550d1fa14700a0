"""The leader's rendered frames: geometry agrees with the camera model, photometry (blur,
noise, exposure) follows the scenario."""

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.sim.render import FrameRenderer, LeaderState, leader_pose_viewing_tag
from swarmhive.sim.robot import PlatformState
from swarmhive.vision import TagDetector
from swarmhive.vision.tags import tag36h11_cells, tag_corners_tag_frame

PAD = np.array([0.0, 0.0, 0.70])
ZERO3 = np.zeros(3)


def _renderer(**overrides):
    return FrameRenderer(load_scenario().with_overrides(**overrides))


def _render(renderer, range_m, azimuth_deg=0.0, yaw_rate=0.0, seed=0, platform_yaw=0.0,
            pad=PAD):
    position, quat = leader_pose_viewing_tag(renderer, pad, platform_yaw, range_m,
                                             np.radians(azimuth_deg))
    frame = renderer.render(LeaderState(position, quat, ZERO3, np.array([0.0, 0.0, yaw_rate])),
                            PlatformState(np.asarray(pad, float), platform_yaw, ZERO3, 0.0),
                            np.random.default_rng(seed))
    return frame, position, quat


def _project(renderer, position, quat, tag_points, pad=PAD, platform_yaw=0.0):
    cam = renderer.tag_corners_cam(position, quat, pad, platform_yaw, tag_points)
    return renderer.camera.project(cam)


@pytest.mark.parametrize(("range_m", "azimuth_deg", "platform_yaw"),
                         [(0.8, 0.0, 0.0), (1.5, 35.0, 0.4), (2.5, -20.0, -1.0)])
def test_detected_corners_match_the_projected_tag_corners(range_m, azimuth_deg, platform_yaw):
    renderer = _renderer(**{"camera_sensor.noise_std": 0.0})
    pad = np.array([0.7, -0.3, 0.7])
    frame, position, quat = _render(renderer, range_m, azimuth_deg, pad=pad,
                                    platform_yaw=platform_yaw)
    (det,) = TagDetector(renderer.camera, quad_decimate=1.0).detect(frame)
    expected = _project(renderer, position, quat, tag_corners_tag_frame(0.166), pad,
                        platform_yaw)
    error = np.linalg.norm(det.corners_px - expected, axis=1)
    # AprilTag's own corner noise included: a quarter pixel at worst, a tenth on average.
    assert error.max() < 0.3 and error.mean() < 0.15


def test_every_cell_is_drawn_where_the_camera_model_puts_it():
    renderer = _renderer(**{"camera_sensor.noise_std": 0.0})
    frame, position, quat = _render(renderer, 0.7, 15.0)
    cell = 0.166 / 8
    u, v = np.meshgrid(np.arange(10), np.arange(10))
    centres = np.column_stack([((u + 0.5) - 5).ravel() * cell, ((v + 0.5) - 5).ravel() * cell,
                               np.zeros(100)])
    pixels = np.rint(_project(renderer, position, quat, centres)).astype(int)
    drawn = frame[pixels[:, 1], pixels[:, 0]] > 120
    np.testing.assert_array_equal(drawn, tag36h11_cells(0).ravel().astype(bool))


def test_motion_blur_length_is_the_pixel_motion_during_the_exposure():
    renderer = _renderer()
    position, quat = leader_pose_viewing_tag(renderer, PAD, 0.0, 2.0)
    yaw_rate = 1.0  # rad/s: the image sweeps fx * rate * exposure pixels sideways
    motion = renderer.tag_motion_px(position, quat, ZERO3, [0, 0, yaw_rate], PAD, 0.0, ZERO3,
                                    0.0, renderer.scenario.camera.exposure_s)
    expected = renderer.camera.fx * yaw_rate * renderer.scenario.camera.exposure_s
    assert abs(np.hypot(*motion) - expected) / expected < 0.02
    assert motion[0] > 0  # yawing left moves the scene right in the image
    # The platform's own motion counts too: the robot driving away shrinks the tag.
    away = renderer.tag_motion_px(position, quat, ZERO3, ZERO3, PAD, 0.0, [1.5, 0, 0], 0.0,
                                  renderer.scenario.camera.exposure_s)
    assert 0 < np.hypot(*away) < 1.0


def test_motion_blur_smears_the_tag_edges():
    renderer = _renderer(**{"camera_sensor.noise_std": 0.0})
    sharp, position, quat = _render(renderer, 1.5)
    rate = 10.0 / (renderer.camera.fx * renderer.scenario.camera.exposure_s)  # 10 px
    blurred, *_ = _render(renderer, 1.5, yaw_rate=rate)
    corners = _project(renderer, position, quat, tag_corners_tag_frame(0.166))
    (x0, y0), (x1, y1) = corners.min(axis=0).astype(int), corners.max(axis=0).astype(int)

    def steepest(frame):  # the largest horizontal step inside the tag
        return np.abs(np.diff(frame[y0:y1, x0:x1].astype(float), axis=1)).max()

    # A step of contrast C (180 grey levels) spread over 10 px rises by about C / 10 per px.
    assert steepest(sharp) > 100
    assert steepest(blurred) < 0.2 * steepest(sharp)


def test_sensor_noise_has_the_configured_spread_and_follows_the_seed():
    clean = _render(_renderer(**{"camera_sensor.noise_std": 0.0}), 2.0)[0].astype(float)
    renderer = _renderer(**{"camera_sensor.noise_std": 4.0})
    noisy = _render(renderer, 2.0, seed=5)[0].astype(float)
    inner = (noisy - clean)[5:-5, 5:-5]
    unclipped = (clean[5:-5, 5:-5] > 20) & (clean[5:-5, 5:-5] < 235)
    assert abs(inner[unclipped].std() - 4.0) < 0.3
    again = _render(_renderer(**{"camera_sensor.noise_std": 4.0}), 2.0, seed=5)[0].astype(float)
    np.testing.assert_array_equal(noisy, again)


def test_longer_exposure_brightens_the_frame():
    short = _render(_renderer(**{"camera_sensor.noise_std": 0.0}), 2.0)[0].astype(float)
    long = _render(_renderer(**{"camera_sensor.noise_std": 0.0, "camera.exposure_s": 0.012}),
                   2.0)[0].astype(float)
    lit = (short > 10) & (short < 160)
    np.testing.assert_allclose(np.median(long[lit] / short[lit]), 1.5, atol=0.05)


def test_distorted_camera_draws_where_the_distorted_projection_says():
    renderer = _renderer(**{"camera_sensor.noise_std": 0.0,
                            "camera.distortion": (0.15, -0.2, 0.0, 0.0, 0.0)})
    position, quat = leader_pose_viewing_tag(renderer, PAD, 0.0, 1.2)
    position = position + [0.0, 0.25, 0.1]  # the tag off-axis, where distortion acts
    frame = renderer.render(LeaderState(position, quat, ZERO3, ZERO3),
                            PlatformState(np.asarray(PAD, float), 0.0, ZERO3, 0.0),
                            np.random.default_rng(0))
    (det,) = TagDetector(renderer.camera, quad_decimate=1.0).detect(frame)
    expected = _project(renderer, position, quat, tag_corners_tag_frame(0.166))
    ideal = renderer.tag_corners_cam(position, quat, PAD, 0.0, tag_corners_tag_frame(0.166))
    undistorted = ideal[:, :2] / ideal[:, 2:3] * [renderer.camera.fx, renderer.camera.fy] + [
        renderer.camera.cx, renderer.camera.cy]
    assert np.abs(expected - undistorted).max() > 1.0  # distortion matters here
    assert np.abs(det.corners_px - expected).max() < 0.5
    truth = renderer.tag_corners_cam(position, quat, PAD, 0.0, np.zeros((1, 3)))[0]
    assert np.linalg.norm(det.position_m - truth) < 0.01


def test_robot_and_pad_are_drawn_below_the_tag():
    renderer = _renderer(**{"camera_sensor.noise_std": 0.0})
    frame, position, quat = _render(renderer, 2.0)
    # Points on the pad's front rim and the robot's side, projected, show their shades.
    rim = renderer.tag_corners_cam(position, quat, PAD, 0.0, np.zeros((1, 3)))  # tag centre
    pad_point = np.array([[-0.3, 0.0, 0.0]])  # on the pad surface, behind the tag
    cam = renderer.camera_pose(position, quat).inverse().transform(PAD + pad_point)
    u, v = np.rint(renderer.camera.project(cam)[0]).astype(int)
    assert abs(int(frame[v, u]) - 160) <= 2  # the pad's grey (render.py _PAD_GREY)
    radius = renderer.scenario.robot.body_radius_m
    side = renderer.camera_pose(position, quat).inverse().transform(PAD + [-radius, 0.0, -0.15])
    u, v = np.rint(renderer.camera.project(side)[0]).astype(int)
    assert 50 <= frame[v, u] <= 120  # shaded body
    assert rim[0, 2] > 0
