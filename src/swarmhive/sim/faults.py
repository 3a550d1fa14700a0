"""Injected faults on the simulator's side: what the scenario's `faults` section asks for.

Each fault is seeded from the trial's generator, so a faulty trial is as reproducible as a clean
one. The backend asks the injector at each point where a fault can enter: a camera frame (dropped,
the tag region occluded, blurred), the Pi's processing time (latency spike), the leader-to-ground
stream (delayed, reordered, cut, false detections), motion capture (dropouts, a frozen pose, a
swapped pair of rigid bodies) and the radio links. Vehicle faults (a weak motor, a gust at
touchdown, the robot braking or turning) act in the world: `turning_robot` wraps the robot.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import cv2
import numpy as np

from swarmhive.config import FaultSpec
from swarmhive.mission.interface import MocapFrame, TagDetection

if TYPE_CHECKING:
    from swarmhive.sim.robot import PlatformState, Robot

OCCLUDER_GREY = 110  # a matte grey occluder, between the tag's black and white
OCCLUDER_SCALE = 1.5  # the occluder covers the tag and its white border with some margin
# A 180-degree turn about the tag's own y axis: the planar pose ambiguity of a small tag.
_MIRROR = np.diag([-1.0, 1.0, -1.0])


def _in_window(t: float, start: float | None, duration: float) -> bool:
    return start is not None and start <= t < start + duration


def victim(index: int | None, n_drones: int, leader: int) -> int:
    """The drone a fault hits: `index`, or by default the first follower after the leader."""
    return (leader + 1) % n_drones if index is None else int(index)


class FaultInjector:
    """Per-trial fault state. `rng` is the trial's fault stream (SimBackend spawns it)."""

    def __init__(self, spec: FaultSpec, rng: np.random.Generator, n_drones: int, leader: int):
        self.spec = spec
        self.rng = rng
        self.n = n_drones
        self.leader = leader
        self._burst_frames_left = 0
        self._frozen: tuple[np.ndarray, np.ndarray] | None = None
        swap = spec.mocap_swap_drones
        self._swap = (leader, victim(None, n_drones, leader)) if swap is None else swap
        self.link_victim = victim(spec.follower_link_loss_drone, n_drones, leader)
        self.dropout_victim = victim(spec.mocap_dropout_drone, n_drones, leader)
        self.freeze_victim = victim(spec.mocap_freeze_drone, n_drones, leader)
        self._gust_until: float | None = None

    # --- vision ----------------------------------------------------------------------------

    def drop_frame(self, t: float) -> bool:
        return self.spec.frame_drop_prob > 0 and self.rng.random() < self.spec.frame_drop_prob

    def occluded(self, t: float) -> bool:
        """Whether the tag is covered in the frame captured at t (windows and random bursts)."""
        spec = self.spec
        if self._burst_frames_left > 0:
            self._burst_frames_left -= 1
            return True
        if spec.tag_occlusion_burst_prob > 0 and self.rng.random() < spec.tag_occlusion_burst_prob:
            self._burst_frames_left = spec.tag_occlusion_burst_frames - 1
            return True
        return _in_window(t, spec.tag_occlusion_start_s, spec.tag_occlusion_duration_s)

    def corrupt_frame(self, t: float, image: np.ndarray,
                      tag_pixels: Callable[[], np.ndarray | None]) -> np.ndarray:
        """Occlude the tag region (its projected corners `tag_pixels()` (4, 2) px, scaled up) or
        the whole frame, and blur the frame in a blur burst. Returns a new image when changed."""
        spec = self.spec
        if self.occluded(t):
            corners = None if spec.whole_frame_occlusion else tag_pixels()
            if corners is None:
                image = np.full_like(image, OCCLUDER_GREY) if spec.whole_frame_occlusion else image
            else:
                centre = corners.mean(axis=0)
                polygon = centre + OCCLUDER_SCALE * (corners - centre)
                image = image.copy()
                cv2.fillConvexPoly(image, np.rint(polygon).astype(np.int32), OCCLUDER_GREY)
        if _in_window(t, spec.blur_start_s, spec.blur_duration_s) and spec.blur_px >= 1:
            length = int(round(spec.blur_px))
            kernel = np.full((1, length), 1.0 / length, np.float32)
            image = cv2.filter2D(image, -1, kernel)
        return image

    def latency_spike(self) -> float:
        spec = self.spec
        if spec.latency_spike_prob > 0 and self.rng.random() < spec.latency_spike_prob:
            return spec.latency_spike_s
        return 0.0

    # --- the leader-to-ground stream --------------------------------------------------------

    def leader_stream(self, detection: TagDetection) -> list[TagDetection]:
        """What of one detection reaches the ground station, and when: nothing while the link is
        cut; later in a delay window or when reordered; plus a false detection at random."""
        spec = self.spec
        arrival = detection.t_arrival
        if _in_window(arrival, spec.leader_link_cut_start_s, spec.leader_link_cut_duration_s):
            return []
        if _in_window(arrival, spec.leader_link_delay_start_s, spec.leader_link_delay_duration_s):
            arrival += spec.leader_link_delay_s
        if spec.leader_link_reorder_prob > 0 and self.rng.random() < spec.leader_link_reorder_prob:
            arrival += self.rng.uniform(0.0, spec.leader_link_reorder_max_s)
        out = [detection if arrival == detection.t_arrival else replace(detection,
                                                                         t_arrival=arrival)]
        if spec.false_detection_prob > 0 and self.rng.random() < spec.false_detection_prob:
            out.append(self._false_detection(out[0]))
        return out

    def _false_detection(self, detection: TagDetection) -> TagDetection:
        kind = self.spec.false_detection_kind
        if kind == "other_id":  # another tag in the scene, at a displaced pose
            shift = self.rng.normal(0.0, self.spec.false_detection_offset_m, 3)
            return replace(detection, tag_id=detection.tag_id + 1,
                           position_m=detection.position_m + shift)
        if kind == "mirrored":
            return replace(detection, rotation=detection.rotation @ _MIRROR)
        shift = self.rng.normal(0.0, self.spec.false_detection_offset_m, 3)
        return replace(detection, position_m=detection.position_m + shift)

    # --- motion capture ---------------------------------------------------------------------

    def filter_mocap(self, frames: list[MocapFrame]) -> list[MocapFrame]:
        spec = self.spec
        if (spec.mocap_dropout_prob <= 0 and spec.mocap_dropout_start_s is None
                and spec.mocap_freeze_start_s is None and spec.mocap_swap_at_s is None):
            return frames
        return [self._filter_frame(frame) for frame in frames]

    def _filter_frame(self, frame: MocapFrame) -> MocapFrame:
        spec, t = self.spec, frame.t_capture
        positions, quaternions = frame.positions.copy(), frame.quaternions.copy()
        valid = frame.valid.copy()
        if spec.mocap_dropout_prob > 0:
            valid &= self.rng.random(self.n) >= spec.mocap_dropout_prob
        if _in_window(t, spec.mocap_dropout_start_s, spec.mocap_dropout_duration_s):
            valid[self.dropout_victim] = False
        i = self.freeze_victim
        if _in_window(t, spec.mocap_freeze_start_s, spec.mocap_freeze_duration_s):
            if self._frozen is None:
                self._frozen = (positions[i].copy(), quaternions[i].copy())
            positions[i], quaternions[i] = self._frozen
            valid[i] = True  # the system re-sends the old pose as if it were new
        if spec.mocap_swap_at_s is not None and t >= spec.mocap_swap_at_s:
            a, b = self._swap
            positions[[a, b]] = positions[[b, a]]
            quaternions[[a, b]] = quaternions[[b, a]]
            valid[[a, b]] = valid[[b, a]]
        return MocapFrame(frame.t_capture, positions, quaternions, valid)

    # --- radio links and vehicles -------------------------------------------------------------

    def link_ok(self, t: float) -> np.ndarray:
        ok = np.ones(self.n, dtype=bool)
        spec = self.spec
        if _in_window(t, spec.follower_link_loss_start_s, spec.follower_link_loss_duration_s):
            ok[self.link_victim] = False
        return ok

    def gust(self, t: float, heights_above_pad: np.ndarray) -> np.ndarray | None:
        """The mean wind (3,) m/s to set now, or None for no change: the gust starts the first
        time any drone is within `gust_height_m` of the pad and lasts `gust_duration_s`."""
        spec = self.spec
        if not any(spec.gust_at_touchdown_mps):
            return None
        if self._gust_until is None:
            if np.any((heights_above_pad > 0) & (heights_above_pad < spec.gust_height_m)):
                self._gust_until = t + spec.gust_duration_s
                return np.asarray(spec.gust_at_touchdown_mps, float)
            return None
        if t >= self._gust_until and math.isfinite(self._gust_until):
            self._gust_until = math.inf
            return np.zeros(3)
        return None


