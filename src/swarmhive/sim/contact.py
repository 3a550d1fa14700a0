"""Contact between the drones and the floor, the robot and its pad, and between drones.

A drone's position is taken as the point it stands on (its feet): it touches a surface when its
z reaches the surface's height. Surfaces: the floor (z = 0) and the pad on top of the robot
(z = pad height, within the pad radius of the robot's axis); the robot is a vertical cylinder.

Outcomes of touching (vectorised over drones, decided once per step):
- the pad, centre within `pad radius - edge margin` of the axis, slower than the crash speed
  relative to the pad: LANDED_PAD; the touchdown point is kept in the platform frame and the drone
  rides with the robot from then on;
- the pad's rim (centre beyond that margin), the robot's side (below the pad, body overlapping
  the cylinder), or any surface faster than the crash speed: CRASHED (motors off, pose frozen);
- the floor away from the robot, gently: LANDED_FLOOR.
A resting drone with its motors on lifts off (FLYING) once its thrust carries it up.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

# Rotor plane above the feet (Crazyflie 2.1 motor mounts, ~2 cm): the ground-effect height.
ROTOR_PLANE_ABOVE_FEET_M = 0.02
# A drone whose feet are this far below the pad surface came through its side, not its top.
MAX_PENETRATION_M = 0.05


class DroneStatus(IntEnum):
    """What a drone is doing, as far as contact is concerned."""

    IDLE = 0  # at rest on the floor before its first take-off
    FLYING = 1
    LANDED_PAD = 2  # on the pad, riding with the robot
    CRASHED = 3  # hit the floor, the robot's side or the pad's edge too hard; motors off
    LANDED_FLOOR = 4  # touched the floor gently away from the robot


def classify_touch(heights: np.ndarray, distances_xy: np.ndarray, rel_speeds: np.ndarray,
                   pad_height: float, pad_radius: float, edge_margin: float,
                   robot_radius: float, body_radius: np.ndarray,
                   crash_speed: float) -> np.ndarray:
    """Status each drone gets from its contact this step, or FLYING where it touches nothing.

    heights (N,) m feet above the floor; distances_xy (N,) m from the robot's axis; rel_speeds
    (N,) m/s relative to the surface it may touch (pad speed over the robot, floor otherwise).
    """
    below_pad = heights < pad_height
    overlapping_robot = distances_xy < robot_radius + body_radius
    through_top = heights > pad_height - MAX_PENETRATION_M
    robot_contact = below_pad & overlapping_robot
    on_pad = robot_contact & through_top & (distances_xy <= pad_radius - edge_margin)
    floor_contact = (heights <= 0.0) & ~overlapping_robot
    fast = rel_speeds > crash_speed
    status = np.full(len(heights), int(DroneStatus.FLYING))
    status[floor_contact] = DroneStatus.LANDED_FLOOR
    status[on_pad] = DroneStatus.LANDED_PAD
    status[(robot_contact & ~on_pad) | ((floor_contact | on_pad) & fast)] = DroneStatus.CRASHED
    return status


def surface_heights(distances_xy: np.ndarray, heights: np.ndarray, pad_height: float,
                    pad_radius: float) -> np.ndarray:
    """(N,) m: height of the surface under each drone (the pad where above it, else the floor)."""
    return np.where((distances_xy < pad_radius) & (heights >= pad_height), pad_height, 0.0)


class PairContacts:
    """Drone-drone contact episodes and the minimum clearance among airborne drones.

    Contact: centre distance below the sum of body radii. Each pair is recorded once per episode
    (again only after it has separated), where at least one of the two is airborne; the minimum
    clearance (distance minus radii sum) is over pairs both airborne.
    """

    def __init__(self, body_radius: np.ndarray):
        n = len(body_radius)
        self.i, self.j = np.triu_indices(n, 1)
        self.radii_sum = body_radius[self.i] + body_radius[self.j]
        self.in_contact = np.zeros(len(self.i), dtype=bool)
        self.collisions: list[tuple[float, int, int]] = []
        self.min_clearance_m = float("inf")

    def update(self, t: float, positions: np.ndarray, airborne: np.ndarray) -> None:
        if len(self.i) == 0:
            return
        delta = positions[self.i] - positions[self.j]
        clearance = np.sqrt(np.einsum("ij,ij->i", delta, delta)) - self.radii_sum
        both = airborne[self.i] & airborne[self.j]
        if both.any():
            self.min_clearance_m = min(self.min_clearance_m, float(clearance[both].min()))
        touching = (clearance < 0.0) & (airborne[self.i] | airborne[self.j])
        new = touching & ~self.in_contact
        if new.any():
            for k in np.flatnonzero(new):
                self.collisions.append((t, int(self.i[k]), int(self.j[k])))
        self.in_contact = touching
