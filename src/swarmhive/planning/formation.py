"""Landing formations: slot offsets on the pad and the goals they give in the world frame.

Slots are (x, y) offsets in the platform frame (origin at the pad centre, x forward along the
robot's heading, y to its left, metres). A follower's goal is computed only from the leader's
goal and the formation, so followers need no sensing of their own (paper, section III).
"""

from __future__ import annotations

import numpy as np

from swarmhive.config.pad_layout import LAYOUTS, delta_slots, pad_slots, slots_for

__all__ = ["LAYOUTS", "delta_slots", "formation_goals", "pad_slots", "slots_for"]

# Up to this many drones formation_goals runs on plain floats: numpy's fixed cost per call is
# most of the work there (the ground station computes the goals every tick).
SMALL_FORMATION = 10


def formation_goals(
    leader_goal: np.ndarray, heading: float, slot_offsets: np.ndarray, leader_index: int
) -> np.ndarray:
    """(N,3) world-frame goals: leader_goal (3,) m plus each slot's offset from the leader's slot
    (N,2, platform frame) rotated by the platform heading (rad about +z); all at the leader's z.
    The leader's own goal is leader_goal exactly, so the formation yaws about the leader."""
    leader_goal = np.asarray(leader_goal, dtype=float).reshape(3)
    offsets = np.asarray(slot_offsets, dtype=float)
    c, s = np.cos(heading), np.sin(heading)
    if len(offsets) <= SMALL_FORMATION:
        return _formation_goals_floats(leader_goal.tolist(), float(c), float(s),
                                       offsets.tolist(), leader_index)
    relative = offsets - offsets[leader_index]
    goals = np.tile(leader_goal, (len(offsets), 1))
    goals[:, 0] += c * relative[:, 0] - s * relative[:, 1]
    goals[:, 1] += s * relative[:, 0] + c * relative[:, 1]
    return goals


def _formation_goals_floats(leader_goal: list[float], c: float, s: float,
                            offsets: list[list[float]], leader_index: int) -> np.ndarray:
    """formation_goals on plain floats for a few drones, where numpy's cost per call is most
    of the work: the same operations in the same order, so the same goals."""
    gx, gy, gz = leader_goal
    lx, ly = offsets[leader_index][:2]
    rows = []
    for offset in offsets:
        rx, ry = offset[0] - lx, offset[1] - ly
        rows.append([gx + (c * rx - s * ry), gy + (s * rx + c * ry), gz])
    return np.array(rows, dtype=float).reshape(-1, 3)
