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
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from swarmhive.config import VisionSpec
from swarmhive.vision.camera import Camera
from swarmhive.vision.detector import Detection, TagDetector
from swarmhive.vision.flow import apply_transform, rigid_transform, select_features, track_features

_FEATURE_BOX_GROW = 0.1  # grow the tag's box by this fraction of its size to select features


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
                 max_features: int = 60):
        self.camera = camera
        self.detector = detector
        self.spec = spec
        self.max_features = int(max_features)
        self.reset()

    def reset(self) -> None:
        """Forget the track: the next frame is searched whole."""
        self._previous: np.ndarray | None = None
        self._points = np.empty((0, 2), np.float32)
        self._corners: np.ndarray | None = None
        self._tag_id = -1
        self._predicted_frames = 0

    @property
    def tracking(self) -> bool:
        return self._corners is not None

    def process(self, gray: np.ndarray, t_capture: float) -> TrackResult | None:
        """One frame (H, W) uint8 captured at `t_capture` (s): the tag, or None."""
        predicted = self._flow_prediction(gray)
        detection: Detection | None = None
        mode: Literal["roi", "full", "flow"] = "full"
        if predicted is not None:
            size = float(np.ptp(predicted, axis=0).max())
            roi = _box(predicted, self.spec.roi_margin_px + 0.2 * size)
            detection = self._best(self.detector.detect(gray, roi))
            mode = "roi"
        can_predict = predicted is not None and (
            self._predicted_frames < self.spec.max_predicted_frames)
        if detection is None and not can_predict:
            detection = self._best(self.detector.detect(gray))
            mode = "full"
        self._previous = gray.copy()
        if detection is not None:
            self._adopt(gray, detection)
            return TrackResult(detection, False, float(t_capture), mode)
        if can_predict and predicted is not None:  # (can_predict implies a prediction)
            rotation, position = self.detector.pose_from_corners(predicted)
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

    def _adopt(self, gray: np.ndarray, detection: Detection) -> None:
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
