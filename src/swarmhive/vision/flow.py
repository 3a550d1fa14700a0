"""Lucas-Kanade optical flow and the rigid image motion between consecutive frames.

As the paper does: good features to track in the tag's region, pyramidal LK into the next
frame, and a rotation + uniform scale + translation (cv2.estimateAffinePartial2D, RANSAC)
between the two point sets. The transform predicts where the tag is in the next frame.
Pixels are OpenCV's (x right, y down).
"""

from __future__ import annotations

import cv2
import numpy as np

# LK settings: a 21 px window over 3 pyramid levels follows ~60 px of motion per frame.
_LK_WIN_SIZE = (21, 21)
_LK_MAX_LEVEL = 3
_LK_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.03)
_MIN_POINTS = 6
_RANSAC_THRESHOLD_PX = 2.0


def select_features(gray: np.ndarray, box: tuple[int, int, int, int],
                    max_points: int = 60) -> np.ndarray:
    """Good features (Shi-Tomasi) inside `box` = (x0, y0, x1, y1) -> (M, 2) float32 pixels."""
    height, width = gray.shape
    x0, y0 = max(int(box[0]), 0), max(int(box[1]), 0)
    x1, y1 = min(int(box[2]), width), min(int(box[3]), height)
    if x1 - x0 < 8 or y1 - y0 < 8:
        return np.empty((0, 2), np.float32)
    found = cv2.goodFeaturesToTrack(gray[y0:y1, x0:x1], maxCorners=max_points,
                                    qualityLevel=0.05, minDistance=3, blockSize=5)
    if found is None:
        return np.empty((0, 2), np.float32)
    return (found.reshape(-1, 2) + [x0, y0]).astype(np.float32)


def track_features(previous: np.ndarray, current: np.ndarray, points: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Pyramidal LK from `previous` to `current` frame: (points found (M, 2), ok mask (M,))."""
    if len(points) == 0:
        return points, np.zeros(0, bool)
    found, status, _ = cv2.calcOpticalFlowPyrLK(previous, current,
                                                points.reshape(-1, 1, 2).astype(np.float32),
                                                None, winSize=_LK_WIN_SIZE,
                                                maxLevel=_LK_MAX_LEVEL, criteria=_LK_CRITERIA)
    return found.reshape(-1, 2), status.reshape(-1).astype(bool)


def rigid_transform(source: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Similarity (2, 3) mapping `source` (M, 2) onto `target` (M, 2) by RANSAC, and the
    inlier mask (M,); None with too few points or no consensus."""
    if len(source) < _MIN_POINTS:
        return None
    matrix, inliers = cv2.estimateAffinePartial2D(
        source.reshape(-1, 1, 2), target.reshape(-1, 1, 2), method=cv2.RANSAC,
        ransacReprojThreshold=_RANSAC_THRESHOLD_PX, maxIters=200, confidence=0.99)
    if matrix is None or inliers is None or int(inliers.sum()) < _MIN_POINTS:
        return None
    return matrix, inliers.reshape(-1).astype(bool)


def apply_transform(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a (2, 3) transform to pixels (M, 2)."""
    return np.asarray(points, float) @ matrix[:, :2].T + matrix[:, 2]


def image_motion(previous: np.ndarray, current: np.ndarray, box: tuple[int, int, int, int],
                 max_points: int = 60) -> tuple[np.ndarray, np.ndarray] | None:
    """Features in `box` of `previous`, tracked into `current`, and their rigid transform:
    (matrix (2, 3), inlier points in `current` (K, 2)) or None."""
    points = select_features(previous, box, max_points)
    found, ok = track_features(previous, current, points)
    result = rigid_transform(points[ok], found[ok])
    if result is None:
        return None
    matrix, inliers = result
    return matrix, found[ok][inliers]
