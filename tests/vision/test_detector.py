"""AprilTag 3 detection and pose on rendered frames of the 16.6 cm tag (paper scenario).

Reference figures (docs/benchmarks.md): range about 5 m at decimate 2; position error about
0.1 cm at 1 m, 0.4 cm at 2 m, 1.2 cm at 3 m, 3-4 cm at 4 m; 8 px of motion blur stops
detection beyond 2.5-3 m.
"""

import numpy as np
import pytest

from swarmhive.sim.render import LeaderState
from swarmhive.sim.robot import PlatformState
from swarmhive.vision import TagDetector

RANGES_M = [0.3, 0.5, 1.0, 2.0, 3.0, 4.0]
FRAMES = 4


def _position_errors(scene, detector, range_m, azimuth_deg=0.0, yaw_rate=0.0, frames=FRAMES):
    truth, _ = scene.truth(range_m, azimuth_deg)
    errors = []
    for _ in range(frames):
        found = detector.detect(scene.frame(range_m, azimuth_deg, yaw_rate))
        assert len(found) <= 1
        errors.extend(np.linalg.norm(d.position_m - truth) for d in found)
    return np.array(errors)


def test_detection_rate_from_0_3_to_4_m_facing_the_camera(scene, detector):
    detected = sum(len(_position_errors(scene, detector, r)) for r in RANGES_M)
    assert detected / (len(RANGES_M) * FRAMES) >= 0.95


@pytest.mark.parametrize(("range_m", "tolerance_m"),
                         [(0.5, 0.01), (1.0, 0.01), (2.0, 0.01), (3.0, 0.03), (4.0, 0.05)])
def test_position_error_within_tolerance(scene, detector, range_m, tolerance_m):
    errors = _position_errors(scene, detector, range_m)
    assert len(errors) >= FRAMES - 1
    assert errors.max() <= tolerance_m


def test_oblique_views_detected_to_60_degrees_at_2_m_and_lost_edge_on(scene, detector):
    for azimuth in (0.0, 30.0, 50.0, 60.0):
        errors = _position_errors(scene, detector, 2.0, azimuth, frames=2)
        assert len(errors) == 2 and errors.max() <= 0.02, azimuth
    assert len(_position_errors(scene, detector, 2.0, 80.0, frames=2)) == 0


def test_viewing_angle_cuts_range(scene, detector):
    # Foreshortening shrinks the tag along one axis: at 60 degrees 4 m is out of reach,
    # facing the camera it is not.
    assert len(_position_errors(scene, detector, 4.0, 0.0, frames=2)) == 2
    assert len(_position_errors(scene, detector, 4.0, 65.0, frames=2)) == 0


def test_motion_blur_of_8_px_cuts_range_to_under_3_m(scene, detector):
    blur = scene.blur_yaw_rate(8.0)
    assert len(_position_errors(scene, detector, 1.0, yaw_rate=blur, frames=2)) == 2
    errors_2m = _position_errors(scene, detector, 2.0, yaw_rate=blur, frames=2)
    assert len(errors_2m) == 2 and errors_2m.max() <= 0.05
    # Without blur 3.5 m is seen; with it, not (the reference: stops beyond 2.5-3 m).
    assert len(_position_errors(scene, detector, 3.5, frames=2)) == 2
    assert len(_position_errors(scene, detector, 3.5, yaw_rate=blur, frames=2)) == 0


def test_other_tag_ids_are_ignored(paper_renderer):
    from swarmhive.config import load_scenario
    from swarmhive.sim.render import FrameRenderer

    from .conftest import Scene

    scene = Scene(FrameRenderer(load_scenario().with_overrides(**{"tag.tag_id": 7})))
    frame = scene.frame(1.5)
    assert TagDetector(scene.camera, tag_ids=(0,)).detect(frame) == []
    assert [d.tag_id for d in TagDetector(scene.camera, tag_ids=(0, 7)).detect(frame)] == [7]


def test_frame_without_the_tag_returns_nothing(scene, detector):
    position, quat = scene.pose(2.0)
    backward = np.array([0.0, 0.0, 1.0, 0.0])  # yawed by 180 degrees: facing away
    frame = scene.renderer.render(LeaderState(position, backward, np.zeros(3), np.zeros(3)),
                                  PlatformState(np.array([0.0, 0.0, 0.7]), 0.0, np.zeros(3), 0.0),
                                  scene.rng)
    assert detector.detect(frame) == []


