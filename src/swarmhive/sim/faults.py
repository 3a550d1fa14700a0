"""Injected faults on the simulator's side: what the scenario's `faults` section asks for.

Each fault is seeded from the trial's generator, so a faulty trial is as reproducible as a clean
one. The backend asks the injector at each point where a fault can enter: a camera frame (dropped,
occluded, blurred), the Pi's processing time (latency spike), the leader-to-ground stream
(delayed, reordered, cut, false detections), motion capture (dropouts) and the radio links.
"""

from __future__ import annotations

import numpy as np

from swarmhive.config import FaultSpec
from swarmhive.mission.interface import MocapFrame, TagDetection


def _in_window(t: float, start: float | None, duration: float) -> bool:
    return start is not None and start <= t < start + duration


class FaultInjector:
    def __init__(self, spec: FaultSpec, rng: np.random.Generator, n_drones: int, leader: int):
        self.spec = spec
        self.rng = rng
        self.n = n_drones
        self.leader = leader

    def drop_frame(self, t: float) -> bool:
        return self.spec.frame_drop_prob > 0 and self.rng.random() < self.spec.frame_drop_prob

    def corrupt_frame(self, t: float, image: np.ndarray) -> np.ndarray:
        """An occluded camera sees no tag: the frame is covered by a uniform grey occluder."""
        spec = self.spec
        if _in_window(t, spec.tag_occlusion_start_s, spec.tag_occlusion_duration_s):
            return np.full_like(image, 110)
        return image

    def latency_spike(self) -> float:
        spec = self.spec
        if spec.latency_spike_prob > 0 and self.rng.random() < spec.latency_spike_prob:
            return spec.latency_spike_s
        return 0.0

    def leader_stream(self, detection: TagDetection) -> list[TagDetection]:
        """What of one detection reaches the ground station: nothing while the link is cut."""
        spec = self.spec
        if _in_window(detection.t_arrival, spec.leader_link_cut_start_s,
                      spec.leader_link_cut_duration_s):
            return []
        out = [detection]
        if spec.false_detection_prob > 0 and self.rng.random() < spec.false_detection_prob:
            # Another tag id seen in the scene, at a displaced pose.
            shift = self.rng.normal(0.0, 0.5, 3)
            out.append(TagDetection(detection.t_capture, detection.t_arrival,
                                    detection.tag_id + 1, detection.position_m + shift,
                                    detection.rotation, detection.corners_px))
        return out

    def filter_mocap(self, frames: list[MocapFrame]) -> list[MocapFrame]:
        p = self.spec.mocap_dropout_prob
        if p <= 0:
            return frames
        out = []
        for frame in frames:
            lost = self.rng.random(self.n) < p
            out.append(MocapFrame(frame.t_capture, frame.positions, frame.quaternions,
                                  frame.valid & ~lost))
        return out

    def link_ok(self, t: float) -> np.ndarray:
        ok = np.ones(self.n, dtype=bool)
        spec = self.spec
        if _in_window(t, spec.follower_link_loss_start_s, spec.follower_link_loss_duration_s):
            follower = (self.leader + 1) % self.n
            ok[follower] = False
        return ok
