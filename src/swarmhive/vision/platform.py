"""From a tag pose in the leader's camera to the platform's pose in the world.

Chain of frames: world <- leader body (motion capture at the frame's capture time) <- camera
(`geometry.camera_in_body`) <- tag (the detection) <- platform (`tags.tag_in_platform`, the
same fixed transform the renderer draws the tag with).

The chain is composed on plain floats, with scipy Rotation's own arithmetic (its Cython
backend: quaternions from the matrix and normalised as it does, products in its order, and
the rotations applied by the same np.matmul): a Rotation costs tens of microseconds per call,
and the ground station does this for every detection. The numbers are scipy's, bit for bit
(tests/vision/test_platform.py compares the two on drawn poses); an input scipy would refuse
or repair (not finite, a zero quaternion, a matrix not orthogonal to 1e-12) goes through
scipy itself.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy.spatial.transform import Rotation

from swarmhive.config import TagSpec
from swarmhive.geometry import Pose
from swarmhive.vision.tags import tag_in_platform

Quat = tuple[float, float, float, float]
Vec = tuple[float, float, float]
# Rotation.from_matrix orthogonalises (SVD) a matrix whose Gramian is not within 1e-12 of
# the identity (np.isclose: 1e-12 + 1e-5 on the diagonal); inside these bounds, summed in
# another order, a matrix is surely within numpy's, and outside it is left to scipy.
_GRAM_OFF_DIAGONAL = 0.9e-12
_GRAM_DIAGONAL = 0.9e-5


def platform_from_detection(det_position_m: np.ndarray, det_rotation: np.ndarray,
                            leader_position: np.ndarray, leader_quat: np.ndarray,
                            camera_in_body: Pose, tag_spec: TagSpec) -> tuple[np.ndarray, float]:
    """The pad centre (3,) in the world (m, on the pad surface) and the platform's heading
    (rad, yaw of its x axis), from the tag's pose in the camera frame (`det_position_m` (3,),
    `det_rotation` (3, 3) tag -> camera) and the leader's pose in the world at capture time
    (`leader_position` (3,), `leader_quat` (4,) x, y, z, w)."""
    leader_p = _vector(leader_position)
    det_p = _vector(det_position_m)
    q_world_body = _normalized(_floats(leader_quat, 4))
    q_cam_tag = _quat_from_matrix(det_rotation)
    if leader_p is None or det_p is None or q_world_body is None or q_cam_tag is None:
        return _platform_from_detection_scipy(det_position_m, det_rotation, leader_position,
                                              leader_quat, camera_in_body, tag_spec)
    q_body_cam, p_body_cam = _camera_floats(camera_in_body)
    q_tag_platform, p_tag_platform = _platform_in_tag(tag_spec)
    # Pose.compose: the child's position rotated into the parent, plus the parent's; the
    # rotations' product normalised. The rotations do not depend on the positions, so the four
    # products with a vector are one matmul of (4, 3, 3) by (4, 3, 1).
    q_world_cam = _unit(_compose(q_world_body, q_body_cam))
    q_world_tag = _unit(_compose(q_world_cam, q_cam_tag))
    q_world_platform = _unit(_compose(q_world_tag, q_tag_platform))
    matrices = np.array([_matrix(q_world_body), _matrix(q_world_cam), _matrix(q_world_tag),
                         _matrix(q_world_platform)])
    vectors = np.array([p_body_cam, det_p, p_tag_platform, (1.0, 0.0, 0.0)])
    rotated = np.matmul(matrices, vectors[:, :, None])[:, :, 0]
    position = rotated[0] + np.array(leader_p)  # the camera in the world
    position = rotated[1] + position  # the tag
    position = rotated[2] + position  # the platform
    heading = rotated[3]
    # The heading of the x axis projected on the floor: a tilted pose estimate (the tag's pitch
    # is its least well observed angle) does not leak into the yaw through Euler angles.
    return position, float(np.arctan2(heading[1], heading[0]))


def _platform_from_detection_scipy(det_position_m, det_rotation, leader_position, leader_quat,
                                   camera_in_body: Pose, tag_spec: TagSpec):
    """platform_from_detection with scipy Rotations: the inputs the float chain leaves to it."""
    world_from_body = Pose(np.asarray(leader_position, dtype=float),
                           Rotation.from_quat(leader_quat))
    cam_from_tag = Pose(np.asarray(det_position_m, dtype=float).reshape(3),
                        Rotation.from_matrix(np.asarray(det_rotation, dtype=float)))
    world_from_platform = (world_from_body.compose(camera_in_body).compose(cam_from_tag)
                           .compose(tag_in_platform(tag_spec).inverse()))
    heading = world_from_platform.rotation.apply([1.0, 0.0, 0.0])
    return world_from_platform.position, float(np.arctan2(heading[1], heading[0]))


def _floats(values, size: int) -> list[float] | None:
    """`values` flattened to `size` finite floats, or None."""
    flat = np.asarray(values, dtype=float).ravel().tolist()
    if len(flat) != size or not all(map(math.isfinite, flat)):
        return None
    return flat


def _vector(values) -> Vec | None:
    flat = _floats(values, 3)
    return None if flat is None else (flat[0], flat[1], flat[2])


def _normalized(q) -> Quat | None:
    """scipy's normalisation of a quaternion (x, y, z, w); None for a zero one."""
    if q is None or _norm4(q) == 0.0:
        return None
    return _unit(q)


