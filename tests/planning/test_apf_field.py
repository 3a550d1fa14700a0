"""The field itself: paper eqs. 3-5 on body clearance, its gradient, cut-off and stretch."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmhive.config import PlannerSpec
from swarmhive.planning import apf, apf_force, apf_potential


def _random_config(seed: int, n: int, stretch: float, min_clearance_m: float = 0.02):
    """Bodies at least min_clearance_m apart in the stretched metric, so rho > its floor."""
    scale = np.array([1.0, 1.0, 1.0 / stretch])
    rng = np.random.default_rng(seed)
    radii = rng.choice([0.07, 0.12], n)
    points = []
    while len(points) < n:
        q = rng.uniform([-0.5, -0.5, 0.5], [0.5, 0.5, 1.0])
        k = len(points)
        if all(np.linalg.norm((q - p) * scale) - radii[k] - radii[i] > min_clearance_m
               for i, p in enumerate(points)):
            points.append(q)
    goals = rng.uniform([-1, -1, 0.5], [1, 1, 1.5], (n, 3))
    return np.array(points), goals, radii


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 8), st.sampled_from([1.0, 1.8]),
       st.booleans())
def test_force_is_minus_the_finite_difference_gradient_of_the_potential(
    seed, n, stretch, goal_aware
) -> None:
    positions, goals, radii = _random_config(seed, n, stretch)
    spec = PlannerSpec(vertical_stretch=stretch, goal_aware_influence=goal_aware, eta=0.01)
    force = apf_force(positions, goals, radii, spec)
    h = 1e-6  # m; central differences, error O(h^2 * U''') far below the tolerance
    numeric = np.zeros_like(force)
    for axis in range(3):
        step = np.zeros(3)
        step[axis] = h
        for agent in range(n):
            plus, minus = positions.copy(), positions.copy()
            plus[agent] += step
            minus[agent] -= step
            u_plus = apf_potential(plus, goals, radii, spec)[agent]
            u_minus = apf_potential(minus, goals, radii, spec)[agent]
            numeric[agent, axis] = -(u_plus - u_minus) / (2 * h)
    np.testing.assert_allclose(force, numeric, rtol=1e-5, atol=1e-5 * (1 + np.abs(force).max()))


def test_two_bodies_match_the_paper_formula_on_clearance() -> None:
    spec = PlannerSpec(goal_aware_influence=False)
    radii = np.array([0.12, 0.07])
    positions = np.array([[0.0, 0.0, 1.0], [0.3, 0.0, 1.0]])
    goals = np.array([[1.0, 1.0, 1.0], [0.3, 0.0, 1.0]])
    rho = 0.3 - 0.12 - 0.07  # clearance between bodies, not the centre distance
    unit = np.array([-1.0, 0.0, 0.0])  # from the neighbour toward agent 0
    expected = -2 * spec.xi * (positions[0] - goals[0]) + spec.eta * (
        1 / rho - 1 / spec.d0_m
    ) / rho**2 * unit
    np.testing.assert_allclose(apf_force(positions, goals, radii, spec)[0], expected, rtol=1e-12)
    u = spec.xi * 2.0 + 0.5 * spec.eta * (1 / rho - 1 / spec.d0_m) ** 2
    assert apf_potential(positions, goals, radii, spec)[0] == pytest.approx(u, rel=1e-12)


def test_pairs_beyond_the_radius_of_influence_contribute_nothing() -> None:
    spec = PlannerSpec()
    radii = np.array([0.07, 0.07])
    gap = spec.d0_m + 0.001  # clearance just outside d0
    positions = np.array([[0.0, 0.0, 1.0], [0.14 + gap, 0.0, 1.0]])
    goals = positions + 0.5
    np.testing.assert_allclose(
        apf_force(positions, goals, radii, spec), -2 * spec.xi * (positions - goals), atol=0
    )


def test_goal_aware_influence_leaves_adjacent_slots_undisturbed() -> None:
    """Drones on the paper's pad slots (0.22 m apart, 0.03 m clearance for leader and a
    Crazyflie) feel no force there; with the plain field they are pushed apart."""
    radii = np.array([0.12, 0.07, 0.07])
    slots = np.array([[0.0, 0.0, 0.76], [0.0, 0.22, 0.76], [0.0, -0.22, 0.76]])
    aware = apf_force(slots, slots, radii, PlannerSpec())
    plain = apf_force(slots, slots, radii, PlannerSpec(goal_aware_influence=False))
    np.testing.assert_allclose(aware, 0.0, atol=1e-12)
    assert plain[1, 1] > 1.0 and plain[2, 1] < -1.0  # outward, many times the attraction scale


def test_vertical_stretch_spares_side_by_side_and_separates_stacked_drones() -> None:
    radii = np.array([0.07, 0.07])
    goals = np.zeros((2, 3))
    side = np.array([[0.0, 0.0, 1.0], [0.25, 0.0, 1.0]])
    stacked = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.25]])
    round_, stretched = PlannerSpec(goal_aware_influence=False), PlannerSpec(
        goal_aware_influence=False, vertical_stretch=1.5
    )
    def repulsion(points, spec):
        return apf_force(points, goals, radii, spec) + 2 * spec.xi * (points - goals)
    np.testing.assert_allclose(repulsion(side, stretched), repulsion(side, round_), rtol=1e-12)
    # Stacked 0.25 m apart: clearance 0.11 m when round, 0.027 m when stretched by 1.5.
    assert abs(repulsion(stacked, stretched)[1, 2]) > 20 * abs(repulsion(stacked, round_)[1, 2])


def test_neighbour_cut_off_for_large_swarms_equals_all_pairs(monkeypatch) -> None:
    rng = np.random.default_rng(7)
    n = 400
    positions = np.stack(np.meshgrid(*[np.arange(8) * 0.45] * 2, np.arange(7) * 0.45,
                                     indexing="ij"), -1).reshape(-1, 3)[:n]
    positions = positions + rng.uniform(-0.1, 0.1, positions.shape)
    radii = rng.choice([0.07, 0.12], n)
    goals = positions + rng.normal(0, 0.3, positions.shape)
    spec = PlannerSpec(vertical_stretch=1.5)
    monkeypatch.setattr(apf, "DENSE_PAIR_LIMIT", 0)  # the KD-tree's pairs
    sparse = apf_force(positions, goals, radii, spec)
    monkeypatch.setattr(apf, "DENSE_PAIR_LIMIT", 10**6)
    dense = apf_force(positions, goals, radii, spec)
    np.testing.assert_allclose(sparse, dense, rtol=1e-12, atol=1e-12)
    assert np.abs(dense + 2 * spec.xi * (positions - goals)).max() > 0.1  # repulsion present
