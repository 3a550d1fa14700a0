import cv2
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from swarmhive.config import TagSpec
from swarmhive.geometry import camera_in_body
from swarmhive.vision import platform, platform_from_detection

from .conftest import PAD


def test_true_tag_pose_gives_back_the_platform_pose_exactly(paper_renderer):
    renderer = paper_renderer
    pad, yaw = np.array([1.3, -0.4, 0.7]), 0.6
    leader = np.array([0.2, -1.2, 1.3])
    quat = np.array([0.02, -0.03, 0.3, 0.95]) / np.linalg.norm([0.02, -0.03, 0.3, 0.95])
    origin_and_axes = np.vstack([np.zeros(3), np.eye(3)])
    cam = renderer.tag_corners_cam(leader, quat, pad, yaw, origin_and_axes)
    rotation = (cam[1:] - cam[0]).T
    position, heading = platform_from_detection(cam[0], rotation, leader, quat,
                                                renderer.camera_in_body,
                                                renderer.scenario.tag)
    np.testing.assert_allclose(position, pad, atol=1e-9)
    assert abs(heading - yaw) < 1e-9


def test_detected_tag_locates_the_pad_within_2_cm_and_1_degree(scene, detector):
    for range_m, azimuth in [(1.0, 0.0), (2.0, 20.0)]:
        position, quat = scene.pose(range_m, azimuth)
        (det,) = detector.detect(scene.frame(range_m, azimuth))
        pad, heading = platform_from_detection(det.position_m, det.rotation, position, quat,
                                               scene.renderer.camera_in_body,
                                               scene.renderer.scenario.tag)
        assert np.linalg.norm(pad - PAD) < 0.02
        assert abs(np.degrees(heading)) < 1.0


# The float chain against scipy Rotation's, bit for bit (vision/platform.py).

unit = st.floats(-1.0, 1.0, allow_nan=False)
metres = st.floats(-5.0, 5.0, allow_nan=False)


@st.composite
def detections(draw):
    """A tag pose in the camera as the detector gives it (a rotation matrix from a rotation
    vector, as cv2.Rodrigues makes one), the leader's pose (an unnormalised quaternion, as
    scipy takes it), the camera's pitch and mount, and the tag's place on the platform."""
    rotvec = np.array([draw(st.floats(-3.1, 3.1)) for _ in range(3)])
    rotation, _ = cv2.Rodrigues(rotvec)
    det_position = np.array([draw(metres), draw(metres), draw(st.floats(0.05, 6.0))])
    quat = np.array([draw(unit) for _ in range(4)])
    assume(np.linalg.norm(quat) > 1e-3)
    leader = np.array([draw(metres) for _ in range(3)])
    camera = camera_in_body(draw(st.floats(0.0, 1.2)),
                            np.array([draw(st.floats(-0.1, 0.1)) for _ in range(3)]))
    tag = TagSpec(position_m=(draw(st.floats(0.0, 0.6)), draw(st.floats(-0.2, 0.2)),
                              draw(st.floats(0.0, 0.3))))
    return det_position, rotation, leader, quat, camera, tag


@settings(max_examples=400, deadline=None)
@given(detections())
def test_float_chain_is_scipys_chain_bit_for_bit(args):
    position, heading = platform_from_detection(*args)
    reference, reference_heading = platform._platform_from_detection_scipy(*args)
    assert position.tobytes() == np.asarray(reference, dtype=float).tobytes()
    assert heading == reference_heading


def test_matrices_scipy_would_repair_or_refuse_go_through_scipy(paper_renderer):
    camera, tag = paper_renderer.camera_in_body, paper_renderer.scenario.tag
    leader, quat = np.array([0.2, -1.2, 1.3]), np.array([0.0, 0.0, 0.3, 0.95])
    # 1e-7 off orthogonal: scipy orthogonalises it (SVD) before taking its quaternion.
    skewed = np.eye(3)
    skewed[0, 1] = 1e-7
    args = (np.array([0.1, 0.0, 1.5]), skewed, leader, quat, camera, tag)
    position, heading = platform_from_detection(*args)
    reference, reference_heading = platform._platform_from_detection_scipy(*args)
    assert position.tobytes() == reference.tobytes() and heading == reference_heading
    reflection = np.diag([1.0, 1.0, -1.0])
    with pytest.raises(ValueError, match="determinant"):
        platform_from_detection(args[0], reflection, leader, quat, camera, tag)
    with pytest.raises(ValueError, match="zero norm"):
        platform_from_detection(args[0], np.eye(3), leader, np.zeros(4), camera, tag)
