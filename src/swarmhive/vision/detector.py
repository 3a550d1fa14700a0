"""AprilTag 3 detection and pose through pupil-apriltags, with plausibility gates.

Pose: the tag frame as AprilTag (vision/tags.py: x right, y down as seen, z into the tag) in
the OpenCV camera frame. pupil-apriltags puts pixel centres at half-integers (a corner it
reports at 100.5 is OpenCV's 100.0); we convert its corners to OpenCV's convention, so poses
and corners agree with `Camera.project`. The pose is always OpenCV's (solvePnP, IPPE for a
square, refined by Levenberg-Marquardt), never the library's own estimate: that one prints
"Error, more than one new minima found." on stderr for some views, and the
detections (ids, corners, margins) do not depend on it.

A detection in a region of interest is expressed in full-frame pixels and its pose computed
from those corners with the full frame's intrinsics, so it is the same pose the full frame
would give.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from pupil_apriltags import Detector

from swarmhive.vision.camera import Camera
from swarmhive.vision.tags import tag_corners_tag_frame

# pupil-apriltags (AprilTag 3) pixel convention: pixel (u, v) covers [u, u+1) x [v, v+1).
_APRILTAG_PIXEL_OFFSET = 0.5
_ROI_ALIGN_PX = 8  # a multiple of every practical quad_decimate (1, 2, 4)


def corner_residual_px(camera: Camera, tag_size_m: float, corners_px: np.ndarray,
                       rotation: np.ndarray, position_m: np.ndarray) -> float:
    """RMS distance (px) between a detection's corners (4, 2) and the tag's square projected
    with its pose (`rotation` (3, 3) tag -> camera, `position_m` (3,)): how far the quad is
    from a square seen in perspective. Whole tags give under 0.25 px at every range; a tag cut
    by the frame's edge (its white border lost) 1-4 px, its yaw 0.06-0.2 rad off."""
    projected, _ = cv2.projectPoints(tag_corners_tag_frame(tag_size_m),
                                     cv2.Rodrigues(np.asarray(rotation, float))[0],
                                     np.asarray(position_m, float), camera.K, camera.dist)
    residual = projected.reshape(-1, 2) - np.asarray(corners_px, float)
    return float(np.sqrt(np.mean(np.sum(residual * residual, axis=1))))


class PupilDetector(Detector):
    """pupil-apriltags' Detector with its destructor fixed: the original destroys the tag
    families before the detector, whose destructor still reads them, and crashes the process
    now and then (pupil-labs/apriltags issues #46 and #52; the order fixed as in
    duckietown/lib-dt-apriltags pull request #26)."""

    # Set by pupil_apriltags.Detector.__init__ (ctypes handles); declared for the checker.
    tag_detector_ptr: Any
    tag_families: dict[str, Any]

    def __del__(self) -> None:
        if getattr(self, "tag_detector_ptr", None) is None:
            return
        self.libc.apriltag_detector_destroy.restype = None
        self.libc.apriltag_detector_destroy(self.tag_detector_ptr)
        self.tag_detector_ptr = None
        for family, tag_family in self.tag_families.items():
            destroy = getattr(self.libc, f"{family}_destroy")
            destroy.restype = None
            destroy(tag_family)
        self.tag_families = {}


@dataclass(frozen=True)
class Detection:
    """One tag seen in one frame.

    `corners_px` (4, 2): OpenCV pixels, AprilTag order (bottom-left, bottom-right, top-right,
    top-left of the tag as seen). `position_m` (3,): tag centre in the camera frame (m).
    `rotation` (3, 3): tag frame -> camera frame. `decision_margin`: AprilTag's decoding
    confidence (grey levels, higher is better)."""

    tag_id: int
    corners_px: np.ndarray
    position_m: np.ndarray
    rotation: np.ndarray
    decision_margin: float

    @property
    def range_m(self) -> float:
        return float(np.linalg.norm(self.position_m))


