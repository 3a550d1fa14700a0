import numpy as np

from swarmhive.vision import platform_from_detection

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
