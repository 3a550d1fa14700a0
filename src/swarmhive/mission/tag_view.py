"""Keep the tag in the leader's view: how far along the platform's heading the swarm may aim.

Why. The leader's slot is the pad centre, 0.48 m behind the upright tag; from the tracking
height (0.20 m over the pad) the tag's lower edge is 8-9 degrees above the bottom of the
frame. A robot that brakes at 2 m/s^2 makes the leader, following it, pitch nose-up by
atan(2 / 9.81) = 11.5 degrees, and the tag drops out of the bottom of the frame; a goal
predicted past a robot that has stopped flies the camera over the tag. Either way the track is
lost, and a forward camera that has passed the tag cannot find it again. Behind the tag, it
can: the tag is then ahead of it whether the robot stopped or drove on.

So each tick the formation's goals are moved back along the platform's heading, as one body,
until the leader's camera is at least `TagView.min_distance_m` behind the tag, where the tag's
lower edge stays inside the frame of a level leader at its measured height (the pinhole's
vertical field of view, the camera's mount and pitch, less a margin for small pitches). Not at
the leader's measured pitch: a leader braking towards the bound pitches nose-up, the bound
then moves back, and it brakes harder (stop-and-go seed 2000000000: the goals moved back
1.2 m while the leader overshot and lost the tag). Level is where a leader that has stopped
behind the bound sees the tag again, within the tag-lost time-out. The tag's position is the more
conservative of the estimate's and the last fix's carried forward as if the robot braked at
the declared `PlatformPrior.max_brake_mps2` from the fix's capture time on: a filter that
has not yet seen the brake (or sees no fix at all once the tag is lost) predicts the robot
past where it may have stopped.

Geometry only: the ground station's configuration (camera, tag, leader vehicle, platform
prior) and its observations (the leader's motion-capture pose), never the world.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from swarmhive.config import GroundStationConfig

# A tag36h11 marker's white border is one cell wide around the 8-cell black square (whose edge
# is TagSpec.size_m): the detector needs it inside the frame too.
_TAG_OUTER_PER_BLACK = 10.0 / 8.0


def braking_reach_m(speed_mps: float, elapsed_s: float, brake_mps2: float) -> float:
    """Distance (m) a body at `speed_mps` covers in `elapsed_s` braking at `brake_mps2` to a
    standstill (and then standing): the least it can have moved."""
    speed = max(float(speed_mps), 0.0)
    elapsed = max(float(elapsed_s), 0.0)
    t = min(elapsed, speed / brake_mps2)
    return speed * t - 0.5 * brake_mps2 * t * t


@dataclass(frozen=True)
class TagView:
    """The leader camera's view of the upright tag, in the vertical plane along its heading.

    `lower_edge_rad`: the frame's lower edge below the body's forward axis (the camera's pitch
    plus half its vertical field of view) less `margin_rad`; `camera_ahead_m`, `camera_up_m`:
    the camera's mount in the body; `tag_ahead_m`: the tag ahead of the pad centre;
    `tag_bottom_m`: the tag's lower edge (its white border) above the pad's surface;
    `max_distance_m`: the largest stand-off asked for (a camera pitched past its lower edge
    would ask for any)."""

    lower_edge_rad: float
    camera_ahead_m: float
    camera_up_m: float
    tag_ahead_m: float
    tag_bottom_m: float
    max_distance_m: float

    @classmethod
    def from_config(cls, config: GroundStationConfig, margin_deg: float) -> TagView:
        camera = config.camera
        leader = config.drones[config.leader_index]
        mount = config.vehicles[leader.vehicle].camera_mount_m
        tag = config.tag
        lower = math.radians(camera.pitch_down_deg + 0.5 * camera.vfov_deg - margin_deg)
        return cls(lower_edge_rad=lower, camera_ahead_m=float(mount[0]),
                   camera_up_m=float(mount[2]), tag_ahead_m=float(tag.position_m[0]),
                   tag_bottom_m=float(tag.position_m[2] - 0.5 * tag.size_m * _TAG_OUTER_PER_BLACK),
                   max_distance_m=config.mission.search_standoff_m)

    def min_distance_m(self, body_height_above_pad_m: float) -> float:
        """Least horizontal distance (m) from the camera to the tag at which the tag's lower
        edge is inside the frame of a level leader this high over the pad."""
        drop = body_height_above_pad_m + self.camera_up_m - self.tag_bottom_m
        if drop <= 0.0:
            return 0.0  # the camera is level with the tag's foot or below it
        if self.lower_edge_rad <= 0.0:
            return self.max_distance_m
        return min(drop / math.tan(min(self.lower_edge_rad, 0.5 * math.pi - 1e-6)),
                   self.max_distance_m)

    def goal_shift_m(self, leader_goal_along_m: float, tag_along_m: float,
                     body_height_above_pad_m: float, slot_to_tag_m: float = math.inf) -> float:
        """How far (m, >= 0) to move the goals back along the heading so that the leader's
        camera, at its goal, is `min_distance_m` behind a tag at `tag_along_m` (both
        coordinates along the platform's heading). `slot_to_tag_m` is the camera's distance to
        the tag with the leader at its own slot: where that is nearer than `min_distance_m`
        (a level camera, `fast`), the slot itself does not keep the tag's edge inside the
        margin, and holding the swarm back to it would hold it back for good (a swarm held
        back never descends); then the goals are only kept from carrying the camera past the
        tag."""
        camera_along = leader_goal_along_m + self.camera_ahead_m
        stand_off = self.min_distance_m(body_height_above_pad_m)
        if slot_to_tag_m < stand_off:
            stand_off = 0.0
        return max(camera_along - (tag_along_m - stand_off), 0.0)
