"""A small kinematic world for testing the ground station's logic without rendering or physics.

Drones are points that follow their setpoints with a first-order lag; the robot drives a line;
motion capture is exact, optionally late; the leader's "camera" reports the tag's exact pose in
its camera frame whenever the tag is in its field of view, late by a fixed latency (with
`max_view_angle_deg`, only while it faces the camera within that angle: a printed tag is read
from its front only, AprilTag decoding to about 70-80 degrees off its normal). It
implements the Backend interface, so it is also a second backend that `check_backend` must
accept.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from swarmhive.config import Scenario
from swarmhive.geometry import Pose, camera_in_body, quat_from_yaw
from swarmhive.mission.interface import MocapFrame, Mode, Observations, SwarmCommand, TagDetection
from swarmhive.vision.tags import tag_in_platform

TRACKING_GAIN = 6.0  # 1/s: how fast a point closes on its position setpoint


class KinematicWorld:
    def __init__(self, scenario: Scenario, start_positions: np.ndarray, latency_s: float = 0.05,
                 detection_rate_hz: float = 15.0, occluded=lambda t: False,
                 robot_speed_mps: float = 0.0, mocap_latency_s: float = 0.0,
                 max_view_angle_deg: float | None = None):
        self.scenario = scenario
        self.drone_names = [d.name for d in scenario.drones]
        self.n = len(self.drone_names)
        self.leader = scenario.leader_index
        self.positions = np.array(start_positions, dtype=float)
        self.yaws = np.zeros(self.n)
        self.modes = np.full(self.n, Mode.IDLE)
        self.setpoint = None
        self.t = 0.0
        self.dt = 0.002
        self.latency_s = latency_s
        self.detection_period = 1.0 / detection_rate_hz
        self.next_detection = 0.0
        self.occluded = occluded
        self.speed = robot_speed_mps
        self.pending: list[TagDetection] = []
        self.next_mocap = 0.0
        self.mocap: list[MocapFrame] = []  # captured, delivered mocap_latency_s later
        self.mocap_latency_s = mocap_latency_s
        self.landed = np.zeros(self.n, dtype=bool)
        self.touchdown_xy = np.full((self.n, 2), np.nan)
        vehicle = scenario.vehicles[scenario.drones[self.leader].vehicle]
        self.camera_pose = camera_in_body(np.deg2rad(scenario.camera.pitch_down_deg),
                                          np.asarray(vehicle.camera_mount_m))
        self.tag_pose = tag_in_platform(scenario.tag)
        cam = scenario.camera
        self.half_fov = np.deg2rad([cam.hfov_deg / 2, cam.vfov_deg / 2])
        self.max_view_angle = None if max_view_angle_deg is None else np.deg2rad(
            max_view_angle_deg)

    def platform_position(self, t: float) -> np.ndarray:
        return np.array([self.speed * t, 0.0, self.scenario.pad.height_m])

    def now(self) -> float:
        return self.t

    def send(self, command: SwarmCommand) -> None:
        self.setpoint = command
        self.modes = np.asarray(command.modes)

    def _step(self) -> None:
        dt = self.dt
        if self.setpoint is not None:
            sp = self.setpoint
            flying = (self.modes == Mode.FULL_STATE) | (self.modes == Mode.POSITION)
            flying &= ~self.landed
            velocity = sp.velocities + TRACKING_GAIN * (sp.positions - self.positions)
            self.positions[flying] += dt * velocity[flying]
            self.yaws[flying] = sp.yaws[flying]
            cut = (self.modes == Mode.CUT) & ~self.landed
            if cut.any():
                pad = self.platform_position(self.t)
                for i in np.flatnonzero(cut):
                    self.landed[i] = True
                    self.touchdown_xy[i] = self.positions[i, :2] - pad[:2]
        self.positions[self.landed, 0] += dt * self.speed
        self.t += dt

    def _detect(self, t: float) -> None:
        if self.occluded(t):
            return
        leader = Pose(self.positions[self.leader],
                      Rotation.from_quat(quat_from_yaw(self.yaws[self.leader])))
        world_from_cam = leader.compose(self.camera_pose)
        platform = Pose(self.platform_position(t), Rotation.identity())
        cam_from_tag = world_from_cam.inverse().compose(platform.compose(self.tag_pose))
        x, y, z = cam_from_tag.position
        if z <= 0.3 or z > 5.0:
            return
        if abs(np.arctan2(x, z)) > self.half_fov[0] or abs(np.arctan2(y, z)) > self.half_fov[1]:
            return
        if self.max_view_angle is not None:
            # The tag frame's z points into the tag (AprilTag): the face is seen from -z.
            into_tag = cam_from_tag.rotation.as_matrix()[:, 2]
            cos_view = float(cam_from_tag.position @ into_tag) / float(
                np.linalg.norm(cam_from_tag.position))
            if cos_view < np.cos(self.max_view_angle):
                return
        self.pending.append(TagDetection(t, t + self.latency_s, self.scenario.tag.tag_id,
                                         cam_from_tag.position,
                                         cam_from_tag.rotation.as_matrix(), np.zeros((4, 2))))

    def advance(self, until_t: float) -> Observations:
        while self.t < until_t - 1e-12:
            self._step()
            if self.t >= self.next_mocap:
                quats = quat_from_yaw(self.yaws)
                self.mocap.append(MocapFrame(self.t, self.positions.copy(), quats,
                                             np.ones(self.n, dtype=bool)))
                self.next_mocap += 0.01
            if self.t >= self.next_detection:
                self._detect(self.t)
                self.next_detection += self.detection_period
        arrived = [d for d in self.pending if d.t_arrival <= self.t]
        self.pending = [d for d in self.pending if d.t_arrival > self.t]
        mocap = [f for f in self.mocap if f.t_capture + self.mocap_latency_s <= self.t + 1e-12]
        self.mocap = self.mocap[len(mocap):]
        return Observations(self.t, mocap, arrived, np.ones(self.n, dtype=bool))

    def close(self) -> None:
        self.modes = np.full(self.n, Mode.CUT)


def start_line(scenario: Scenario, distance_m: float = 3.0) -> np.ndarray:
    n = len(scenario.drones)
    offsets = {0: 0.0, 1: 0.5, 2: -0.5}
    return np.array([[-distance_m, offsets.get(i, 0.5 * i), 0.0] for i in range(n)])
