"""Which drone takes which pad slot, and the formation's goals in the world.

The pad's slots come from its declared layout (`config.pad_layout`); the assignment is made
once, from where the drones take off and the leader's heading then, with the leader pinned to
the centre slot. A follower's
goal is the leader's goal plus its slot offset rotated by the platform heading: the followers
carry no sensing, so nothing else enters their goals.
"""

from __future__ import annotations

import numpy as np

from swarmhive.config import GroundStationConfig
from swarmhive.planning import assign_slots, formation_goals, slots_for


class FormationPlan:
    def __init__(self, config: GroundStationConfig, radii: np.ndarray):
        self.leader = config.leader_index
        self.pad_slots = slots_for(config.pad, radii)
        # Before assignment, drone i takes slot i (the scenario's order).
        self.slots = self.pad_slots.copy()

    def assign(self, positions: np.ndarray, heading: float = 0.0) -> None:
        """Give each drone the slot that minimises total travel; the leader takes the centre.

        `positions` are where the swarm takes off and `heading` (rad) the heading the
        formation is first flown in (the leader's yaw at take-off): the slots are laid out in
        that heading's frame, so the drones' offsets from the leader are measured in it too.
        Measured in the world frame, a swarm facing any other way than +x was given slots
        across each other, and a follower crossed the leader to reach its own.
        """
        centre = int(np.argmin(np.linalg.norm(self.pad_slots, axis=1)))
        c, s = float(np.cos(heading)), float(np.sin(heading))
        offset = positions[:, :2] - positions[self.leader, :2]
        relative = np.column_stack([c * offset[:, 0] + s * offset[:, 1],
                                    -s * offset[:, 0] + c * offset[:, 1]])
        order = assign_slots(relative, self.pad_slots - self.pad_slots[centre],
                             fixed={self.leader: centre})
        self.slots = self.pad_slots[order]

    def goals(self, pad_centre: np.ndarray, heading: float) -> np.ndarray:
        """World goals (N,3) with the pad centre at `pad_centre` (3,) and heading (rad)."""
        # Plain floats: the same products as on numpy scalars, without their cost per operation.
        c, s = float(np.cos(heading)), float(np.sin(heading))
        lx, ly = self.slots[self.leader].tolist()
        leader_goal = np.asarray(pad_centre, dtype=float) + np.array(
            [c * lx - s * ly, s * lx + c * ly, 0.0])
        return self.around_leader(leader_goal, heading)

    def around_leader(self, leader_goal: np.ndarray, heading: float) -> np.ndarray:
        """The formation's goals (N,3) given only the leader's goal and the heading."""
        # formation_goals takes each slot's offset from the leader's slot itself.
        return formation_goals(leader_goal, heading, self.slots, self.leader)
