"""Camera calibration from views of a ChArUco board (OpenCV's aruco module).

A ChArUco board is a chessboard with an ArUco marker in every white square: each view
identifies its inner chessboard corners by the markers around them, so a view that shows only
part of the board still counts, and a view's corners carry their board coordinates. The
intrinsics (focal lengths, principal point) and the distortion (k1, k2, p1, p2, k3) are then
fitted to all views at once by `cv2.calibrateCamera` (Zhang's method with Levenberg-Marquardt
refinement), whose RMS reprojection error says how well the model fits.

Pixels are OpenCV's (a pixel's centre at integer coordinates), as in `vision.camera`; the board
frame is OpenCV's for a ChArUco board: the origin at the board's top-left outer corner as
printed, x to the right, y down, z into the board, metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from swarmhive.config.ground_station import BoardSpec, CameraCalibration

# Corners a view needs to count: a pose needs 4 non-collinear points; a few more keep one
# corner's detection error from tilting the view's pose.
MIN_CORNERS = 6
DEFAULT_MIN_VIEWS = 8  # fewer tilted views leave focal length and principal point entangled
COVERAGE_GRID = (8, 6)  # cells across and down the frame for the union coverage


class CalibrationError(ValueError):
    """Calibration input that cannot give a camera (one line); a bad board's errors name no
    option (`charuco_board`: the caller knows where the dictionary came from)."""


def aruco_dictionary(name: str) -> cv2.aruco.Dictionary:
    """cv2.aruco's predefined dictionary `name`, e.g. DICT_5X5_100."""
    code = getattr(cv2.aruco, name, None) if name.startswith("DICT_") else None
    if not isinstance(code, int):
        raise CalibrationError(f"unknown ArUco dictionary {name!r} (cv2.aruco's DICT_ names, "
                               "e.g. DICT_5X5_100, DICT_4X4_250, DICT_APRILTAG_36h11)")
    return cv2.aruco.getPredefinedDictionary(code)


def charuco_board(spec: BoardSpec) -> cv2.aruco.CharucoBoard:
    """The OpenCV board of `spec`; its dictionary must hold a marker for every white square."""
    dictionary = aruco_dictionary(spec.dictionary)
    markers = spec.squares_x * spec.squares_y // 2
    if markers > len(dictionary.bytesList):
        raise CalibrationError(f"{spec.dictionary} has {len(dictionary.bytesList)} markers, a "
                               f"{spec.squares_x}x{spec.squares_y} board needs {markers}")
    return cv2.aruco.CharucoBoard((spec.squares_x, spec.squares_y), spec.square_m,
                                  spec.marker_m, dictionary)


def board_image(spec: BoardSpec, px_per_square: int, margin_px: int = 0) -> np.ndarray:
    """The board as printed (uint8, 255 white, 0 black): `px_per_square` pixels per square,
    `margin_px` of white around it."""
    size = (spec.squares_x * px_per_square + 2 * margin_px,
            spec.squares_y * px_per_square + 2 * margin_px)
    return charuco_board(spec).generateImage(size, marginSize=margin_px, borderBits=1)


@dataclass(frozen=True)
class BoardView:
    """The ChArUco corners found in one image: `object_points` (N, 3) board frame (m),
    `image_points` (N, 2) px, and `coverage`, the share of the frame inside their hull."""

    name: str
    object_points: np.ndarray
    image_points: np.ndarray
    coverage: float

    @property
    def corners(self) -> int:
        return len(self.image_points)


