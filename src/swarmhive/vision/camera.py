"""The leader's camera: a pinhole model with radial-tangential (OpenCV) distortion.

Frames: points are in the OpenCV camera frame (x right, y down, z forward, metres); pixel
coordinates follow OpenCV's convention (the centre of pixel (u, v) is at integer (u, v), so the
image centre of a W x H sensor is ((W - 1) / 2, (H - 1) / 2)).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from swarmhive.config import CameraSpec


@dataclass(frozen=True)
class Camera:
    """Intrinsics `K` (3, 3) in pixels, distortion `dist` (k1, k2, p1, p2, k3) as OpenCV,
    sensor size in pixels, frame rate (Hz) and exposure time (s)."""

    K: np.ndarray
    dist: np.ndarray
    width: int
    height: int
    fps: float
    exposure_s: float

    @classmethod
    def from_spec(cls, spec: CameraSpec) -> Camera:
        """The calibrated camera where `spec.calibration` is given; else focal lengths from
        the field of view, f = (size / 2) / tan(fov / 2), and the principal point at the
        image centre."""
        calibration = spec.calibration
        if calibration is not None:
            K = np.array([[calibration.fx_px, 0.0, calibration.cx_px],
                          [0.0, calibration.fy_px, calibration.cy_px], [0.0, 0.0, 1.0]])
            return cls(K, np.asarray(calibration.distortion, dtype=float), spec.width_px,
                       spec.height_px, spec.fps, spec.exposure_s)
        fx = 0.5 * spec.width_px / np.tan(np.radians(spec.hfov_deg) / 2.0)
        fy = 0.5 * spec.height_px / np.tan(np.radians(spec.vfov_deg) / 2.0)
        cx, cy = (spec.width_px - 1) / 2.0, (spec.height_px - 1) / 2.0
        K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
        return cls(K, np.asarray(spec.distortion, dtype=float), spec.width_px, spec.height_px,
                   spec.fps, spec.exposure_s)

    @classmethod
    def paper(cls) -> Camera:
        """Raspberry Pi Camera v2.1 in its 640x480, 30 fps mode, 62.2 x 48.8 degree field of
        view (Raspberry Pi camera datasheet; paper, section IV)."""
        return cls.from_spec(CameraSpec())

    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    @property
    def cx(self) -> float:
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        return float(self.K[1, 2])

    @property
    def has_distortion(self) -> bool:
        return bool(np.any(self.dist != 0.0))

    @property
    def frame_period_s(self) -> float:
        return 1.0 / self.fps

    def capture_time(self, frame_index: int | np.ndarray, t_first_s: float = 0.0):
        """Mid-exposure time (s) of frame `frame_index` whose exposure starts at
        `t_first_s + frame_index / fps`: the time a detection from it is stamped with."""
        return t_first_s + np.asarray(frame_index) / self.fps + 0.5 * self.exposure_s

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """Camera-frame points (M, 3), z > 0, -> pixel coordinates (M, 2), distortion applied."""
        points = np.asarray(points_cam, dtype=float).reshape(-1, 3)
        xy = points[:, :2] / points[:, 2:3]
        if self.has_distortion:
            xy = self._distort(xy)
        return xy * [self.fx, self.fy] + [self.cx, self.cy]

    def _distort(self, xy: np.ndarray) -> np.ndarray:
        k1, k2, p1, p2, k3 = self.dist
        x, y = xy[:, 0], xy[:, 1]
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        return np.stack([xd, yd], axis=1)

    def undistort_points(self, pixels: np.ndarray) -> np.ndarray:
        """Distorted pixels (M, 2) -> ideal pinhole pixels (M, 2) of the same camera."""
        pixels = np.asarray(pixels, dtype=float).reshape(-1, 2)
        if not self.has_distortion:
            return pixels
        ideal = cv2.undistortPoints(pixels.reshape(-1, 1, 2), self.K, self.dist, P=self.K)
        return ideal.reshape(-1, 2)

    def rays(self, pixels: np.ndarray) -> np.ndarray:
        """Pixels (M, 2) -> unit-z rays (M, 3) in the camera frame (distortion removed)."""
        ideal = self.undistort_points(pixels)
        xy = (ideal - [self.cx, self.cy]) / [self.fx, self.fy]
        return np.column_stack([xy, np.ones(len(xy))])
