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


def _bounded_tracker(scene, spec=None):
    from swarmhive.config import load_scenario
    from swarmhive.vision import FlowMotionBound

    bound = FlowMotionBound.from_sections(load_scenario())
    return LeaderTracker(scene.camera, TagDetector(scene.camera), spec or VisionSpec(),
                         motion_bound=bound)


def test_a_flow_track_drifting_70_cm_in_five_frames_is_dropped(scene):
    # The tag is occluded for five frames while its range falls 70 cm (4.2 m/s, faster than
    # the declared platform and the leader together): the flow follows it, the gate must not.
    ranges = np.concatenate([[2.6, 2.6, 2.6], np.linspace(2.6, 1.9, 6)[1:]])
    tracker = _bounded_tracker(scene)
    results = [tracker.process(frame, t) for t, frame, _ in _approach(
        scene, ranges, occluded={3, 4, 5, 6, 7})]
    carried = [r is not None and r.predicted for r in results[3:8]]
    # Carried while the change is still one a real closing could make, then dropped for good.
    assert tracker.drift_drops >= 1
    assert carried.index(False) <= 3 and not any(carried[carried.index(False):])
    kept = [r for r in results[3:8] if r is not None and r.predicted]
    bound = tracker.motion_bound
    for i, result in enumerate(kept, start=1):
        change = abs(np.linalg.norm(result.position_m) - 2.6)
        assert change <= bound.max_range_change_m(i / 30.0, 2.6) + 0.05
    # Without the gate the same frames do give flow-carried poses (the test can fail).
    ungated = LeaderTracker(scene.camera, TagDetector(scene.camera), VisionSpec())
    carried = [ungated.process(frame, t) for t, frame, _ in _approach(
        scene, ranges, occluded={3, 4, 5, 6, 7})]
    assert sum(r is not None and r.predicted for r in carried) >= 3


def test_a_real_closing_motion_keeps_its_flow_track(scene):
    # 2.6 m/s closing speed (a 1.5 m/s robot and the leader closing on it): physically possible.
    ranges = np.linspace(2.6, 2.6 - 8 * 2.6 / 30.0, 9)
    tracker = _bounded_tracker(scene)
    results, truths = [], []
    for t, frame, truth in _approach(scene, ranges, occluded={3, 4, 5, 6, 7}):
        results.append(tracker.process(frame, t))
        truths.append(truth)
    assert [r is not None and r.predicted for r in results[3:8]] == [True] * 5
    assert tracker.drift_drops == 0
    for result, truth in zip(results[3:8], truths[3:8], strict=True):
        assert np.linalg.norm(result.position_m - truth) < 0.1