class BoardFinder:
    """Finds a board's ChArUco corners in grayscale images (cv2.aruco.CharucoDetector)."""

    def __init__(self, spec: BoardSpec):
        self.spec = spec
        self.board = charuco_board(spec)
        self._detector = cv2.aruco.CharucoDetector(self.board)

    def find(self, gray: np.ndarray, name: str) -> BoardView | None:
        """The view of the board in `gray`, or None when it shows fewer than MIN_CORNERS
        corners or only corners on one line (no pose, nothing learnt about the camera)."""
        corners, ids, _, _ = self._detector.detectBoard(gray)
        if ids is None or len(ids) < MIN_CORNERS:
            return None
        if self.board.checkCharucoCornersCollinear(ids):
            return None
        # opencv-python's stub wants a sequence of corners; OpenCV takes the (N, 1, 2) array
        # detectBoard returns (its own samples pass it so).
        object_points, image_points = self.board.matchImagePoints(  # type: ignore[call-overload]
            corners, ids)
        image_points = image_points.reshape(-1, 2).astype(np.float64)
        hull = cv2.convexHull(image_points.astype(np.float32))
        coverage = float(cv2.contourArea(hull)) / (gray.shape[0] * gray.shape[1])
        return BoardView(name, object_points.reshape(-1, 3).astype(np.float64), image_points,
                         coverage)


@dataclass(frozen=True)
class CalibrationResult:
    """The fitted camera: `K` (3, 3), `dist` (5,), the RMS reprojection error over all
    corners (px), each view's own RMS error (px), the 1-sigma of fx, fy, cx, cy (px) as
    OpenCV estimates them, and the share of the frame's grid cells any view's corner fell in."""

    width: int
    height: int
    K: np.ndarray
    dist: np.ndarray
    rms_px: float
    views: list[BoardView]
    view_errors_px: np.ndarray
    intrinsics_std_px: np.ndarray
    frame_coverage: float

    def camera_file(self, board: BoardSpec) -> CameraCalibration:
        """What the camera file holds (config.CameraCalibration)."""
        fx, fy, cx, cy = (float(v) for v in (self.K[0, 0], self.K[1, 1], self.K[0, 2],
                                             self.K[1, 2]))
        k1, k2, p1, p2, k3 = (float(v) for v in self.dist)
        return CameraCalibration(width_px=self.width, height_px=self.height, fx_px=fx, fy_px=fy,
                                 cx_px=cx, cy_px=cy, distortion=(k1, k2, p1, p2, k3),
                                 rms_px=float(self.rms_px), views=len(self.views), board=board)


def frame_coverage(views: list[BoardView], width: int, height: int) -> float:
    """Share of the COVERAGE_GRID cells of the frame that hold at least one corner: the
    distortion is only known where corners were seen."""
    cells_x, cells_y = COVERAGE_GRID
    points = np.vstack([v.image_points for v in views])
    col = np.clip((points[:, 0] + 0.5) * cells_x // width, 0, cells_x - 1).astype(int)
    row = np.clip((points[:, 1] + 0.5) * cells_y // height, 0, cells_y - 1).astype(int)
    return len(set(zip(col.tolist(), row.tolist(), strict=True))) / (cells_x * cells_y)


def calibrate(views: list[BoardView], width: int, height: int,
              min_views: int = DEFAULT_MIN_VIEWS) -> CalibrationResult:
    """Fit the pinhole model with OpenCV's five distortion coefficients to `views` of a
    `width` x `height` camera. Raises CalibrationError with fewer than `min_views` views."""
    if len(views) < min_views:
        raise CalibrationError(f"{len(views)} usable board views, calibration needs at least "
                               f"{min_views} (each with {MIN_CORNERS}+ corners, not on a line)")
    object_points = [v.object_points.astype(np.float32) for v in views]
    image_points = [v.image_points.astype(np.float32).reshape(-1, 1, 2) for v in views]
    criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    # The matrix and distortion passed in are outputs only (no CALIB_USE_INTRINSIC_GUESS).
    rms, K, dist, _, _, std_intrinsics, _, view_errors = cv2.calibrateCameraExtended(
        object_points, image_points, (width, height), np.eye(3), np.zeros(5),
        criteria=criteria)
    return CalibrationResult(width, height, K, dist.reshape(-1)[:5], float(rms), list(views),
                             view_errors.reshape(-1), std_intrinsics.reshape(-1)[:4],
                             frame_coverage(views, width, height))
