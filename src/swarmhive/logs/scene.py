"""What the flight log draws besides the poses: the leader camera's calibration and mount, and
the 3-D scene (drones, robot, pad with its slots, tag), all from the ground station's own
configuration (what a lab declares), never from a simulated world.

Frames (docs/viewing-flights.md): the drones' geometry is drawn in each drone's frame (the
/tf world -> <drone name>), the robot, pad, slots and tag in `pad_frame` (the platform's true
pose where the simulator knows it, else the ground station's estimate), the camera image in
`leader_camera`, placed on the leader by the mount (/tf <leader> -> leader_camera).
"""

from __future__ import annotations

import numpy as np
from foxglove.messages import (
    CameraCalibration,
    Color,
    CylinderPrimitive,
    FrameTransform,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    TextPrimitive,
    Timestamp,
    Vector3,
)

from swarmhive.config import GroundStationConfig
from swarmhive.experiments.metrics import SAFE_LANDING_M  # the success rule's 15 cm rings
from swarmhive.geometry import camera_in_body
from swarmhive.vision.camera import Camera
from swarmhive.vision.tags import tag_corners_tag_frame, tag_in_platform

CAMERA_FRAME = "leader_camera"
# The paper's landing criterion: a touchdown within 15 cm of the slot (paper, section V,
# "the RMSE threshold of 15 cm"); drawn as a ring around each slot.
PAD_THICKNESS_M = 0.01  # drawn just below the pad surface, so drones resting on it stay visible
_CIRCLE_SEGMENTS = 48

_ROBOT_COLOR = Color(r=0.35, g=0.35, b=0.4, a=1.0)
_PAD_COLOR = Color(r=0.75, g=0.75, b=0.7, a=1.0)
_SLOT_COLOR = Color(r=0.1, g=0.5, b=1.0, a=1.0)
_TOLERANCE_COLOR = Color(r=0.1, g=0.8, b=0.3, a=0.8)
_TAG_COLOR = Color(r=0.0, g=0.0, b=0.0, a=1.0)
_LEADER_COLOR = Color(r=0.9, g=0.2, b=0.2, a=0.9)
_FOLLOWER_COLOR = Color(r=0.2, g=0.4, b=0.9, a=0.9)
_CLEARANCE_COLOR = Color(r=1.0, g=1.0, b=0.0, a=0.15)
_TEXT_COLOR = Color(r=1.0, g=1.0, b=1.0, a=1.0)
_IDENTITY = Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)


def _vector(values) -> Vector3:
    x, y, z = (float(v) for v in values)
    return Vector3(x=x, y=y, z=z)


def _pose(position) -> Pose:
    return Pose(position=_vector(position), orientation=_IDENTITY)


def camera_calibration(config: GroundStationConfig, stamp: Timestamp) -> CameraCalibration:
    """The leader camera's pinhole model (vision.Camera) as foxglove.CameraCalibration: K, the
    plumb_bob distortion, identity R and the projection P = [K | 0]. K is in OpenCV's pixel
    convention (a pixel's centre at integer coordinates), which is also ROS's and Foxglove's."""
    camera = Camera.from_spec(config.camera)
    k = camera.K.astype(float)
    projection = np.hstack([k, np.zeros((3, 1))])
    return CameraCalibration(
        timestamp=stamp, frame_id=CAMERA_FRAME, width=camera.width, height=camera.height,
        distortion_model="plumb_bob", D=[float(v) for v in camera.dist],
        K=k.ravel().tolist(), R=np.eye(3).ravel().tolist(), P=projection.ravel().tolist())


def camera_mount(config: GroundStationConfig, stamp: Timestamp) -> FrameTransform:
    """<leader> -> leader_camera: the camera's mount and pitch on the leader's body
    (geometry.camera_in_body, the pose the ground station derives the platform with)."""
    leader = config.drones[config.leader_index]
    mount = camera_in_body(np.deg2rad(config.camera.pitch_down_deg),
                           np.asarray(config.vehicles[leader.vehicle].camera_mount_m, float))
    x, y, z, w = (float(v) for v in mount.rotation.as_quat())
    return FrameTransform(timestamp=stamp, parent_frame_id=leader.name,
                          child_frame_id=CAMERA_FRAME, translation=_vector(mount.position),
                          rotation=Quaternion(x=x, y=y, z=z, w=w))


