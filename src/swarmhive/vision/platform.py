"""From a tag pose in the leader's camera to the platform's pose in the world.

Chain of frames: world <- leader body (motion capture at the frame's capture time) <- camera
(`geometry.camera_in_body`) <- tag (the detection) <- platform (`tags.tag_in_platform`, the
same fixed transform the renderer draws the tag with).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from swarmhive.config import TagSpec
from swarmhive.geometry import Pose
from swarmhive.vision.tags import tag_in_platform


def platform_from_detection(det_position_m: np.ndarray, det_rotation: np.ndarray,
                            leader_position: np.ndarray, leader_quat: np.ndarray,
                            camera_in_body: Pose, tag_spec: TagSpec) -> tuple[np.ndarray, float]:
    """The pad centre (3,) in the world (m, on the pad surface) and the platform's heading
    (rad, yaw of its x axis), from the tag's pose in the camera frame (`det_position_m` (3,),
    `det_rotation` (3, 3) tag -> camera) and the leader's pose in the world at capture time
    (`leader_position` (3,), `leader_quat` (4,) x, y, z, w)."""
    world_from_body = Pose(np.asarray(leader_position, dtype=float),
                           Rotation.from_quat(leader_quat))
    cam_from_tag = Pose(np.asarray(det_position_m, dtype=float).reshape(3),
                        Rotation.from_matrix(np.asarray(det_rotation, dtype=float)))
    world_from_platform = (world_from_body.compose(camera_in_body).compose(cam_from_tag)
                           .compose(tag_in_platform(tag_spec).inverse()))
    heading = world_from_platform.rotation.apply([1.0, 0.0, 0.0])
    # The heading of the x axis projected on the floor: a tilted pose estimate (the tag's pitch
    # is its least well observed angle) does not leak into the yaw through Euler angles.
    return world_from_platform.position, float(np.arctan2(heading[1], heading[0]))
