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
    through_top = heights > pad_height - MAX_PENETRATION_M
    # The pad may overhang the robot's body (a pad sized for ten on a 0.5 m robot): its top is
    # solid out to its own radius, the body below it only to the robot's.
    under_pad = distances_xy < np.maximum(pad_radius, robot_radius) + body_radius
    overlapping_robot = distances_xy < robot_radius + body_radius
    robot_contact = below_pad & ((through_top & under_pad) | overlapping_robot)
    on_pad = robot_contact & through_top & (distances_xy <= pad_radius - edge_margin)
    floor_contact = (heights <= 0.0) & ~overlapping_robot & ~(through_top & under_pad)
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

    Per update, squared distances of all pairs come from one vector of pair differences (small
    swarms) or one matrix product |p_i|^2 + |p_j|^2 - 2 p_i . p_j (large ones, upper triangle
    taken by precomputed flat indices); only the pairs close enough to matter (closer than the
    clearance so far, or touching) are looked at further.
    """

    GRAM_ABOVE_N = 16

    def __init__(self, body_radius: np.ndarray):
        self.radius = np.asarray(body_radius, dtype=float)
        self._pair_i, self._pair_j = np.triu_indices(len(self.radius), 1)
        self._pair_radii = self.radius[self._pair_i] + self.radius[self._pair_j]
        n = len(self.radius)
        if n > self.GRAM_ABOVE_N:  # Gram-path work arrays; pairs as flat indices of (N, N)
            self._pair_flat = self._pair_i * n + self._pair_j
            self._d2 = np.empty((n, n))
            # d2 = a.T @ b with a = [p; |p|^2; 1], b = [-2 p; 1; |p|^2]: one product.
            self._a, self._b = np.ones((2, 5, n))
            self._d2_pairs = np.empty(len(self._pair_i))
        self.max_radii_sum = 2.0 * float(self.radius.max()) if len(self.radius) else 0.0
        self.in_contact: set[tuple[int, int]] = set()
        self.collisions: list[tuple[float, int, int]] = []
        self.min_clearance_m = float("inf")

    def update(self, t: float, positions: np.ndarray, airborne: np.ndarray) -> None:
        """positions (3, N) m (rows x, y, z); airborne (N,) bool (flying, not resting)."""
        n = len(self.radius)
        if n < 2:
            return
        if n <= self.GRAM_ABOVE_N:  # every pair, as vectors over the N (N - 1) / 2 pairs
            i, j = self._pair_i, self._pair_j
            delta = positions[:, i] - positions[:, j]
            clearance = np.sqrt(np.einsum("ij,ij->j", delta, delta)) - self._pair_radii
        else:  # squared distances from the Gram matrix, then only the pairs that may matter
            a, b, d2 = self._a, self._b, self._d2
            a[0:3] = positions
            np.einsum("ij,ij->j", positions, positions, out=a[3])
            np.multiply(positions, -2.0, out=b[0:3])
            b[4] = a[3]
            np.matmul(a.T, b, out=d2)
            # Only the upper triangle (i < j, row-major as np.nonzero would list it).
            d2_pairs = np.take(d2, self._pair_flat, out=self._d2_pairs, mode="clip")
            reach = min(max(self.min_clearance_m, 0.0) + self.max_radii_sum, 1e9)
            close = np.flatnonzero(d2_pairs < reach * reach)
            i, j = self._pair_i[close], self._pair_j[close]
            clearance = np.sqrt(d2_pairs[close].clip(0.0)) - self._pair_radii[close]
        if not len(i):
            self.in_contact = set()
            return
        air_i, air_j = airborne[i], airborne[j]
        lowest = np.where(air_i & air_j, clearance, np.inf).min()
        if lowest < self.min_clearance_m:
            self.min_clearance_m = float(lowest)
        hits = (clearance < 0.0) & (air_i | air_j)
        if not hits.any():
            self.in_contact = set()
            return
        touching = {(int(i[k]), int(j[k])) for k in np.flatnonzero(hits)}
        for pair in sorted(touching - self.in_contact):
            self.collisions.append((t, *pair))
        self.in_contact = touching
