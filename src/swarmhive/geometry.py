"""Frames, rotations and poses. Quaternions are scipy order (x, y, z, w) everywhere inside.

World frame: right-handed, z up, the robot starts at the origin heading +x (simulated: turned
by `robot.heading_rad`). The platform frame has its origin at the pad centre on the pad
surface, x forward along the robot's heading.
Camera frame as OpenCV (x right, y down, z forward).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import overload

import numpy as np
from scipy.spatial.transform import Rotation

# Body (x forward, y left, z up) to an OpenCV camera looking along body +x with no pitch:
# camera z = body x, camera x = -body y, camera y = -body z.
BODY_TO_CAMERA_LEVEL = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])


@dataclass(frozen=True)
class Pose:
    """A rigid pose: `position` (3,) in metres and `rotation` (scipy Rotation)."""

    position: np.ndarray
    rotation: Rotation

    def transform(self, points: np.ndarray) -> np.ndarray:
        """Points (..., 3) expressed in this pose's frame -> parent frame."""
        return self.rotation.apply(points) + self.position

    def inverse(self) -> Pose:
        inv = self.rotation.inv()
        return Pose(-inv.apply(self.position), inv)

    def compose(self, child: Pose) -> Pose:
        """self * child: the child's pose (given in this frame) in the parent frame."""
        return Pose(self.transform(child.position), self.rotation * child.rotation)

    @property
    def yaw(self) -> float:
        return float(yaw_of(self.rotation.as_quat()))


# Up to this many rows yaw_of's arithmetic runs on floats: numpy's cost per call would be most of
# the work (the ground station reads its drones' yaws every tick).
_FEW_ROWS = 10


STANDARD_GRAVITY_MPS2 = 9.81
# Past this tilt (thrust axis z under cos 60 degrees) a drone is not flying on its thrust:
# tumbling, on its side, or cut and falling; it gets no thrust acceleration.
_MIN_THRUST_AXIS_Z = 0.5


def tilt_accelerations(quaternions: np.ndarray) -> np.ndarray:
    """(N, 3) m/s^2: the horizontal acceleration each attitude's thrust gives a drone holding
    its height, g times the thrust axis's horizontal part over its vertical one (x, y; z 0),
    for quaternions (N, 4) (x, y, z, w). Drag and wind are not in it: a drone leaning into
    a steady wind reads the wind's push."""
    q = np.asarray(quaternions, dtype=float).reshape(-1, 4)
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    axis_x, axis_y = 2.0 * (x * z + y * w), 2.0 * (y * z - x * w)
    axis_z = 1.0 - 2.0 * (x * x + y * y)
    flying = np.isfinite(axis_x + axis_y + axis_z) & (axis_z >= _MIN_THRUST_AXIS_Z)
    scale = np.where(flying, STANDARD_GRAVITY_MPS2 / np.where(flying, axis_z, 1.0), 0.0)
    out = np.zeros((len(q), 3))
    out[:, 0] = np.where(flying, axis_x, 0.0) * scale
    out[:, 1] = np.where(flying, axis_y, 0.0) * scale
    return out


def yaw_of(quaternions: np.ndarray) -> np.ndarray:
    """Heading (rad) of quaternions (..., 4) in (x, y, z, w): the body x axis in the xy plane."""
    q = np.asarray(quaternions, dtype=float)
    if q.ndim == 2 and len(q) <= _FEW_ROWS:
        # A swarm's few drones: the same products and sums on floats, numpy's arctan2 on them.
        rows = q.tolist()
        return np.arctan2([2.0 * (w * z + x * y) for x, y, z, w in rows],
                          [1.0 - 2.0 * (y * y + z * z) for x, y, z, w in rows])
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]  # moveaxis's views, cheaper
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quat_from_yaw(yaw: np.ndarray | float) -> np.ndarray:
    """Quaternions (..., 4) for a pure rotation about z."""
    half = 0.5 * np.asarray(yaw, dtype=float)
    zeros = np.zeros_like(half)
    return np.stack([zeros, zeros, np.sin(half), np.cos(half)], axis=-1)


def rot_z(yaw: np.ndarray | float) -> np.ndarray:
    """Rotation matrices (..., 3, 3) about z."""
    c, s = np.cos(yaw), np.sin(yaw)
    zeros, ones = np.zeros_like(c), np.ones_like(c)
    rows = [np.stack([c, -s, zeros], -1), np.stack([s, c, zeros], -1),
            np.stack([zeros, zeros, ones], -1)]
    return np.stack(rows, -2)


@overload
def wrap_angle(angle: float) -> float: ...  # a numpy float64, which is a float
@overload
def wrap_angle(angle: np.ndarray) -> np.ndarray: ...
def wrap_angle(angle: np.ndarray | float) -> np.ndarray | float:
    """Wrap to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def coordinated_turn_xy(x: float, y: float, vx: float, vy: float, yaw_rate: float,
                        dt: float) -> tuple[float, float]:
    """Where a body at (x, y) m moving at (vx, vy) m/s is `dt` s later if its velocity turns
    at `yaw_rate` rad/s (a differential drive moves along its heading): the coordinated turn
    the platform estimator predicts with. Straight within 1e-9 rad of turn."""
    w = yaw_rate
    if abs(w * dt) < 1e-9:
        return x + vx * dt, y + vy * dt
    s, c = math.sin(w * dt) / w, (1.0 - math.cos(w * dt)) / w
    return x + s * vx - c * vy, y + s * vy + c * vx


def camera_in_body(pitch_down_rad: float, mount_m: np.ndarray) -> Pose:
    """The camera's pose in the body frame: forward-looking, pitched down by `pitch_down_rad`."""
    # Pitching the nose down is a positive rotation about body +y.
    body_from_level_camera = Rotation.from_matrix(BODY_TO_CAMERA_LEVEL.T)
    pitch = Rotation.from_rotvec([0.0, pitch_down_rad, 0.0])
    return Pose(np.asarray(mount_m, dtype=float), pitch * body_from_level_camera)


def polyline_corners(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A polyline's legs (n-1,) m, their headings (n-1,) rad and the turn at each interior
    corner (n-2,) rad, counter-clockwise positive, in (-pi, pi]. `points` (n, 2), n >= 2."""
    legs = np.diff(np.asarray(points, dtype=float), axis=0)
    lengths = np.hypot(legs[:, 0], legs[:, 1])
    headings = np.arctan2(legs[:, 1], legs[:, 0])
    turns = np.angle(np.exp(1j * np.diff(headings)))
    return lengths, headings, turns


def fillet_tangent_lengths(turns: np.ndarray, radius_m: float) -> np.ndarray:
    """How far before and after each corner a circular fillet of `radius_m` leaves and
    rejoins the straight legs: R tan(|turn| / 2) (m)."""
    return radius_m * np.tan(0.5 * np.abs(turns))