class TagDetector:
    """Finds the tags `tag_ids` of `family` in grayscale frames of `camera`.

    `quad_decimate` and `threads` are AprilTag's own settings (decimation of the quad search,
    worker threads). Detections are gated: ids outside `tag_ids`, more than `max_hamming`
    corrected bits, range beyond `max_range_m`, a tag seen from behind or edge-on (its face
    normal within `min_view_cos` of perpendicular to the line of sight), and degenerate quads
    (an edge under `min_edge_px` or a non-convex corner order) are dropped.
    """

    def __init__(self, camera: Camera, tag_size_m: float = 0.166, tag_ids: tuple[int, ...] = (0,),
                 family: str = "tag36h11", quad_decimate: float = 2.0, threads: int = 1,
                 max_range_m: float = 6.0, max_hamming: int = 2, min_view_cos: float = 0.1,
                 min_edge_px: float = 4.0):
        if family != "tag36h11":
            raise ValueError(f"family {family!r}: only tag36h11 is supported")
        self.camera = camera
        self.tag_size_m = float(tag_size_m)
        self.tag_ids = frozenset(int(i) for i in tag_ids)
        self.family = family
        self.quad_decimate = float(quad_decimate)
        self.threads = int(threads)
        self.max_range_m = float(max_range_m)
        self.max_hamming = int(max_hamming)
        self.min_view_cos = float(min_view_cos)
        self.min_edge_px = float(min_edge_px)
        # refine_edges and decode_sharpening as AprilTag 3's defaults (apriltag.h).
        self._detector = PupilDetector(families=family, nthreads=self.threads,
                                  quad_decimate=self.quad_decimate, quad_sigma=0.0,
                                  refine_edges=1, decode_sharpening=0.25)
        self._object_corners = tag_corners_tag_frame(self.tag_size_m)

    @classmethod
    def from_scenario(cls, camera: Camera, scenario) -> TagDetector:
        """The detector a scenario's tag and vision sections configure (sim and hardware)."""
        vision = scenario.vision
        return cls(camera, tag_size_m=scenario.tag.size_m, tag_ids=(scenario.tag.tag_id,),
                   family=scenario.tag.family, quad_decimate=vision.quad_decimate,
                   threads=vision.threads, max_range_m=vision.max_range_m)

    def detect(self, gray: np.ndarray, roi: tuple[int, int, int, int] | None = None
               ) -> list[Detection]:
        """Detect in `gray` (H, W) uint8, or only in `roi` = (x0, y0, x1, y1) pixels (x1, y1
        exclusive, clipped to the frame). Returns gated detections in full-frame pixels."""
        if gray.dtype != np.uint8 or gray.ndim != 2:
            raise ValueError("TagDetector.detect needs a 2-D uint8 grayscale image")
        x0, y0 = 0, 0
        image = gray
        if roi is not None:
            height, width = gray.shape
            # Align the crop to the decimation grid so that the quad search sees the same
            # decimated pixels as in the full frame (the ROI pose then equals the full one).
            x0 = max(int(roi[0]) // _ROI_ALIGN_PX * _ROI_ALIGN_PX, 0)
            y0 = max(int(roi[1]) // _ROI_ALIGN_PX * _ROI_ALIGN_PX, 0)
            x1 = min(-(-int(roi[2]) // _ROI_ALIGN_PX) * _ROI_ALIGN_PX, width)
            y1 = min(-(-int(roi[3]) // _ROI_ALIGN_PX) * _ROI_ALIGN_PX, height)
            if x1 - x0 < 16 or y1 - y0 < 16:
                return []
            image = np.ascontiguousarray(gray[y0:y1, x0:x1])
        raw = self._detector.detect(image, estimate_tag_pose=False)
        detections = []
        for found in raw:
            if found.tag_id not in self.tag_ids or found.hamming > self.max_hamming:
                continue
            corners = np.asarray(found.corners, dtype=float) - _APRILTAG_PIXEL_OFFSET + [x0, y0]
            if not self._quad_ok(corners):
                continue
            # Full-frame corners with the full frame's intrinsics: the same pose as the full
            # frame would give, whatever the region of interest.
            rotation, position = self.pose_from_corners(corners)
            if not self._pose_ok(position, rotation):
                continue
            detections.append(Detection(int(found.tag_id), corners, position, rotation,
                                        float(found.decision_margin)))
        return detections

    def pose_from_corners(self, corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tag pose (rotation (3, 3), position (3,)) from corners (4, 2) in OpenCV pixels, with
        the camera's distortion: IPPE for a square, refined by Levenberg-Marquardt."""
        cam = self.camera
        ok, rvec, tvec = cv2.solvePnP(self._object_corners, corners.reshape(-1, 1, 2), cam.K,
                                      cam.dist, flags=cv2.SOLVEPNP_IPPE_SQUARE)
        if not ok:
            return np.eye(3), np.full(3, np.inf)
        rvec, tvec = cv2.solvePnPRefineLM(self._object_corners, corners.reshape(-1, 1, 2),
                                          cam.K, cam.dist, rvec, tvec)
        return cv2.Rodrigues(rvec)[0], tvec.reshape(3)

    def _quad_ok(self, corners: np.ndarray) -> bool:
        edges = np.roll(corners, -1, axis=0) - corners
        if np.min(np.linalg.norm(edges, axis=1)) < self.min_edge_px:
            return False
        cross = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(
            edges, -1, axis=0)[:, 0]
        return bool(np.all(cross > 0) or np.all(cross < 0))

    def _pose_ok(self, position: np.ndarray, rotation: np.ndarray) -> bool:
        distance = float(np.linalg.norm(position))
        if not np.isfinite(distance) or position[2] <= 0 or distance > self.max_range_m:
            return False
        # The tag's z axis points into the tag: seen from the front it points along the ray.
        view_cos = float(rotation[:, 2] @ position) / distance
        return view_cos >= self.min_view_cos
