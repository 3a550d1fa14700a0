"""The leader's pipeline on rendered sequences: ROI tracking, predictions through dropouts,
and the full-frame fallback."""

import numpy as np

from swarmhive.config import VisionSpec
from swarmhive.sim.render import LeaderState
from swarmhive.sim.robot import PlatformState
from swarmhive.vision import LeaderTracker, TagDetector

from .conftest import PAD, ZERO3


def _approach(scene, ranges_m, occluded=()):
    """Frames of the leader closing in along the tag's axis at 30 fps; `occluded` frames have
    the tag's middle painted over (a partial occlusion that defeats the decoder)."""
    for i, range_m in enumerate(ranges_m):
        position, quat = scene.pose(range_m, 10.0)
        velocity = np.array([(ranges_m[1] - ranges_m[0]) * -30.0, 0.0, 0.0])
        frame = scene.renderer.render(LeaderState(position, quat, velocity, ZERO3),
                                      PlatformState(np.asarray(PAD, float), 0.0, ZERO3, 0.0),
                                      scene.rng)
        truth, corners = scene.truth(range_m, 10.0)
        if i in occluded:
            centre = corners.mean(axis=0).astype(int)
            half = int(np.ptp(corners[:, 0]) * 0.3)
            frame[centre[1] - half: centre[1] + half, centre[0] - half: centre[0] + half] = 90
        yield i / 30.0, frame, truth


def test_tracker_detects_in_the_roi_after_the_first_frame(scene):
    tracker = LeaderTracker(scene.camera, TagDetector(scene.camera), VisionSpec())
    results = [tracker.process(frame, t) for t, frame, _ in _approach(
        scene, np.linspace(3.0, 2.6, 8))]
    assert [r.mode for r in results] == ["full"] + ["roi"] * 7
    assert not any(r.predicted for r in results)
    assert results[-1].t_capture == 7 / 30.0


def test_tracker_predicts_through_a_short_occlusion_and_marks_it(scene):
    spec = VisionSpec(max_predicted_frames=3)
    tracker = LeaderTracker(scene.camera, TagDetector(scene.camera), spec)
    ranges = np.linspace(2.0, 1.7, 9)
    results, truths = [], []
    for t, frame, truth in _approach(scene, ranges, occluded={3, 4, 5}):
        results.append(tracker.process(frame, t))
        truths.append(truth)
    assert [r.predicted for r in results] == [False] * 3 + [True] * 3 + [False] * 3
    assert [r.mode for r in results[3:6]] == ["flow"] * 3
    for result, truth in zip(results, truths, strict=True):
        # Predictions from the flow-moved corners stay within 5 cm at 2 m.
        assert np.linalg.norm(result.position_m - truth) < 0.05


def test_tracker_falls_back_to_the_full_frame_after_the_prediction_budget(scene):
    spec = VisionSpec(max_predicted_frames=2)
    tracker = LeaderTracker(scene.camera, TagDetector(scene.camera), spec)
    results = [tracker.process(frame, t) for t, frame, _ in _approach(
        scene, np.linspace(2.0, 1.8, 7), occluded={2, 3, 4, 5})]
    assert [r is not None and r.predicted for r in results[:4]] == [False, False, True, True]
    assert results[4] is None and results[5] is None  # lost: searched whole, not found
    assert not tracker.tracking or results[6] is not None
    assert results[6] is not None and results[6].mode == "full" and not results[6].predicted
