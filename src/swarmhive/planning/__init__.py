"""swarmhive.planning: the paper's artificial potential field and the landing formations.

Pure numpy over the swarm (arrays of shape (N, ...)); no dependency on a backend.
"""

from swarmhive.planning.apf import ApfPlanner, PlannerOutput, apf_force, apf_potential
from swarmhive.planning.assignment import assign_slots
from swarmhive.planning.formation import delta_slots, formation_goals, pad_slots, slots_for

__all__ = [
    "ApfPlanner",
    "PlannerOutput",
    "apf_force",
    "apf_potential",
    "assign_slots",
    "delta_slots",
    "formation_goals",
    "pad_slots",
    "slots_for",
]
