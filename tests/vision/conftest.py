"""Shared scene for the vision tests: the paper scenario's camera, tag, robot and pad."""

from __future__ import annotations

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.sim.render import FrameRenderer, LeaderState, leader_pose_viewing_tag
from swarmhive.sim.robot import PlatformState
from swarmhive.vision import TagDetector
from swarmhive.vision.tags import tag_corners_tag_frame

PAD = np.array([0.0, 0.0, 0.70])  # pad centre in the world: robot at the origin, heading +x
ZERO3 = np.zeros(3)


class Scene:
    """Renders the tag seen from a range and viewing angle, and knows the true pose."""

    def __init__(self, renderer: FrameRenderer, seed: int = 0):
        self.renderer = renderer
        self.camera = renderer.camera
        self.tag_size = renderer.scenario.tag.size_m
        self.rng = np.random.default_rng(seed)

    def pose(self, range_m: float, azimuth_deg: float = 0.0):
        return leader_pose_viewing_tag(self.renderer, PAD, 0.0, range_m, np.radians(azimuth_deg))

    def frame(self, range_m: float, azimuth_deg: float = 0.0, yaw_rate: float = 0.0):
        position, quat = self.pose(range_m, azimuth_deg)
        leader = LeaderState(position, quat, ZERO3, np.array([0.0, 0.0, yaw_rate]))
        return self.renderer.render(leader, PlatformState(np.asarray(PAD, float), 0.0, ZERO3, 0.0),
                                    self.rng)

    def truth(self, range_m: float, azimuth_deg: float = 0.0):
        """(tag centre (3,) in the camera frame, corners (4, 2) px)."""
        position, quat = self.pose(range_m, azimuth_deg)
        points = np.vstack([np.zeros(3), tag_corners_tag_frame(self.tag_size)])
        cam = self.renderer.tag_corners_cam(position, quat, PAD, 0.0, points)
        return cam[0], self.camera.project(cam[1:])

    def blur_yaw_rate(self, blur_px: float) -> float:
        """Yaw rate (rad/s) sweeping the image by `blur_px` during one exposure."""
        return blur_px / (self.camera.fx * self.renderer.scenario.camera.exposure_s)


@pytest.fixture(scope="session")
def paper_renderer() -> FrameRenderer:
    return FrameRenderer(load_scenario())


@pytest.fixture
def scene(paper_renderer) -> Scene:
    return Scene(paper_renderer)


@pytest.fixture(scope="session")
def detector(paper_renderer) -> TagDetector:
    return TagDetector(paper_renderer.camera, tag_size_m=0.166, tag_ids=(0,), max_range_m=10.0)
