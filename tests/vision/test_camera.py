import numpy as np

from swarmhive.config import CameraSpec
from swarmhive.vision import Camera


def test_paper_camera_field_of_view_spans_the_sensor():
    cam = Camera.paper()
    assert (cam.width, cam.height, cam.fps) == (640, 480, 30.0)
    half_h, half_v = np.radians(62.2) / 2, np.radians(48.8) / 2
    edges = np.array([[np.tan(half_h), 0, 1], [-np.tan(half_h), 0, 1], [0, np.tan(half_v), 1]])
    px = cam.project(edges)
    # The field of view reaches the outer edges of the outer pixels (centres at 0 .. W-1).
    np.testing.assert_allclose(px[0, 0], 639.5, atol=1e-9)
    np.testing.assert_allclose(px[1, 0], -0.5, atol=1e-9)
    np.testing.assert_allclose(px[2, 1], 479.5, atol=1e-9)


def test_projection_through_distortion_inverts_to_rays():
    cam = Camera.from_spec(CameraSpec(distortion=(0.12, -0.25, 0.001, -0.002, 0.05)))
    points = np.array([[0.3, -0.2, 2.0], [-0.5, 0.4, 1.5], [0.0, 0.0, 3.0]])
    pixels = cam.project(points)
    rays = cam.rays(pixels)
    np.testing.assert_allclose(rays[:, :2], points[:, :2] / points[:, 2:3], atol=1e-6)
    # Distortion moves off-axis points and leaves the principal point alone.
    ideal = Camera.paper().project(points)
    assert np.linalg.norm(pixels[1] - ideal[1]) > 1.0
    np.testing.assert_allclose(pixels[2], ideal[2], atol=1e-9)


def test_frames_are_stamped_at_mid_exposure_at_the_frame_rate():
    cam = Camera.paper()
    times = cam.capture_time(np.arange(3), t_first_s=10.0)
    np.testing.assert_allclose(times, 10.0 + np.arange(3) / 30.0 + 0.004)
