"""The spiral search: where the leader flies, and looks, while the tag has never been seen.

The tag stands on the robot's rear edge facing backward, so a camera turning on the spot at
the take-off point sees it only while the robot happens to be ahead of the swarm, driving
away from it; a swarm that takes off beside or ahead of the robot may never be so placed. The
spiral moves the camera instead: the leader flies out along its take-off heading to the
spiral's start, then around the take-off area counter-clockwise on a spiral that widens by
`mission.search_spiral_spacing_m` a turn up to the configured radius, and circles there,
looking outward (away from the take-off centre) while the spiral widens: every tag that faces
the take-off area (a robot driving away from it, the common case a few seconds into a flight)
crosses the camera's view once a turn, from ever farther out. On the outer ring the leader
looks back inward across the take-off area every other turn, beginning with the first: a
robot standing with its nose toward the swarm shows its tag only from beyond it.

Bounded by the ground station's own settings only (mission.search_*): the take-off area is
where the drones took off (motion capture), never where the robot is. Every drone's goal stays
within `search_radius_m` of the take-off centre: the leader's outer ring is as wide as the
formation round it allows (its offsets from the leader, turned with the outward heading).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmhive.config import MissionSpec
from swarmhive.geometry import wrap_angle

_STEP_S = 0.01  # integration step of the spiral's table


@dataclass(frozen=True)
class SearchPoint:
    """The leader's goal on the pattern at one moment."""

    position_xy: np.ndarray  # (2,) world, m
    velocity_xy: np.ndarray  # (2,) m/s
    # The formation's heading around the leader (rad): outward from the take-off centre, so
    # the followers (beside the leader in the pad's layout) fly ahead of and behind it along
    # its path, as they stood beside it at take-off: the heading the leg out begins with, and
    # one that turns only as fast as the spiral (a turn to the direction of travel where the
    # spiral begins swung the followers across the leader's path).
    heading: float
    look: float  # the leader's yaw (rad): outward from the take-off centre, or back inward


class SpiralSearch:
    """The leader's spiral around `centre_xy`, from `start_xy` (its take-off point) and its
    take-off `heading`. `offsets` (N, 2): each drone's offset from the leader in the search
    formation, in the frame of its heading (x outward from the centre, y along the path, the
    leader's own row zero): kept inside the radius, the fastest of them at the search speed."""

    def __init__(self, mission: MissionSpec, centre_xy: np.ndarray, start_xy: np.ndarray,
                 heading: float, offsets: np.ndarray):
        self.centre = np.asarray(centre_xy, dtype=float)
        self.speed = mission.search_speed_mps
        self.max_turn_rate = mission.search_max_turn_rate_rad_s
        self.offsets = np.asarray(offsets, dtype=float).reshape(-1, 2)
        # The widest ring that keeps every drone within the radius: |(r + a, b)| <= R.
        radius = mission.search_radius_m
        along = self.offsets[:, 1] ** 2
        room = np.sqrt(np.maximum(radius ** 2 - along, 0.0)) - self.offsets[:, 0]
        self.outer_m = max(float(room.min()), 0.0)
        self.inner_m = min(mission.search_spiral_start_m, self.outer_m)
        self.growth_per_rad = mission.search_spiral_spacing_m / (2 * np.pi)
        self.start = np.asarray(start_xy, dtype=float)
        self.phi0 = float(heading)
        first = self.centre + self.inner_m * np.array([np.cos(heading), np.sin(heading)])
        leg = first - self.start
        self.leg_s = float(np.linalg.norm(leg)) / self.speed
        self.leg_velocity = leg / self.leg_s if self.leg_s > 0 else np.zeros(2)
        self._spiral_table()

    def farthest_m(self, radius: float) -> float:
        """The farthest drone's distance from the centre with the leader at `radius`."""
        return float(np.hypot(radius + self.offsets[:, 0], self.offsets[:, 1]).max())

    def _turn_rate(self, radius: float) -> float:
        """rad/s at this radius: the fastest drone (the farthest from the centre) at the search
        speed, and no faster than the camera turns without blurring the tag."""
        return min(self.max_turn_rate, self.speed / max(self.farthest_m(radius), 1e-9))

    def _spiral_table(self) -> None:
        """Angle swept against time, from the spiral's start until its radius reaches the outer
        ring (tabulated: dphi/dt depends on the radius, which grows with phi)."""
        times, angles = [0.0], [0.0]
        phi, t = 0.0, 0.0
        while self._radius(phi) < self.outer_m - 1e-9 and self.growth_per_rad > 0:
            phi += self._turn_rate(self._radius(phi)) * _STEP_S
            t += _STEP_S
            times.append(t)
            angles.append(phi)
        self._times, self._angles = np.array(times), np.array(angles)
        self.ring_s = t  # the spiral's duration; the outer ring after it

    def _radius(self, phi: float) -> float:
        return min(self.inner_m + self.growth_per_rad * phi, self.outer_m)

    def at(self, elapsed_s: float) -> SearchPoint:
        """The leader's goal `elapsed_s` into the search."""
        elapsed = max(float(elapsed_s), 0.0)
        if elapsed < self.leg_s:  # out along the take-off heading to the spiral's start
            return SearchPoint(self.start + self.leg_velocity * elapsed,
                               self.leg_velocity.copy(), self.phi0, self.phi0)
        t = elapsed - self.leg_s
        look_back = False
        if t <= self.ring_s:
            phi = float(np.interp(t, self._times, self._angles))
        else:
            on_ring = self._turn_rate(self.outer_m) * (t - self.ring_s)
            phi = float(self._angles[-1]) + on_ring
            look_back = int(on_ring // (2 * np.pi)) % 2 == 0
        radius = self._radius(phi)
        angle = self.phi0 + phi
        outward = np.array([np.cos(angle), np.sin(angle)])
        along = np.array([-outward[1], outward[0]])  # counter-clockwise
        rate = self._turn_rate(radius)
        growing = self.growth_per_rad if radius < self.outer_m else 0.0
        velocity = rate * (radius * along + growing * outward)
        look = angle + np.pi if look_back else angle
        return SearchPoint(self.centre + radius * outward, velocity, float(wrap_angle(angle)),
                           float(wrap_angle(look)))