def test_range_gate_rejects_tags_beyond_max_range(scene):
    frame = scene.frame(3.0)
    assert len(TagDetector(scene.camera, max_range_m=6.0).detect(frame)) == 1
    assert TagDetector(scene.camera, max_range_m=2.5).detect(frame) == []


def _crop_around(detection, margin_px):
    low = (detection.corners_px.min(axis=0) - margin_px).astype(int)
    high = (detection.corners_px.max(axis=0) + margin_px).astype(int)
    return (*low, *high)


def test_roi_detection_gives_the_full_frame_pose(scene, detector):
    for range_m, azimuth in [(0.6, 0.0), (2.0, 0.0), (2.0, 30.0), (3.5, 10.0)]:
        frame = scene.frame(range_m, azimuth)
        (full,) = detector.detect(frame)
        for margin_px in (40, 100):
            (crop,) = detector.detect(frame, roi=_crop_around(full, margin_px))
            # Same pixels, full-frame intrinsics: most crops give the identical pose; some move
            # AprilTag's quad fit (its segmentation and candidate quads depend on what the
            # crop holds) by up to ~0.15 px, within the detector's frame-to-frame noise.
            np.testing.assert_allclose(crop.corners_px, full.corners_px, atol=0.2)
            assert np.linalg.norm(crop.position_m - full.position_m) <= 3e-3 * range_m


def test_decimation_and_threads_are_exposed(scene):
    """Each decimation finds the tag, and the thread count reaches the C detector. Detection
    runs on one thread here: AprilTag's multi-threaded clustering has a data race
    (AprilRobotics/apriltag issue 387, unionfind), and a detect on 2 threads crashed a test
    worker once with a segfault."""
    frame = scene.frame(2.0)
    for decimate in (1.0, 2.0, 4.0):
        found = TagDetector(scene.camera, quad_decimate=decimate).detect(frame)
        assert len(found) == 1
    for threads in (1, 2, 4):
        detector = TagDetector(scene.camera, threads=threads)
        assert detector._detector.tag_detector_ptr.contents.nthreads == threads


def test_the_scenario_s_vision_range_gates_the_detector_the_flight_uses(scene, paper_renderer):
    """vision.max_range_m reaches the detector the simulator and the camera node build: a tag
    4 m away is found with the default 6 m and refused with a 3 m range."""
    from swarmhive.config import load_scenario

    frame = scene.frame(4.0)
    scenario = load_scenario()
    found = TagDetector.from_scenario(paper_renderer.camera, scenario).detect(frame)
    near_only = scenario.model_copy(update={
        "vision": scenario.vision.model_copy(update={"max_range_m": 3.0})})
    refused = TagDetector.from_scenario(paper_renderer.camera, near_only).detect(frame)
    assert len(found) == 1 and refused == []


def test_a_tag_cut_by_the_frame_s_edge_fits_no_square(scene, detector):
    """Cut at its black square's lower edge (the white border below it out of the frame, as a
    level camera close behind the robot sees it), the quad is pixels off a square under its
    pose and its yaw is mirrored: corner_residual_px tells it from a whole tag."""
    from swarmhive.vision import corner_residual_px

    range_m, azimuth_deg = 1.0, 10.0
    frame = scene.frame(range_m, azimuth_deg)
    _, corners = scene.truth(range_m, azimuth_deg)
    cut = np.ascontiguousarray(frame[: int(corners[:, 1].max())])

    def seen(image):
        (found,) = detector.detect(image)
        residual = corner_residual_px(scene.camera, scene.tag_size, found.corners_px,
                                      found.rotation, found.position_m)
        normal = found.rotation[:, 2]
        return residual, np.degrees(np.arctan2(normal[0], normal[2]))

    whole_residual, whole_yaw = seen(frame)
    cut_residual, cut_yaw = seen(cut)
    assert whole_residual < 0.25 and abs(whole_yaw - azimuth_deg) < 1.0  # measured 0.05 px
    assert cut_residual > 1.0  # measured 1.9 px
    assert abs(cut_yaw - azimuth_deg) > 5.0  # measured -10.4 degrees: mirrored
