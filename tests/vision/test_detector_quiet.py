"""The detector is silent and its poses are the library's: pupil-apriltags' own pose estimate
prints "Error, more than one new minima found." on stderr for some views, so the detector
detects without it and poses the corners with OpenCV (solvePnP, IPPE_SQUARE)."""

from pathlib import Path

import cv2
import numpy as np
import pytest

from swarmhive.vision import TagDetector
from swarmhive.vision.detector import PupilDetector

# A 136 px crop of a frame flown in a mixed-fault campaign (the tag ~3 m away, ~30 px wide),
# taken at pixel (232, 232) of the 640x480 frame: the library's pose estimate prints on it.
CROP = Path(__file__).parent / "data" / "tag_pose_two_minima_232_232.png"
CROP_AT = 232


def _frame(camera) -> np.ndarray:
    crop = cv2.imread(str(CROP), cv2.IMREAD_GRAYSCALE)
    frame = np.full((camera.height, camera.width), 128, dtype=np.uint8)
    frame[CROP_AT:CROP_AT + crop.shape[0], CROP_AT:CROP_AT + crop.shape[1]] = crop
    return frame


def _library_poses(camera, tag_size_m, gray):
    """The library's own detections and poses, in OpenCV pixels (what the detector used)."""
    # PupilDetector: the library's Detector with its crashing destructor fixed.
    library = PupilDetector(families="tag36h11", nthreads=1, quad_decimate=2.0, quad_sigma=0.0,
                            refine_edges=1, decode_sharpening=0.25)
    params = (camera.fx, camera.fy, camera.cx + 0.5, camera.cy + 0.5)
    return library.detect(gray, estimate_tag_pose=True, camera_params=params,
                          tag_size=tag_size_m)


def test_the_library_pose_estimate_prints_on_this_view(paper_renderer, capfd):
    # The guard: without it, the next test could pass on a view that never printed.
    _library_poses(paper_renderer.camera, paper_renderer.scenario.tag.size_m,
                   _frame(paper_renderer.camera))
    assert "more than one new minima" in capfd.readouterr().err


@pytest.mark.parametrize("roi", [None, (236, 233, 362, 359)])
def test_detect_prints_nothing_on_stderr(paper_renderer, capfd, roi):
    camera = paper_renderer.camera
    detector = TagDetector(camera, tag_size_m=paper_renderer.scenario.tag.size_m)
    found = detector.detect(_frame(camera), roi)
    captured = capfd.readouterr()
    assert captured.err == "" and captured.out == ""
    assert [d.tag_id for d in found] == [0]


def test_same_detections_as_the_library_and_poses_as_close_to_the_truth(scene, paper_renderer):
    """Same ids, corners and margins as the library; mean position error (against the rendered
    truth) within 2 mm of the library's own pose estimate, view by view."""
    camera, tag_size = paper_renderer.camera, paper_renderer.scenario.tag.size_m
    detector = TagDetector(camera, tag_size_m=tag_size, max_range_m=10.0)
    for range_m, azimuth_deg in [(0.5, 0.0), (1.0, 30.0), (2.0, 0.0), (2.0, 50.0), (3.0, 20.0),
                                 (4.0, 0.0)]:
        truth, _ = scene.truth(range_m, azimuth_deg)
        ours_m, theirs_m = [], []
        for _ in range(3):
            gray = scene.frame(range_m, azimuth_deg)
            ours = detector.detect(gray)
            theirs = [t for t in _library_poses(camera, tag_size, gray) if t.tag_id == 0]
            assert len(ours) == len(theirs) == 1, (range_m, azimuth_deg)
            np.testing.assert_allclose(ours[0].corners_px, np.asarray(theirs[0].corners) - 0.5,
                                       atol=1e-3)
            assert ours[0].decision_margin == pytest.approx(theirs[0].decision_margin, rel=1e-5)
            ours_m.append(np.linalg.norm(ours[0].position_m - truth))
            theirs_m.append(np.linalg.norm(np.ravel(theirs[0].pose_t) - truth))
        assert np.mean(ours_m) <= np.mean(theirs_m) + 0.002, (range_m, azimuth_deg)