class TurningRobot:
    """The robot, turning left with constant curvature from `turn_at_s` on (a fault).

    The curvature is `turn_rate_rad_s` divided by the speed at the turn (a differential drive
    turns on a radius; at constant speed the yaw rate is the one asked for). Distance along the
    path keeps the robot's own speed profile, braking fault included."""

    def __init__(self, robot: Robot, turn_at_s: float, turn_rate_rad_s: float):
        self.robot = robot
        self.turn_at_s = turn_at_s
        self._start = robot.state(turn_at_s)
        s0, v0 = robot._distance_along(turn_at_s)
        self._s0 = s0
        self._curvature = turn_rate_rad_s / v0 if v0 > 1e-6 else 0.0

    def __getattr__(self, name: str) -> Any:
        return getattr(self.robot, name)

    def state(self, t: float) -> PlatformState:
        if t <= self.turn_at_s or self._curvature == 0.0:
            return self.robot.state(t)
        s, speed = self.robot._distance_along(t)
        ds, k, h0 = s - self._s0, self._curvature, self._start.yaw
        heading = h0 + k * ds
        # Closed-form arc from the pose at the turn.
        dx = (math.sin(heading) - math.sin(h0)) / k
        dy = (math.cos(h0) - math.cos(heading)) / k
        start = self._start
        position = start.position + np.array([dx, dy, 0.0])
        velocity = np.array([speed * math.cos(heading), speed * math.sin(heading), 0.0])
        return type(start)(position, heading, velocity, speed * k)
