import cv2
import numpy as np

from swarmhive.vision.flow import apply_transform, image_motion


def _moved(frame, matrix):
    return cv2.warpAffine(frame, matrix, frame.shape[::-1], flags=cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_REPLICATE)


def _tag_box(scene, range_m):
    _, corners = scene.truth(range_m)
    low, high = corners.min(axis=0) - 10, corners.max(axis=0) + 10
    return (*low.astype(int), *high.astype(int))


def test_flow_recovers_a_known_subpixel_shift_within_half_a_pixel(scene):
    frame = scene.frame(1.5)
    box = _tag_box(scene, 1.5)
    for shift in [(3.3, -2.7), (-11.6, 6.2), (0.4, 0.0)]:
        matrix = np.array([[1.0, 0.0, shift[0]], [0.0, 1.0, shift[1]]])
        estimate, inliers = image_motion(frame, _moved(frame, matrix), box)
        assert len(inliers) >= 10
        np.testing.assert_allclose(estimate[:, 2], shift, atol=0.5)
        np.testing.assert_allclose(estimate[:, :2], np.eye(2), atol=0.01)


def test_flow_recovers_rotation_and_scale_about_the_tag(scene):
    frame = scene.frame(1.0)
    box = _tag_box(scene, 1.0)
    centre = ((box[0] + box[2]) / 2, (box[1] + box[3]) / 2)
    matrix = cv2.getRotationMatrix2D(centre, 4.0, 1.05)  # 4 degrees, 5 % closer
    matrix[:, 2] += (5.0, -3.0)
    estimate, _ = image_motion(frame, _moved(frame, matrix), box)
    corners = np.array([box[:2], box[2:], (box[0], box[3]), (box[2], box[1])], float)
    error = apply_transform(estimate, corners) - apply_transform(matrix, corners)
    assert np.abs(error).max() < 0.5


def test_flow_gives_nothing_on_a_featureless_region():
    flat = np.full((480, 640), 120, np.uint8)
    assert image_motion(flat, flat, (200, 150, 300, 250)) is None
