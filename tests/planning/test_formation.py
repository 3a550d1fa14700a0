"""Landing formations: the paper's Delta on the pad, general pad layouts, heading rotation."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.distance import pdist

from swarmhive.config import load_scenario
from swarmhive.planning import delta_slots, formation_goals, pad_slots


def test_delta_puts_the_leader_in_the_centre_and_a_follower_on_each_side() -> None:
    slots = delta_slots(0.22)
    np.testing.assert_array_equal(slots, [[0.0, 0.0], [0.0, 0.22], [0.0, -0.22]])
    triangle = delta_slots(0.22, setback_m=0.1)
    np.testing.assert_array_equal(triangle[1:, 0], [-0.1, -0.1])  # behind the leader


def test_paper_pad_fits_the_paper_swarm() -> None:
    scenario = load_scenario()
    radii = np.array([scenario.vehicles[d.vehicle].body_radius_m for d in scenario.drones])
    slots = pad_slots(3, scenario.pad.layout, scenario.pad.slot_spacing_m,
                      scenario.pad.radius_m, radii)
    np.testing.assert_array_equal(slots, delta_slots(scenario.pad.slot_spacing_m))


@settings(max_examples=30, deadline=None)
@given(st.floats(-np.pi, np.pi), st.integers(0, 2))
def test_formation_goals_rotate_with_the_platform_heading(heading, leader_index) -> None:
    slots = delta_slots(0.22)
    leader_goal = np.array([1.0, -2.0, 0.76])
    goals = formation_goals(leader_goal, heading, slots, leader_index)
    np.testing.assert_allclose(goals[leader_index], leader_goal, atol=1e-15)
    np.testing.assert_allclose(goals[:, 2], 0.76)  # same height as the leader
    # A rigid rotation of the slots: every distance kept, every offset turned by `heading`.
    np.testing.assert_allclose(pdist(goals[:, :2]), pdist(slots), atol=1e-12)
    rel_slots = slots - slots[leader_index]
    rel_goals = goals[:, :2] - leader_goal[:2]
    c, s = np.cos(heading), np.sin(heading)
    np.testing.assert_allclose(rel_goals, rel_slots @ np.array([[c, s], [-s, c]]), atol=1e-12)


def test_at_heading_ninety_degrees_the_left_follower_is_behind_along_world_minus_x() -> None:
    # Robot heading +y: its left (+y of the platform) is world -x.
    goals = formation_goals(np.zeros(3), np.pi / 2, delta_slots(0.22), leader_index=0)
    np.testing.assert_allclose(goals[1], [-0.22, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(goals[2], [0.22, 0.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("layout", ["line", "disc", "grid"])
@pytest.mark.parametrize("n", [1, 2, 5, 12, 30])
def test_layouts_give_n_distinct_slots_spaced_and_inside_the_pad(layout, n) -> None:
    radii = np.full(n, 0.07)
    radii[0] = 0.12
    spacing = 0.22
    slots = pad_slots(n, layout, spacing, 10.0, radii)
    assert slots.shape == (n, 2)
    if n > 1:
        assert pdist(slots).min() >= spacing - 1e-12
    even_line = layout == "line" and n % 2 == 0
    assert np.hypot(*slots[0]) == pytest.approx(spacing / 2 if even_line else 0.0)
    # The smallest pad that holds the largest drone on every slot is accepted, 1 mm less not.
    needed = np.hypot(*slots.T).max() + 0.12
    np.testing.assert_array_equal(pad_slots(n, layout, spacing, needed, radii), slots)
    with pytest.raises(ValueError, match="too small"):
        pad_slots(n, layout, spacing, needed - 0.001, radii)


def test_centremost_slot_comes_first() -> None:
    for layout in ("line", "disc", "grid"):
        slots = pad_slots(7, layout, 0.22, 2.0, np.full(7, 0.07))
        radius = np.hypot(*slots.T)
        assert radius[0] == radius.min()
        assert np.all(np.diff(radius) >= -1e-12) or layout == "disc"


def test_too_small_a_pad_is_rejected_with_the_reason() -> None:
    radii = np.full(12, 0.07)
    with pytest.raises(ValueError, match="pad radius 0.400 m is too small"):
        pad_slots(12, "disc", 0.22, 0.40, radii)
    with pytest.raises(ValueError, match="two largest drone radii"):
        pad_slots(3, "delta", 0.15, 1.0, np.array([0.12, 0.07, 0.07]))
    with pytest.raises(ValueError, match="'delta' is for 3 drones"):
        pad_slots(4, "delta", 0.22, 1.0, np.full(4, 0.07))
    with pytest.raises(ValueError, match="unknown layout"):
        pad_slots(3, "hexagon", 0.22, 1.0, np.full(3, 0.07))
