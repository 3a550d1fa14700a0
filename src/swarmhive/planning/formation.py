"""Landing formations: slot offsets on the pad and the goals they give in the world frame.

Slots are (x, y) offsets in the platform frame (origin at the pad centre, x forward along the
robot's heading, y to its left, metres). A follower's goal is computed only from the leader's
goal and the formation, so followers need no sensing of their own (paper, section III).
"""

from __future__ import annotations

import numpy as np

from swarmhive.config.pad_layout import LAYOUTS, delta_slots, pad_slots, slots_for

__all__ = ["LAYOUTS", "delta_slots", "formation_goals", "pad_slots", "slots_for"]

def formation_goals(
    leader_goal: np.ndarray, heading: float, slot_offsets: np.ndarray, leader_index: int
) -> np.ndarray:
    """(N,3) world-frame goals: leader_goal (3,) m plus each slot's offset from the leader's slot
    (N,2, platform frame) rotated by the platform heading (rad about +z); all at the leader's z.
    The leader's own goal is leader_goal exactly, so the formation yaws about the leader."""
    leader_goal = np.asarray(leader_goal, dtype=float).reshape(3)
    offsets = np.asarray(slot_offsets, dtype=float)
    relative = offsets - offsets[leader_index]
    c, s = np.cos(heading), np.sin(heading)
    goals = np.tile(leader_goal, (len(offsets), 1))
    goals[:, 0] += c * relative[:, 0] - s * relative[:, 1]
    goals[:, 1] += s * relative[:, 0] + c * relative[:, 1]
    return goals
