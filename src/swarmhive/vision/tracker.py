"""The leader's vision pipeline as it runs on the Pi: detect, then track with optical flow.

Per frame:
1. If a track exists, Lucas-Kanade flow carries the features of the previous frame into this
   one; their rigid transform (RANSAC) moves the tag's last corners to a predicted position.
2. AprilTag 3 searches only a region of interest around the predicted corners.
3. If the ROI holds no tag, the flow prediction stands in for up to
   `VisionSpec.max_predicted_frames` frames (blur, partial occlusion), marked `predicted`;
   its pose comes from the predicted corners.
4. Without a track (none yet, flow failed, or the prediction budget spent) AprilTag searches
   the full frame.
After each real detection the features are re-selected on the tag, so flow follows the tag
(not the floor) and the prediction error does not accumulate.

Drift gate. A flow-carried pose whose range to the tag changed since the last decoded one by
more than the platform and the leader could have moved it (`FlowMotionBound`) is dropped and
the track with it: the next frame is searched whole. The gate compares ranges, |position|,
because the range is the one part of the camera-frame pose the leader's own rotation leaves
unchanged: the Pi has no leader pose, and a camera that turns sweeps the tag across the image
(its camera-frame position by range x angle turned) at any speed its yaw rate allows, so a
bound on the position itself would have to pass everything. The range changes only with the
two bodies' relative translation, which the declared platform prior and the leader's speed
limit bound, and it is the tag's best-measured quantity.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from swarmhive.config import VisionSpec
from swarmhive.config.ground_station import GroundStationSections
from swarmhive.vision.camera import Camera
from swarmhive.vision.detector import Detection, TagDetector
from swarmhive.vision.flow import apply_transform, rigid_transform, select_features, track_features

_FEATURE_BOX_GROW = 0.1  # grow the tag's box by this fraction of its size to select features


@dataclass(frozen=True)
class FlowMotionBound:
    """How fast the camera-to-tag range can change: the tag's top speed (the platform's
    declared top speed with its yaw rate swinging the tag about the pad centre, m/s), the
    leader's top speed (m/s), and a noise margin of `margin_m` plus `margin_per_m` times the
    range (m): the range of two decoded fixes differs by a few cm at 4 m (docs/benchmarks.md)."""

    platform_speed_mps: float
    platform_yaw_rate_rad_s: float
    tag_lever_m: float
    leader_speed_mps: float
    margin_m: float = 0.03
    margin_per_m: float = 0.015

    @classmethod
    def from_sections(cls, sections: GroundStationSections) -> FlowMotionBound:
        """The bound a ground-station configuration (or a scenario) declares: its platform
        prior, the tag's offset from the pad centre and the planner's speed limit."""
        return cls(platform_speed_mps=sections.platform.max_speed_mps,
                   platform_yaw_rate_rad_s=sections.platform.max_yaw_rate_rad_s,
                   tag_lever_m=float(np.hypot(*sections.tag.position_m[:2])),
                   leader_speed_mps=sections.planner.max_velocity_mps)

    def max_range_change_m(self, dt_s: float, range_m: float) -> float:
        # A differential drive moves along its heading and the tag sits on that axis, so the
        # tag's velocity is the drive's plus a perpendicular swing: their norm bounds it.
        tag_speed = float(np.hypot(self.platform_speed_mps,
                                   self.platform_yaw_rate_rad_s * self.tag_lever_m))
        closing = tag_speed + self.leader_speed_mps
        return closing * abs(dt_s) + self.margin_m + self.margin_per_m * range_m


@dataclass(frozen=True)
class TrackResult:
    """The tag in one frame: the `Detection` (decoded, or its outline carried by the flow and
    its pose re-solved from it), the frame's capture time (s), whether it is a flow prediction,
    and how it was found ("roi", "full" or "flow")."""

    detection: Detection
    predicted: bool
    t_capture: float
    mode: Literal["roi", "full", "flow"]

    @property
    def tag_id(self) -> int:
        return self.detection.tag_id

    @property
    def corners_px(self) -> np.ndarray:
        return self.detection.corners_px  # (4, 2) OpenCV pixels, AprilTag order

    @property
    def position_m(self) -> np.ndarray:
        return self.detection.position_m  # (3,) tag centre in the camera frame

    @property
    def rotation(self) -> np.ndarray:
        return self.detection.rotation  # (3, 3) tag frame -> camera frame

    @property
    def decision_margin(self) -> float:
        return self.detection.decision_margin


def _box(corners: np.ndarray, grow_px: float) -> tuple[int, int, int, int]:
    low = np.floor(corners.min(axis=0) - grow_px).astype(int)
    high = np.ceil(corners.max(axis=0) + grow_px).astype(int) + 1
    return int(low[0]), int(low[1]), int(high[0]), int(high[1])


class LeaderTracker:
    """Stateful tracker of one tag in the frames of one camera (call `process` per frame)."""

    def __init__(self, camera: Camera, detector: TagDetector, spec: VisionSpec,
                 max_features: int = 60, motion_bound: FlowMotionBound | None = None):
        self.camera = camera
        self.detector = detector
        self.spec = spec
        self.max_features = int(max_features)
        self.motion_bound = motion_bound  # None: flow-carried poses are not gated
        self.drift_drops = 0  # flow-carried poses dropped as faster than the bound
        self.reset()

    def reset(self) -> None:
        """Forget the track: the next frame is searched whole."""
        self._previous: np.ndarray | None = None
        self._points = np.empty((0, 2), np.float32)
        self._corners: np.ndarray | None = None
        self._tag_id = -1
        self._predicted_frames = 0
        self._last_fix: tuple[float, float] | None = None  # (t_capture s, range m) decoded
        # The region the detector searched in the last frame, (x0, y0, x1, y1) pixels, or
        # None when it searched the whole frame (for the flight log's image annotations).
        self.last_roi: tuple[int, int, int, int] | None = None

    @property
    def tracking(self) -> bool:
        return self._corners is not None

    def process(self, gray: np.ndarray, t_capture: float) -> TrackResult | None:
        """One frame (H, W) uint8 captured at `t_capture` (s): the tag, or None."""
        predicted = self._flow_prediction(gray)
        detection: Detection | None = None
        mode: Literal["roi", "full", "flow"] = "full"
        self.last_roi = None
        if predicted is not None:
            size = float(np.ptp(predicted, axis=0).max())
            roi = _box(predicted, self.spec.roi_margin_px + 0.2 * size)
            detection = self._best(self.detector.detect(gray, roi))
            mode = "roi"
            self.last_roi = roi
        can_predict = predicted is not None and (
            self._predicted_frames < self.spec.max_predicted_frames)
        if detection is None and not can_predict:
            detection = self._best(self.detector.detect(gray))
            mode = "full"
            self.last_roi = None
        self._previous = gray.copy()
        if detection is not None:
            self._adopt(gray, detection, float(t_capture))
            return TrackResult(detection, False, float(t_capture), mode)
        if can_predict and predicted is not None:  # (can_predict implies a prediction)
            rotation, position = self.detector.pose_from_corners(predicted)
            if self._drifted(position, float(t_capture)):
                self.drift_drops += 1
                self._corners = None
                self._points = np.empty((0, 2), np.float32)
                return None
            self._corners = predicted
            self._predicted_frames += 1
            carried = Detection(self._tag_id, predicted, position, rotation, 0.0)
            return TrackResult(carried, True, float(t_capture), "flow")
        self._corners = None
        self._points = np.empty((0, 2), np.float32)
        return None

    def _flow_prediction(self, gray: np.ndarray) -> np.ndarray | None:
        """The last corners moved by the flow's rigid transform into `gray`, or None."""
        if self._previous is None or self._corners is None or len(self._points) == 0:
            return None
        found, ok = track_features(self._previous, gray, self._points)
        fit = rigid_transform(self._points[ok], found[ok])
        if fit is None:
            self._points = np.empty((0, 2), np.float32)
            return None
        matrix, inliers = fit
        self._points = found[ok][inliers]
        return apply_transform(matrix, self._corners)

    def _drifted(self, position: np.ndarray, t_capture: float) -> bool:
        """Whether a flow-carried tag position (3,) at t_capture is out of the range the last
        decoded fix and the motion bound allow."""
        if self.motion_bound is None or self._last_fix is None:
            return False
        t_fix, range_fix = self._last_fix
        change = abs(float(np.linalg.norm(position)) - range_fix)
        return change > self.motion_bound.max_range_change_m(t_capture - t_fix, range_fix)

    def _adopt(self, gray: np.ndarray, detection: Detection, t_capture: float) -> None:
        self._last_fix = (t_capture, float(np.linalg.norm(detection.position_m)))
        self._corners = detection.corners_px
        self._tag_id = detection.tag_id
        self._predicted_frames = 0
        size = float(np.ptp(detection.corners_px, axis=0).max())
        self._points = select_features(gray, _box(detection.corners_px, _FEATURE_BOX_GROW * size),
                                       self.max_features)

    @staticmethod
    def _best(detections: list[Detection]) -> Detection | None:
        if not detections:
            return None
        return max(detections, key=lambda d: d.decision_margin)
