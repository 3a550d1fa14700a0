"""The rendered tag is the real tag36h11 and its frame is AprilTag's (checked by
pupil-apriltags, AprilTag 3's reference decoder)."""

import numpy as np
import pytest

from swarmhive.config import load_scenario
from swarmhive.sim.render import FrameRenderer
from swarmhive.vision import tag_in_platform
from swarmhive.vision.detector import PupilDetector
from swarmhive.vision.tags import tag36h11_cells

from .conftest import Scene


@pytest.mark.parametrize("tag_id", [0, 1, 42, 586])
def test_rendered_bitmap_decodes_as_its_id_with_apriltag_corner_order(tag_id):
    renderer = FrameRenderer(load_scenario().with_overrides(**{"tag.tag_id": tag_id}))
    scene = Scene(renderer)
    frame = scene.frame(1.0, 20.0)
    found = PupilDetector(families="tag36h11").detect(frame)
    assert [d.tag_id for d in found] == [tag_id]
    _, corners = scene.truth(1.0, 20.0)
    # Same corner order: a bitmap rotated by 90 or 180 degrees would decode but shift it.
    np.testing.assert_allclose(found[0].corners - 0.5, corners, atol=0.5)


def test_bitmap_has_black_border_and_white_frame():
    cells = tag36h11_cells(0)
    assert cells.shape == (10, 10)
    assert cells[0].all() and cells[-1].all() and cells[:, 0].all() and cells[:, -1].all()
    assert not cells[1, 1:-1].any() and not cells[1:-1, 1].any()


def test_tag_faces_backward_on_the_platform():
    tag = load_scenario().tag
    pose = tag_in_platform(tag)
    # AprilTag z points into the tag: the face looks along platform -x, toward the swarm.
    np.testing.assert_allclose(pose.rotation.apply([0, 0, 1]), [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(pose.rotation.apply([0, 1, 0]), [0, 0, -1], atol=1e-12)  # y down
    np.testing.assert_allclose(pose.position, tag.position_m)
    assert tag.position_m[0] > 0  # at the pad's front edge


def test_detected_rotation_is_the_rendered_tag_frame(scene, detector):
    frame = scene.frame(1.5, 25.0)
    (det,) = detector.detect(frame)
    position, quat = scene.pose(1.5, 25.0)
    axes = scene.renderer.tag_corners_cam(position, quat, [0, 0, 0.7], 0.0, np.eye(3))
    origin = scene.renderer.tag_corners_cam(position, quat, [0, 0, 0.7], 0.0, np.zeros((1, 3)))
    truth = (axes - origin).T  # columns: tag axes in the camera frame
    angle = np.arccos(np.clip((np.trace(det.rotation.T @ truth) - 1) / 2, -1, 1))
    assert np.degrees(angle) < 2.0
