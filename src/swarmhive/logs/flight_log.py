"""The flight log: one MCAP file per trial, written with foxglove-sdk, for Foxglove or Lichtblick.

Topics (log time = the wall clock at the start of the flight plus the backend's time since,
so Foxglove's timeline shows when it flew; every message keeps the backend's time, the JSON
ones in their "t" fields; the file's metadata record "swarmhive.clock" holds the anchor):

    /tf                 foxglove.FrameTransforms  world -> <drone name> (one message per call,
                                                  all drones), world -> platform (truth),
                                                  world -> platform_estimate,
                                                  <leader> -> leader_camera (the mount)
    /scene              foxglove.SceneUpdate      drones, robot, pad, slots, tag (logs.scene)
    /platform/truth     foxglove.PoseInFrame      the platform's true pose (simulator only)
    /vision/detections  JSON  tag detections with capture/arrival times and latency_s
    /setpoints          JSON  per drone: mode, position, velocity, acceleration, yaw
    /apf/goals          foxglove.SceneUpdate      one sphere per drone at its APF goal
    /mission/phase      JSON  phase changes with the reason
    /mission/slot_error JSON  each drone's horizontal distance from its slot
    /log                foxglove.Log              the same phase changes, for the Log panel
    /camera/image       foxglove.CompressedImage  the leader's frames (JPEG), every n-th
    /camera/calibration foxglove.CameraCalibration  the leader camera's pinhole model
    /camera/annotations foxglove.ImageAnnotations   tag corners, ROI, detected or flow-carried
    /estimate           JSON  the estimator's platform position, velocity and yaw
    /mission/config     JSON  once, first: the scenario as YAML text, the method, the drones
    /ground_station/observations
                        JSON  each tick's Observations exactly as the ground station got them
                              (mocap frames, tag detections, link_ok), logged at the tick time

A hardware flight adds /hardware/telemetry, /hardware/safety, /camera/clock and the onboard
estimates on /tf (world -> <drone name>_onboard), and fills /camera/* from the camera node's
images (logs.hardware_topics).
The last two and the commands on /setpoints are what `swarmhive replay` (logs.replay) feeds
a fresh GroundStation and compares against. Numbers are JSON floats, which Python writes and
reads back bit for bit; a non-finite value (a stale mocap row on hardware) is written as null.

Every FlightLog has its own foxglove Context, so logs written at the same time (trials in
threads) never share channels. Arrays follow the project's conventions (docs/architecture.md):
(N, 3) over drones in the order of `drone_names`, quaternions (x, y, z, w) as Foxglove and
scipy both want them.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import cv2
import foxglove
import numpy as np
import yaml
from foxglove.channels import (
    CameraCalibrationChannel,
    CompressedImageChannel,
    FrameTransformsChannel,
    ImageAnnotationsChannel,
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

from swarmhive.config import GroundStationConfig, Scenario
from swarmhive.logs.annotations import Track, image_annotations
from swarmhive.logs.scene import CAMERA_FRAME, camera_calibration, camera_mount, scene_update
from swarmhive.logs.topics import (
    ANNOTATIONS_TOPIC,
    CALIBRATION_TOPIC,
    CONFIG_SCHEMA,
    CONFIG_TOPIC,
    DETECTION_SCHEMA,
    ESTIMATE_SCHEMA,
    IMAGE_TOPIC,
    LOG_FORMAT,
    OBSERVATIONS_SCHEMA,
    OBSERVATIONS_TOPIC,
    PHASE_SCHEMA,
    PHASE_TOPIC,
    SCENE_TOPIC,
    SETPOINTS_SCHEMA,
    SETPOINTS_TOPIC,
    SLOT_ERROR_SCHEMA,
    SLOT_ERROR_TOPIC,
    TF_TOPIC,
)
from swarmhive.mission.interface import Observations, SwarmCommand

__all__ = ["CAMERA_FRAME", "CONFIG_TOPIC", "OBSERVATIONS_TOPIC", "PHASE_TOPIC",
           "SETPOINTS_TOPIC", "FlightLog", "observations_document", "scenario_yaml"]

WORLD_FRAME = "world"
PLATFORM_FRAME = "platform"
ESTIMATE_FRAME = "platform_estimate"
JPEG_QUALITY = 80  # enough to read the tag by eye at a third of the size of PNG
GOAL_SPHERE_M = 0.05
_GOAL_COLOR = Color(r=1.0, g=0.6, b=0.0, a=0.8)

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


def _stamp_of(ns: int) -> Timestamp:
    return Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def _yaw_quaternion(yaw: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=float(np.sin(yaw / 2)), w=float(np.cos(yaw / 2)))


def _transform(stamp: Timestamp, child: str, position, rotation: Quaternion,
               parent: str = WORLD_FRAME) -> FrameTransform:
    return FrameTransform(
        timestamp=stamp, parent_frame_id=parent, child_frame_id=child,
        translation=Vector3(x=float(position[0]), y=float(position[1]), z=float(position[2])),
        rotation=rotation,
    )


class FlightLog:
    """An MCAP flight log. Use as a context manager, or call `close()`.

    `path` is overwritten if it exists. `camera_every_n`: keep one camera frame in n (30 fps
    -> 10 fps at 3), the heaviest topic by far. `metadata` (strings) goes into the file's
    metadata record "swarmhive" (scenario, method, seed...). Times `t` are backend seconds;
    backend time `backend_start_s` is logged at wall time `wall_start_ns` (ns since the epoch;
    default: now).
    """

    def __init__(self, path: Path, drone_names: list[str], camera_every_n: int = 3,
                 metadata: dict[str, str] | None = None, wall_start_ns: int | None = None,
                 backend_start_s: float = 0.0) -> None:
        if camera_every_n < 1:
            raise ValueError(f"camera_every_n must be >= 1, got {camera_every_n}")
        self.path = Path(path)
        self.drone_names = list(drone_names)
        self.camera_every_n = camera_every_n
        self._camera_calls = 0
        self._kept_frame: tuple[float, tuple[int, int]] | None = None  # capture t, (W, H)
        self.wall_start_ns = time.time_ns() if wall_start_ns is None else int(wall_start_ns)
        self.backend_start_s = float(backend_start_s)
        self._offset_ns = self.wall_start_ns - round(self.backend_start_s * 1e9)
        self._context = foxglove.Context()
        # Single-threaded zstd: trials run one per core, the log must not take a second core.
        options = MCAPWriteOptions(compression=MCAPCompression.Zstd, compression_threads=0)
        self._writer = foxglove.open_mcap(self.path, allow_overwrite=True,
                                          context=self._context, writer_options=options)
        if metadata:
            self._writer.write_metadata("swarmhive", dict(metadata))
        self._writer.write_metadata("swarmhive.clock", {
            "wall_start_ns": str(self.wall_start_ns),
            "backend_start_s": repr(self.backend_start_s)})
        ctx = self._context
        self._tf = FrameTransformsChannel(TF_TOPIC, context=ctx)
        self._scene = SceneUpdateChannel(SCENE_TOPIC, context=ctx)
        self._calibration = CameraCalibrationChannel(CALIBRATION_TOPIC, context=ctx)
        self._annotations = ImageAnnotationsChannel(ANNOTATIONS_TOPIC, context=ctx)
        self._slot_error = foxglove.Channel(SLOT_ERROR_TOPIC, schema=SLOT_ERROR_SCHEMA,
                                            context=ctx)
        self._truth: PoseInFrameChannel | None = None  # the simulator's only: made when used
        self._detections = foxglove.Channel("/vision/detections", schema=DETECTION_SCHEMA,
                                            context=ctx)
        self._setpoints = foxglove.Channel(SETPOINTS_TOPIC, schema=SETPOINTS_SCHEMA, context=ctx)
        self._goals = SceneUpdateChannel("/apf/goals", context=ctx)
        self._phase = foxglove.Channel(PHASE_TOPIC, schema=PHASE_SCHEMA, context=ctx)
        self._log = LogChannel("/log", context=ctx)
        self._camera = CompressedImageChannel(IMAGE_TOPIC, context=ctx)
        self._estimate = foxglove.Channel("/estimate", schema=ESTIMATE_SCHEMA, context=ctx)
        self._config: foxglove.Channel | None = None  # created by log_mission_config
        self._observations = foxglove.Channel(OBSERVATIONS_TOPIC, schema=OBSERVATIONS_SCHEMA,
                                              context=ctx)
        self._closed = False

    @property
    def context(self) -> foxglove.Context:
        """The foxglove Context of this log's channels: a live server on it (logs.live) gets
        the same channels and messages as the file."""
        return self._context

    def _ns(self, t: float) -> int:
        return self._offset_ns + round(t * 1e9)

    def _stamp(self, t: float) -> Timestamp:
        return _stamp_of(self._ns(t))

    def log_time_ns(self, t: float) -> int:
        """The log time (ns since the epoch) of backend time t: for channels of others on
        this log's context (logs.hardware_topics)."""
        return self._ns(t)

    def stamp(self, t: float) -> Timestamp:
        """Backend time t as a Foxglove timestamp on this log's wall-clock anchor."""
        return self._stamp(t)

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
        self.log_frames(t, self.drone_names, positions, quaternions)

    def log_frames(self, t: float, frames: list[str], positions: np.ndarray,
                   quaternions: np.ndarray) -> None:
        """world -> each of `frames` on /tf, one message: positions (len, 3) m, quaternions
        (len, 4) x, y, z, w."""
        stamp = self._stamp(t)
        transforms = [
            _transform(stamp, name, p, Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))
            for name, p, q in zip(frames, np.asarray(positions, float).tolist(),
                                  np.asarray(quaternions, float).tolist(), strict=True)
        ]
        self._tf.log(FrameTransforms(transforms=transforms), log_time=self._ns(t))

    def log_platform_pose(self, t: float, position: np.ndarray, yaw: float) -> None:
        """The platform's true pose: world -> platform on /tf and a PoseInFrame on
        /platform/truth. position (3,) m (pad centre), yaw rad."""
        stamp, ns = self._stamp(t), self._ns(t)
        rotation = _yaw_quaternion(float(yaw))
        self._tf.log(FrameTransforms(transforms=[_transform(stamp, PLATFORM_FRAME, position,
                                                            rotation)]), log_time=ns)
        p = [float(v) for v in position]
        pose = Pose(position=Vector3(x=p[0], y=p[1], z=p[2]), orientation=rotation)
        if self._truth is None:
            self._truth = PoseInFrameChannel("/platform/truth", context=self._context)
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
        }, log_time=self._ns(t_arrival))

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
        self._setpoints.log({"t": float(t), "drones": drones}, log_time=self._ns(t))

    def log_mission_config(self, t: float, scenario: Scenario, method: str) -> None:
        """What the ground station was built from, once, before the first observations: the
        scenario (YAML text), the method name and the drone order. A second call raises."""
        if self._config is not None:
            raise ValueError("log_mission_config: the mission config is already logged")
        self._config = foxglove.Channel(CONFIG_TOPIC, schema=CONFIG_SCHEMA,
                                        context=self._context)
        self._config.log({"t": float(t), "format": LOG_FORMAT, "method": str(method),
                          "drone_names": self.drone_names,
                          "scenario_yaml": scenario_yaml(scenario)}, log_time=self._ns(t))

    @property
    def has_mission_config(self) -> bool:
        return self._config is not None

    def log_observations(self, obs: Observations) -> None:
        """One tick's Observations as the ground station received them, at obs.t."""
        self._observations.log(observations_document(obs), log_time=self._ns(obs.t))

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
        stamp = self._stamp(t)
        size = Vector3(x=GOAL_SPHERE_M, y=GOAL_SPHERE_M, z=GOAL_SPHERE_M)
        spheres = [
            SpherePrimitive(pose=Pose(position=Vector3(x=g[0], y=g[1], z=g[2]),
                                      orientation=Quaternion(w=1.0)),
                            size=size, color=_GOAL_COLOR)
            for g in np.asarray(goals, float).tolist()
        ]
        entity = SceneEntity(timestamp=stamp, frame_id=WORLD_FRAME, id="apf_goals",
                             spheres=spheres)
        self._goals.log(SceneUpdate(entities=[entity]), log_time=self._ns(t))

    def log_phase(self, t: float, phase: str, reason: str) -> None:
        """A mission phase change: JSON on /mission/phase and an Info line on /log."""
        ns = self._ns(t)
        self._phase.log({"t": float(t), "phase": phase, "reason": reason}, log_time=ns)
        self.log_line(t, "mission", f"{phase}: {reason}")

    def log_line(self, t: float, name: str, message: str, level: LogLevel = LogLevel.Info
                 ) -> None:
        """One line on /log (Foxglove's Log panel), from `name`."""
        self._log.log(Log(timestamp=self._stamp(t), level=level, name=name, message=message),
                      log_time=self._ns(t))

    def log_camera_frame(self, t: float, gray: np.ndarray) -> None:
        """The leader's camera frame, grey uint8 (H, W), as JPEG; only every n-th call is kept."""
        keep = self._camera_calls % self.camera_every_n == 0
        self._camera_calls += 1
        if not keep:
            return
        ok, jpeg = cv2.imencode(".jpg", gray, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        if not ok:
            raise ValueError(f"cv2.imencode failed on a frame of shape {gray.shape}")
        self.log_camera_jpeg(t, jpeg.tobytes(), (int(gray.shape[1]), int(gray.shape[0])))

    def log_camera_jpeg(self, t: float, jpeg: bytes, size_px: tuple[int, int]) -> None:
        """A frame already JPEG (the camera node's; size_px (width, height)), always kept."""
        self._kept_frame = (float(t), (int(size_px[0]), int(size_px[1])))
        self._camera.log(CompressedImage(timestamp=self._stamp(t), frame_id=CAMERA_FRAME,
                                         data=jpeg, format="jpeg"), log_time=self._ns(t))

    def log_camera_track(self, t_capture: float, track: Track | None,
                         roi_px: tuple[int, int, int, int] | None) -> None:
        """What the vision pipeline found in the frame captured at `t_capture` (the tracker's
        result, None: no tag; the region it searched, None: the whole frame), as image
        annotations (logs.annotations); only for the frames log_camera_frame kept."""
        if self._kept_frame is None or self._kept_frame[0] != float(t_capture):
            return
        self._annotations.log(image_annotations(self._stamp(t_capture), track, roi_px,
                                                self._kept_frame[1]),
                              log_time=self._ns(t_capture))

    def log_scene(self, t: float, config: GroundStationConfig, slots_xy: np.ndarray,
                  pad_frame: str = PLATFORM_FRAME) -> None:
        """The static geometry at t: the camera's calibration, its mount (<leader> ->
        leader_camera on /tf) and the 3-D scene (logs.scene) with the pad in `pad_frame`.
        Logged again now and then, so a viewer that joins or seeks late has it too."""
        stamp, ns = self._stamp(t), self._ns(t)
        self._calibration.log(camera_calibration(config, stamp), log_time=ns)
        self._tf.log(FrameTransforms(transforms=[camera_mount(config, stamp)]), log_time=ns)
        self._scene.log(scene_update(config, slots_xy, stamp, pad_frame), log_time=ns)

    def log_slot_errors(self, t: float, errors_m: np.ndarray, reference: str) -> None:
        """Each drone's horizontal distance (N,) m from its slot, the pad placed by
        `reference` ("truth" or "estimate"); nan where unknown (written as null)."""
        self._slot_error.log({"t": float(t), "drone_names": self.drone_names,
                              "error_m": _numbers(errors_m), "reference": reference},
                             log_time=self._ns(t))

    def log_estimate(self, t: float, position: np.ndarray, velocity: np.ndarray,
                     yaw: float) -> None:
        """The estimator's platform state at t: JSON on /estimate, and world ->
        platform_estimate on /tf so the 3-D panel shows it beside the truth."""
        ns = self._ns(t)
        p = np.asarray(position, float).tolist()
        self._estimate.log({"t": float(t), "position": p,
                            "velocity": np.asarray(velocity, float).tolist(),
                            "yaw": float(yaw)}, log_time=ns)
        self._tf.log(FrameTransforms(transforms=[_transform(self._stamp(t), ESTIMATE_FRAME, p,
                                                            _yaw_quaternion(float(yaw)))]),
                     log_time=ns)
