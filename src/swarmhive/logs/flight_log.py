"""The flight log: one MCAP file per trial, written with foxglove-sdk, for Foxglove or Lichtblick.

Topics (log time = the backend's clock, so a simulated flight replays on sim time):

    /tf                 foxglove.FrameTransforms  world -> <drone name> (one message per call,
                                                  all drones), world -> platform (truth),
                                                  world -> platform_estimate
    /platform/truth     foxglove.PoseInFrame      the platform's true pose (simulator only)
    /vision/detections  JSON  tag detections with capture/arrival times and latency_s
    /setpoints          JSON  per drone: mode, position, velocity, acceleration, yaw
    /apf/goals          foxglove.SceneUpdate      one sphere per drone at its APF goal
    /mission/phase      JSON  phase changes with the reason
    /log                foxglove.Log              the same phase changes, for the Log panel
    /camera/image       foxglove.CompressedImage  the leader's frames (JPEG), every n-th
    /estimate           JSON  the estimator's platform position, velocity and yaw
    /mission/config     JSON  once, first: the scenario as YAML text, the method, the drones
    /ground_station/observations
                        JSON  each tick's Observations exactly as the ground station got them
                              (mocap frames, tag detections, link_ok), logged at the tick time

The last two and the commands on /setpoints are what `swarmhive replay` (logs.replay) feeds
a fresh GroundStation and compares against. Numbers are JSON floats, which Python writes and
reads back bit for bit; a non-finite value (a stale mocap row on hardware) is written as null.

Every FlightLog has its own foxglove Context, so logs written at the same time (trials in
threads) never share channels. Arrays follow the project's conventions (docs/architecture.md):
(N, 3) over drones in the order of `drone_names`, quaternions (x, y, z, w) as Foxglove and
scipy both want them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import foxglove
import numpy as np
import yaml
from foxglove.channels import (
    CompressedImageChannel,
    FrameTransformsChannel,
    LogChannel,
    PoseInFrameChannel,
    SceneUpdateChannel,
)
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from foxglove.messages import (
    Color,
    CompressedImage,
    FrameTransform,
    FrameTransforms,
    Log,
    LogLevel,
    Pose,
    PoseInFrame,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Timestamp,
    Vector3,
)
from numpy.typing import ArrayLike

from swarmhive.config import Scenario
from swarmhive.mission.interface import Observations, SwarmCommand

WORLD_FRAME = "world"
PLATFORM_FRAME = "platform"
ESTIMATE_FRAME = "platform_estimate"
CAMERA_FRAME = "leader_camera"
JPEG_QUALITY = 80  # enough to read the tag by eye at a third of the size of PNG
GOAL_SPHERE_M = 0.05
_GOAL_COLOR = Color(r=1.0, g=0.6, b=0.0, a=0.8)

_VEC3 = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
_NUMBER = {"type": "number"}

DETECTION_SCHEMA = {
    "title": "swarmhive.TagDetection", "type": "object",
    "properties": {
        "t_capture": _NUMBER, "t_arrival": _NUMBER, "latency_s": _NUMBER,
        "tag_id": {"type": "integer"}, "predicted": {"type": "boolean"},
        "accepted": {"type": "boolean"},  # the ground station made a measurement of it
        "position_m": _VEC3,  # tag centre in the OpenCV camera frame
        "rotation": {"type": "array", "items": _VEC3},  # tag -> camera, rows of the 3x3 matrix
        # derived, world frame; null where the detection was rejected
        "platform_position": {"anyOf": [_VEC3, {"type": "null"}]},
        "platform_yaw": {"type": ["number", "null"]},
    },
}
SETPOINTS_SCHEMA = {
    "title": "swarmhive.Setpoints", "type": "object",
    "properties": {"t": _NUMBER, "drones": {"type": "array", "items": {
        "type": "object",
        "properties": {"name": {"type": "string"}, "mode": {"type": "integer"},
                       "position": _VEC3, "velocity": _VEC3, "acceleration": _VEC3,
                       "yaw": _NUMBER},
    }}},
}
PHASE_SCHEMA = {
    "title": "swarmhive.PhaseChange", "type": "object",
    "properties": {"t": _NUMBER, "phase": {"type": "string"}, "reason": {"type": "string"}},
}
ESTIMATE_SCHEMA = {
    "title": "swarmhive.PlatformEstimate", "type": "object",
    "properties": {"t": _NUMBER, "position": _VEC3, "velocity": _VEC3, "yaw": _NUMBER},
}

CONFIG_TOPIC = "/mission/config"
OBSERVATIONS_TOPIC = "/ground_station/observations"
SETPOINTS_TOPIC = "/setpoints"
PHASE_TOPIC = "/mission/phase"
LOG_FORMAT = 1  # version of the /mission/config and /ground_station/observations layout

_ROWS = {"type": "array", "items": {"type": "array", "items": {"type": ["number", "null"]}}}
_FLAGS = {"type": "array", "items": {"type": "boolean"}}
CONFIG_SCHEMA = {
    "title": "swarmhive.MissionConfig", "type": "object",
    "properties": {"t": _NUMBER, "format": {"type": "integer"}, "method": {"type": "string"},
                   "drone_names": {"type": "array", "items": {"type": "string"}},
                   "scenario_yaml": {"type": "string"}},
}
OBSERVATIONS_SCHEMA = {
    "title": "swarmhive.Observations", "type": "object",
    "properties": {
        "t": _NUMBER,
        "mocap": {"type": "array", "items": {"type": "object", "properties": {
            "t_capture": _NUMBER, "positions": _ROWS, "quaternions": _ROWS, "valid": _FLAGS}}},
        "detections": {"type": "array", "items": {"type": "object", "properties": {
            "t_capture": _NUMBER, "t_arrival": _NUMBER, "tag_id": {"type": "integer"},
            "position_m": _VEC3, "rotation": {"type": "array", "items": _VEC3},
            "corners_px": _ROWS, "predicted": {"type": "boolean"},
            "decision_margin": _NUMBER}}},
        "link_ok": {"type": ["array", "null"], "items": {"type": "boolean"}},
    },
}


def _numbers(array: ArrayLike) -> list:
    """An array as nested lists of floats, non-finite entries as None (JSON null)."""
    values = np.asarray(array, float)
    finite = np.isfinite(values)
    if finite.all():
        return values.tolist()
    numbers = values.astype(object)  # Python floats, and room for None
    numbers[~finite] = None
    return numbers.tolist()


def scenario_yaml(scenario: Scenario) -> str:
    """The scenario as YAML text that `config.parse_scenario` reads back to an equal Scenario."""
    return yaml.safe_dump(scenario.model_dump(mode="json"), sort_keys=False)


def observations_document(obs: Observations) -> dict:
    """Observations as the JSON document of /ground_station/observations (every field the
    ground station may read; times in backend seconds, poses as in mission.interface)."""
    return {
        "t": float(obs.t),
        "mocap": [{"t_capture": float(f.t_capture), "positions": _numbers(f.positions),
                   "quaternions": _numbers(f.quaternions),
                   "valid": np.asarray(f.valid, bool).tolist()} for f in obs.mocap],
        "detections": [{"t_capture": float(d.t_capture), "t_arrival": float(d.t_arrival),
                        "tag_id": int(d.tag_id), "position_m": _numbers(d.position_m),
                        "rotation": _numbers(d.rotation), "corners_px": _numbers(d.corners_px),
                        "predicted": bool(d.predicted),
                        "decision_margin": float(d.decision_margin)} for d in obs.detections],
        "link_ok": None if obs.link_ok is None else np.asarray(obs.link_ok, bool).tolist(),
    }


def _nanoseconds(t: float) -> int:
    return round(t * 1e9)


def _timestamp(t: float) -> Timestamp:
    ns = _nanoseconds(t)
    return Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def _yaw_quaternion(yaw: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=float(np.sin(yaw / 2)), w=float(np.cos(yaw / 2)))


def _transform(stamp: Timestamp, child: str, position, rotation: Quaternion) -> FrameTransform:
    return FrameTransform(
        timestamp=stamp, parent_frame_id=WORLD_FRAME, child_frame_id=child,
        translation=Vector3(x=float(position[0]), y=float(position[1]), z=float(position[2])),
        rotation=rotation,
    )


class FlightLog:
    """An MCAP flight log. Use as a context manager, or call `close()`.

    `path` is overwritten if it exists. `camera_every_n`: keep one camera frame in n (30 fps
    -> 10 fps at 3), the heaviest topic by far. `metadata` (strings) goes into the file's
    metadata record "swarmhive" (scenario, method, seed...). Times `t` are backend seconds.
    """

    def __init__(self, path: Path, drone_names: list[str], camera_every_n: int = 3,
                 metadata: dict[str, str] | None = None) -> None:
        if camera_every_n < 1:
            raise ValueError(f"camera_every_n must be >= 1, got {camera_every_n}")
        self.path = Path(path)
        self.drone_names = list(drone_names)
        self.camera_every_n = camera_every_n
        self._camera_calls = 0
        self._context = foxglove.Context()
        # Single-threaded zstd: trials run one per core, the log must not take a second core.
        options = MCAPWriteOptions(compression=MCAPCompression.Zstd, compression_threads=0)
        self._writer = foxglove.open_mcap(self.path, allow_overwrite=True,
                                          context=self._context, writer_options=options)
        if metadata:
            self._writer.write_metadata("swarmhive", dict(metadata))
        ctx = self._context
        self._tf = FrameTransformsChannel("/tf", context=ctx)
        self._truth = PoseInFrameChannel("/platform/truth", context=ctx)
        self._detections = foxglove.Channel("/vision/detections", schema=DETECTION_SCHEMA,
                                            context=ctx)
        self._setpoints = foxglove.Channel("/setpoints", schema=SETPOINTS_SCHEMA, context=ctx)
        self._goals = SceneUpdateChannel("/apf/goals", context=ctx)
        self._phase = foxglove.Channel("/mission/phase", schema=PHASE_SCHEMA, context=ctx)
        self._log = LogChannel("/log", context=ctx)
        self._camera = CompressedImageChannel("/camera/image", context=ctx)
        self._estimate = foxglove.Channel("/estimate", schema=ESTIMATE_SCHEMA, context=ctx)
        self._config: foxglove.Channel | None = None  # created by log_mission_config
        self._observations = foxglove.Channel(OBSERVATIONS_TOPIC, schema=OBSERVATIONS_SCHEMA,
                                              context=ctx)
        self._closed = False

    # --- context manager ---------------------------------------------------------------------

    def __enter__(self) -> FlightLog:
        return self

    def __exit__(self, *exc_info: Any) -> None:
        self.close()

    def close(self) -> None:
        """Finish the file (summary, indexes). Safe to call twice."""
        if not self._closed:
            self._closed = True
            self._writer.close()

    # --- topics ------------------------------------------------------------------------------

    def log_drone_poses(self, t: float, positions: np.ndarray, quaternions: np.ndarray) -> None:
        """world -> <drone name> on /tf. positions (N, 3) m, quaternions (N, 4) x, y, z, w."""
        stamp = _timestamp(t)
        transforms = [
            _transform(stamp, name, p, Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))
            for name, p, q in zip(self.drone_names, np.asarray(positions, float).tolist(),
                                  np.asarray(quaternions, float).tolist(), strict=True)
        ]
        self._tf.log(FrameTransforms(transforms=transforms), log_time=_nanoseconds(t))

    def log_platform_pose(self, t: float, position: np.ndarray, yaw: float) -> None:
        """The platform's true pose: world -> platform on /tf and a PoseInFrame on
        /platform/truth. position (3,) m (pad centre), yaw rad."""
        stamp, ns = _timestamp(t), _nanoseconds(t)
        rotation = _yaw_quaternion(float(yaw))
        self._tf.log(FrameTransforms(transforms=[_transform(stamp, PLATFORM_FRAME, position,
                                                            rotation)]), log_time=ns)
        p = [float(v) for v in position]
        pose = Pose(position=Vector3(x=p[0], y=p[1], z=p[2]), orientation=rotation)
        self._truth.log(PoseInFrame(timestamp=stamp, frame_id=WORLD_FRAME, pose=pose),
                        log_time=ns)

    def log_detection(self, t_arrival: float, t_capture: float, tag_id: int,
                      position_m: np.ndarray, rotation: np.ndarray, predicted: bool,
                      platform_position: np.ndarray | None, platform_yaw: float | None) -> None:
        """One tag detection, logged at its arrival time: camera-frame pose (m; rotation 3x3
        tag -> camera), the platform pose the ground station derived from it (world; None
        when it rejected the detection: `accepted` false) and latency_s."""
        accepted = platform_position is not None
        self._detections.log({
            "t_capture": float(t_capture), "t_arrival": float(t_arrival),
            "latency_s": float(t_arrival - t_capture), "tag_id": int(tag_id),
            "predicted": bool(predicted), "accepted": accepted,
            "position_m": np.asarray(position_m, float).tolist(),
            "rotation": np.asarray(rotation, float).tolist(),
            "platform_position": (np.asarray(platform_position, float).tolist()
                                  if accepted else None),
            "platform_yaw": (float(platform_yaw) if accepted and platform_yaw is not None
                             else None),
        }, log_time=_nanoseconds(t_arrival))

    def log_setpoints(self, t: float, modes: np.ndarray, positions: np.ndarray,
                      velocities: np.ndarray, accelerations: np.ndarray | None = None,
                      yaws: np.ndarray | None = None) -> None:
        """The setpoints sent to the drones: modes (N,) (mission.interface.Mode values),
        positions (N, 3) m, velocities (N, 3) m/s and, when given, accelerations (N, 3) m/s^2
        and yaws (N,) rad: a whole SwarmCommand, at full float precision."""
        drones = [
            {"name": name, "mode": int(mode), "position": p, "velocity": v}
            for name, mode, p, v in zip(self.drone_names, np.asarray(modes).tolist(),
                                        _numbers(positions), _numbers(velocities), strict=True)
        ]
        if accelerations is not None:
            for drone, a in zip(drones, _numbers(accelerations), strict=True):
                drone["acceleration"] = a
        if yaws is not None:
            for drone, yaw in zip(drones, _numbers(yaws), strict=True):
                drone["yaw"] = yaw
        self._setpoints.log({"t": float(t), "drones": drones}, log_time=_nanoseconds(t))

    def log_mission_config(self, t: float, scenario: Scenario, method: str) -> None:
        """What the ground station was built from, once, before the first observations: the
        scenario (YAML text), the method name and the drone order. A second call raises."""
        if self._config is not None:
            raise ValueError("log_mission_config: the mission config is already logged")
        self._config = foxglove.Channel(CONFIG_TOPIC, schema=CONFIG_SCHEMA,
                                        context=self._context)
        self._config.log({"t": float(t), "format": LOG_FORMAT, "method": str(method),
                          "drone_names": self.drone_names,
                          "scenario_yaml": scenario_yaml(scenario)}, log_time=_nanoseconds(t))

    @property
    def has_mission_config(self) -> bool:
        return self._config is not None

    def log_observations(self, obs: Observations) -> None:
        """One tick's Observations as the ground station received them, at obs.t."""
        self._observations.log(observations_document(obs), log_time=_nanoseconds(obs.t))

    def log_ground_station_io(self, obs: Observations, command: SwarmCommand,
                              scenario: Scenario, method: str) -> None:
        """One tick of any backend: what the ground station received (obs) and sent (command),
        preceded on the first call by what it was built from. All `swarmhive replay` needs
        besides the phase changes (log_phase)."""
        if self._config is None:
            self.log_mission_config(obs.t, scenario, method)
        self.log_observations(obs)
        self.log_setpoints(obs.t, command.modes, command.positions, command.velocities,
                           command.accelerations, command.yaws)

    def log_goals(self, t: float, goals: np.ndarray) -> None:
        """The APF goals (N, 3) m, world frame, as one sphere per drone (entity "apf_goals")."""
        stamp = _timestamp(t)
        size = Vector3(x=GOAL_SPHERE_M, y=GOAL_SPHERE_M, z=GOAL_SPHERE_M)
        spheres = [
            SpherePrimitive(pose=Pose(position=Vector3(x=g[0], y=g[1], z=g[2]),
                                      orientation=Quaternion(w=1.0)),
                            size=size, color=_GOAL_COLOR)
            for g in np.asarray(goals, float).tolist()
        ]
        entity = SceneEntity(timestamp=stamp, frame_id=WORLD_FRAME, id="apf_goals",
                             spheres=spheres)
        self._goals.log(SceneUpdate(entities=[entity]), log_time=_nanoseconds(t))

    def log_phase(self, t: float, phase: str, reason: str) -> None:
        """A mission phase change: JSON on /mission/phase and an Info line on /log."""
        ns = _nanoseconds(t)
        self._phase.log({"t": float(t), "phase": phase, "reason": reason}, log_time=ns)
        self._log.log(Log(timestamp=_timestamp(t), level=LogLevel.Info, name="mission",
                          message=f"{phase}: {reason}"), log_time=ns)

    def log_camera_frame(self, t: float, gray: np.ndarray) -> None:
        """The leader's camera frame, grey uint8 (H, W), as JPEG; only every n-th call is kept."""
        keep = self._camera_calls % self.camera_every_n == 0
        self._camera_calls += 1
        if not keep:
            return
        ok, jpeg = cv2.imencode(".jpg", gray, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        if not ok:
            raise ValueError(f"cv2.imencode failed on a frame of shape {gray.shape}")
        self._camera.log(CompressedImage(timestamp=_timestamp(t), frame_id=CAMERA_FRAME,
                                         data=jpeg.tobytes(), format="jpeg"),
                         log_time=_nanoseconds(t))

    def log_estimate(self, t: float, position: np.ndarray, velocity: np.ndarray,
                     yaw: float) -> None:
        """The estimator's platform state at t: JSON on /estimate, and world ->
        platform_estimate on /tf so the 3-D panel shows it beside the truth."""
        ns = _nanoseconds(t)
        p = np.asarray(position, float).tolist()
        self._estimate.log({"t": float(t), "position": p,
                            "velocity": np.asarray(velocity, float).tolist(),
                            "yaw": float(yaw)}, log_time=ns)
        self._tf.log(FrameTransforms(transforms=[_transform(_timestamp(t), ESTIMATE_FRAME, p,
                                                            _yaw_quaternion(float(yaw)))]),
                     log_time=ns)
