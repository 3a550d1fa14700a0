"""Slot assignment: optimal by brute force, the leader pinned, and no two paths ever meet."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmhive.planning import assign_slots, pad_slots


def _squared_cost(positions, slots, assignment) -> float:
    return float(np.sum((positions[:, :2] - slots[assignment]) ** 2))


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 6))
def test_assignment_is_optimal_against_brute_force(seed, n) -> None:
    rng = np.random.default_rng(seed)
    positions = rng.uniform(-2, 2, (n, 3))
    slots = rng.uniform(-0.5, 0.5, (n, 2))
    best = min(_squared_cost(positions, slots, np.array(p))
               for p in itertools.permutations(range(n)))
    assignment = assign_slots(positions, slots)
    assert sorted(assignment) == list(range(n))
    assert _squared_cost(positions, slots, assignment) <= best + 1e-12


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 6))
def test_pinned_leader_takes_the_centre_and_the_rest_are_optimal(seed, n) -> None:
    rng = np.random.default_rng(seed)
    positions = rng.uniform(-2, 2, (n, 2))
    slots = pad_slots(n, "disc", 0.22, 5.0, np.full(n, 0.07))
    leader = int(rng.integers(n))
    assignment = assign_slots(positions, slots, fixed={leader: 0})
    assert assignment[leader] == 0
    others = [i for i in range(n) if i != leader]
    best = min(
        sum(np.sum((positions[i] - slots[s]) ** 2) for i, s in zip(others, p, strict=True))
        for p in itertools.permutations(range(1, n))
    )
    cost = sum(np.sum((positions[i] - slots[assignment[i]]) ** 2) for i in others)
    assert cost <= best + 1e-12


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 12))
def test_synchronised_straight_paths_never_meet(seed, n) -> None:
    """CAPT bound (assignment.py docstring): along straight lines flown together, every pair
    stays at least min(start gap, slot gap) / sqrt(2) apart, so no two drones meet."""
    rng = np.random.default_rng(seed)
    positions = rng.uniform(-2, 2, (n, 2))
    slots = pad_slots(n, "grid", 0.22, 5.0, np.full(n, 0.07))
    assignment = assign_slots(positions, slots)
    goals = slots[assignment]
    i, j = np.triu_indices(n, k=1)
    bound = np.minimum(np.linalg.norm(positions[i] - positions[j], axis=1),
                       np.linalg.norm(goals[i] - goals[j], axis=1)) / np.sqrt(2)
    t = np.linspace(0, 1, 201)[:, None, None]
    path = positions + t * (goals - positions)  # (T, n, 2)
    separation = np.linalg.norm(path[:, i] - path[:, j], axis=2).min(axis=0)
    assert (separation >= bound - 1e-12).all()


def test_a_crossing_assignment_is_never_chosen() -> None:
    # Two drones side by side, two slots ahead: the straight assignment, not the X.
    positions = np.array([[0.0, 1.0], [0.0, -1.0]])
    slots = np.array([[2.0, -1.0], [2.0, 1.0]])
    np.testing.assert_array_equal(assign_slots(positions, slots), [1, 0])