def _norm4(q) -> float:
    x, y, z, w = q
    return math.sqrt((x * x + y * y + z * z) + w * w)


def _unit(q) -> Quat:
    """scipy's normalisation of a quaternion that is not zero (a product of unit ones)."""
    norm = _norm4(q)
    return (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm)


def _compose(p: Quat, q: Quat) -> Quat:
    """The product p * q, as scipy's compose_quat computes it (before normalising)."""
    cross = (p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0])
    return (p[3] * q[0] + q[3] * p[0] + cross[0],
            p[3] * q[1] + q[3] * p[1] + cross[1],
            p[3] * q[2] + q[3] * p[2] + cross[2],
            p[3] * q[3] - p[0] * q[0] - p[1] * q[1] - p[2] * q[2])


def _matrix(q: Quat) -> tuple[Vec, Vec, Vec]:
    """Rotation.as_matrix of a unit quaternion, entry for entry."""
    x, y, z, w = q
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    return ((x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw)),
            (2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw)),
            (2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2))


def _quat_from_matrix(matrix) -> Quat | None:
    """Rotation.from_matrix's quaternion of a rotation matrix (3, 3), for matrices it takes
    as they are (finite, orthogonal within _GRAM_*, positive determinant); None otherwise."""
    flat = _floats(matrix, 9)
    if flat is None:
        return None
    m = (flat[0:3], flat[3:6], flat[6:9])
    for a in range(3):
        for b in range(3):
            gram = m[a][0] * m[b][0] + m[a][1] * m[b][1] + m[a][2] * m[b][2]
            if abs(gram - (1.0 if a == b else 0.0)) > (
                    _GRAM_DIAGONAL if a == b else _GRAM_OFF_DIAGONAL):
                return None
    det = (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
           - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
           + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))
    if not det > 0.5:  # orthogonal: +-1; a reflection is scipy's to refuse
        return None
    decision = (m[0][0], m[1][1], m[2][2], m[0][0] + m[1][1] + m[2][2])
    choice = 0
    for k in range(1, 4):  # the first largest, as scipy's argmax
        if decision[k] > decision[choice]:
            choice = k
    quat = [0.0, 0.0, 0.0, 0.0]
    if choice != 3:
        i = choice
        j, k = (i + 1) % 3, (i + 2) % 3
        quat[i] = 1 - decision[3] + 2 * m[i][i]
        quat[j] = m[j][i] + m[i][j]
        quat[k] = m[k][i] + m[i][k]
        quat[3] = m[k][j] - m[j][k]
    else:
        quat[0] = m[2][1] - m[1][2]
        quat[1] = m[0][2] - m[2][0]
        quat[2] = m[1][0] - m[0][1]
        quat[3] = 1 + decision[3]
    return _normalized(quat)


def _pose_floats(pose: Pose) -> tuple[Quat, Vec]:
    """A Pose's rotation quaternion (as scipy holds it) and position, as floats."""
    x, y, z, w = pose.rotation.as_quat().tolist()
    px, py, pz = np.asarray(pose.position, dtype=float).tolist()
    return (x, y, z, w), (px, py, pz)


# The camera mount _camera_floats last converted, and its floats: a ground station passes its one
# mount with every detection, and scipy's as_quat is a tenth of this function's time.
_LAST_MOUNT: list = [None, None]


def _camera_floats(camera_in_body: Pose) -> tuple[Quat, Vec]:
    """_pose_floats of a camera mount, converted once while the same Pose object comes back
    (a Pose is frozen: the ground station builds its mount once and never changes it)."""
    if _LAST_MOUNT[0] is not camera_in_body:
        _LAST_MOUNT[:] = [camera_in_body, _pose_floats(camera_in_body)]
    return _LAST_MOUNT[1]


@lru_cache(maxsize=16)
def _platform_in_tag(tag: TagSpec) -> tuple[Quat, Vec]:
    """tag_in_platform(tag).inverse() as floats, computed by scipy once per tag (a frozen
    config: equal tags are one key)."""
    return _pose_floats(tag_in_platform(tag).inverse())
