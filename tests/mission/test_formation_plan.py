"""Which drone takes which pad slot: the assignment is made in the frame of the heading the
formation is first flown in (the leader's yaw at take-off), so whatever way the swarm faces,
no follower is sent across the leader to a slot on the other side."""

import itertools

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from swarmhive.config import load_scenario
from swarmhive.mission.formation_plan import FormationPlan

PAPER = load_scenario().ground_station
RADII = np.array([0.12, 0.07, 0.07])


def _squared_travel(positions: np.ndarray, goals: np.ndarray) -> float:
    return float(((positions[:, :2] - goals[:, :2]) ** 2).sum())


@settings(max_examples=60, deadline=None)
@given(heading=st.floats(-np.pi, np.pi), line_angle=st.floats(-np.pi, np.pi),
       jitter=st.lists(st.floats(-0.15, 0.15), min_size=6, max_size=6))
@example(heading=2.95, line_angle=np.pi / 2, jitter=[0.0] * 6)  # a held-out world's start
def test_the_slots_flown_at_the_take_off_heading_are_the_least_travel(heading, line_angle,
                                                                     jitter):
    # The swarm's start: a line of three 0.4 m apart, at any angle, jittered.
    along = np.array([np.cos(line_angle), np.sin(line_angle)])
    xy = np.array([0.0, 0.4, -0.4])[:, None] * along + np.reshape(jitter, (3, 2))
    positions = np.column_stack([xy, np.zeros(3)])
    plan = FormationPlan(PAPER, RADII)
    plan.assign(positions, heading)
    leader = PAPER.leader_index
    goals = plan.around_leader(positions[leader], heading)
    assert np.array_equal(goals[leader], positions[leader]), "the leader keeps its own place"
    # Against every other way of giving the followers the same slots, flown at that heading.
    followers = [i for i in range(3) if i != leader]
    best = _squared_travel(positions, goals)
    for order in itertools.permutations(followers):
        swapped = goals.copy()
        swapped[followers] = goals[list(order)]
        assert best <= _squared_travel(positions, swapped) + 1e-12
