"""swarmhive.vision: the leader's camera, AprilTag 3 detection and pose, optical-flow tracking.

Public API:
- `Camera` (`Camera.paper()`, `Camera.from_spec(spec)`): pinhole + OpenCV distortion, `K`,
  `dist`, `width`, `height`, `fps`, `project(points_cam)`.
- `TagDetector(camera, tag_size_m, tag_ids, family, quad_decimate, threads).detect(gray, roi)`
  -> list of `Detection` (`tag_id`, `corners_px` (4, 2), `position_m` (3,) and `rotation`
  (3, 3) of the tag in the OpenCV camera frame, `decision_margin`).
- `LeaderTracker(camera, detector, spec).process(gray, t_capture)` -> `TrackResult` or None.
- `PiLatencyModel(spec, rng).sample()` -> seconds from capture to the ground station.
- `platform_from_detection(...)` -> pad centre in the world and the platform's heading.
- `corner_residual_px(camera, tag_size_m, corners_px, rotation, position_m)`: how far a
  detection's quad is from the tag's square under its pose (RMS px).
- `tag_in_platform(tag_spec)`: the tag's fixed pose on the platform.
- `calibration.BoardFinder(board).find(gray, name)` -> `BoardView` (ChArUco corners) and
  `calibration.calibrate(views, width, height)` -> `CalibrationResult` (K, dist, RMS error).
Frames and the tag convention: see `swarmhive.vision.tags`.
"""

from swarmhive.vision.camera import Camera
from swarmhive.vision.detector import Detection, TagDetector, corner_residual_px
from swarmhive.vision.latency import PiLatencyModel
from swarmhive.vision.platform import platform_from_detection
from swarmhive.vision.tags import tag_in_platform
from swarmhive.vision.tracker import FlowMotionBound, LeaderTracker, TrackResult

__all__ = ["Camera", "Detection", "FlowMotionBound", "LeaderTracker", "PiLatencyModel",
           "TagDetector", "TrackResult", "corner_residual_px", "platform_from_detection",
           "tag_in_platform"]