def _circle(centre_xy, radius: float, z: float) -> list[Point3]:
    angles = np.linspace(0.0, 2 * np.pi, _CIRCLE_SEGMENTS, endpoint=False)
    return [Point3(x=float(centre_xy[0] + radius * np.cos(a)),
                   y=float(centre_xy[1] + radius * np.sin(a)), z=z) for a in angles]


def _loop(points: list[Point3], color: Color, thickness: float) -> LinePrimitive:
    return LinePrimitive(type=LinePrimitiveLineType.LineLoop, pose=_pose((0, 0, 0)),
                         thickness=thickness, scale_invariant=True, points=points, color=color)


def _drone_entity(stamp: Timestamp, name: str, radius_m: float, clearance_m: float,
                  leader: bool) -> SceneEntity:
    body = 2 * radius_m
    reach = 2 * (radius_m + clearance_m)
    return SceneEntity(
        timestamp=stamp, frame_id=name, id=f"drone/{name}", frame_locked=True,
        spheres=[SpherePrimitive(pose=_pose((0, 0, 0)), size=_vector((body, body, body)),
                                 color=_LEADER_COLOR if leader else _FOLLOWER_COLOR),
                 SpherePrimitive(pose=_pose((0, 0, 0)), size=_vector((reach, reach, reach)),
                                 color=_CLEARANCE_COLOR)],
        texts=[TextPrimitive(pose=_pose((0, 0, radius_m + 0.05)), billboard=True,
                             font_size=14.0, scale_invariant=True, color=_TEXT_COLOR,
                             text=name)])


def scene_update(config: GroundStationConfig, slots_xy: np.ndarray, stamp: Timestamp,
                 pad_frame: str) -> SceneUpdate:
    """The static 3-D scene: each drone as its body sphere (radius from its vehicle) inside a
    translucent sphere of the planner's safety clearance; the robot's cylinder (the declared
    body radius, as tall as the pad is high); the pad with each drone's slot (`slots_xy` (N,
    2) m, platform frame, in drone order: the ground station's assignment), the slot's circle
    of the drone's body radius and its 15 cm tolerance ring; the tag's outline."""
    radii = np.asarray(config.body_radii_m, float)
    pad, height = config.pad, config.pad.height_m
    robot_diameter = 2 * config.platform.body_radius_m
    robot = CylinderPrimitive(pose=_pose((0, 0, -height / 2)),
                              size=_vector((robot_diameter, robot_diameter, height)),
                              bottom_scale=1.0, top_scale=1.0, color=_ROBOT_COLOR)
    pad_disc = CylinderPrimitive(pose=_pose((0, 0, -PAD_THICKNESS_M / 2 - 0.002)),
                                 size=_vector((2 * pad.radius_m, 2 * pad.radius_m,
                                               PAD_THICKNESS_M)),
                                 bottom_scale=1.0, top_scale=1.0, color=_PAD_COLOR)
    lines, texts = [], []
    for name, slot, radius in zip((d.name for d in config.drones), np.asarray(slots_xy, float),
                                  radii, strict=True):
        lines.append(_loop(_circle(slot, float(radius), 0.001), _SLOT_COLOR, 2.0))
        lines.append(_loop(_circle(slot, SAFE_LANDING_M, 0.001), _TOLERANCE_COLOR, 1.0))
        texts.append(TextPrimitive(pose=_pose((slot[0], slot[1], 0.02)), billboard=True,
                                   font_size=12.0, scale_invariant=True, color=_TEXT_COLOR,
                                   text=f"slot {name}"))
    corners = tag_in_platform(config.tag).transform(tag_corners_tag_frame(config.tag.size_m))
    lines.append(_loop([Point3(x=float(c[0]), y=float(c[1]), z=float(c[2])) for c in corners],
                       _TAG_COLOR, 3.0))
    entities = [
        SceneEntity(timestamp=stamp, frame_id=pad_frame, id="robot", frame_locked=True,
                    cylinders=[robot, pad_disc]),
        SceneEntity(timestamp=stamp, frame_id=pad_frame, id="pad", frame_locked=True,
                    lines=lines, texts=texts),
    ]
    clearance = config.planner.safety_clearance_m
    entities += [_drone_entity(stamp, d.name, float(r), clearance, d.role == "leader")
                 for d, r in zip(config.drones, radii, strict=True)]
    return SceneUpdate(entities=entities)
