"""Landing formations: slot offsets on the pad and the goals they give in the world frame.

Slots are (x, y) offsets in the platform frame (origin at the pad centre, x forward along the
robot's heading, y to its left, metres). A follower's goal is computed only from the leader's
goal and the formation, so followers need no sensing of their own (paper, section III).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.distance import pdist

LAYOUTS = ("delta", "line", "disc", "grid")


def delta_slots(spacing_m: float, setback_m: float = 0.0) -> np.ndarray:
    """(3,2) slots of the paper's Delta formation: leader (0, 0), follower left (-setback, +s),
    follower right (-setback, -s).

    The paper calls its three-drone formation "Delta" and its pad holds the leader in the centre
    with one follower on each side, so by default (setback 0) the slots lie on the pad's lateral
    line: a flat delta. A positive `setback_m` moves both followers behind the leader (toward
    -x) to make a true triangle, the leader at its apex."""
    # + 0.0 turns -0.0 into 0.0, so printed slots read as the pad does.
    return np.array([[0.0, 0.0], [-setback_m, spacing_m], [-setback_m, -spacing_m]]) + 0.0


def _line(n: int, spacing_m: float) -> np.ndarray:
    y = (np.arange(n) - 0.5 * (n - 1)) * spacing_m
    return np.stack([np.zeros(n), y], axis=1)


def _disc(n: int, spacing_m: float) -> np.ndarray:
    """A centre slot, then rings k = 1, 2, ... of radius k s holding floor(2 pi k) slots each,
    whose chord 2 k s sin(pi / floor(2 pi k)) is never below s; the outer ring spreads out."""
    slots = [np.zeros((1, 2))]
    left, ring = n - 1, 1
    while left > 0:
        count = min(int(np.floor(2.0 * np.pi * ring)), left)
        angle = 2.0 * np.pi * np.arange(count) / count
        slots.append(ring * spacing_m * np.stack([np.cos(angle), np.sin(angle)], axis=1))
        left -= count
        ring += 1
    return np.concatenate(slots)[:n]


def _grid(n: int, spacing_m: float) -> np.ndarray:
    """The n cells of a square lattice nearest the centre (a compact, roughly round patch)."""
    half = int(np.ceil(np.sqrt(n)))
    k = np.arange(-half, half + 1)
    cells = np.stack(np.meshgrid(k, k, indexing="ij"), axis=-1).reshape(-1, 2) * spacing_m
    # Nearest first; ties broken by angle so the choice is deterministic and symmetric-ish.
    order = np.lexsort((np.arctan2(cells[:, 1], cells[:, 0]), np.round(np.hypot(*cells.T), 9)))
    return cells[order[:n]]


def pad_slots(
    n: int, layout: str, spacing_m: float, pad_radius_m: float, radii: np.ndarray
) -> np.ndarray:
    """(n,2) slots in the platform frame for n drones, the centremost first (slot 0 is the
    leader's when one sits at the centre).

    layout: "delta" (n = 3, the paper's), "line" (lateral, along y), "disc" (rings), "grid".
    radii (n,) m are the drones' body radii. Because any drone may take any slot, the check is
    conservative: neighbouring slots must be at least the two largest radii apart, and every
    slot must hold the largest drone inside the pad. Raises ValueError naming what is wrong."""
    radii = np.asarray(radii, dtype=float)
    if n < 1:
        raise ValueError(f"need at least one drone, got n={n}")
    if radii.shape != (n,):
        raise ValueError(f"radii must have shape ({n},), got {radii.shape}")
    if spacing_m <= 0:
        raise ValueError(f"slot spacing must be positive, got {spacing_m} m")
    if layout == "delta":
        if n != 3:
            raise ValueError(f"layout 'delta' is for 3 drones, got {n}; use line, disc or grid")
        slots = delta_slots(spacing_m)
    elif layout == "line":
        slots = _line(n, spacing_m)
        slots = slots[np.argsort(np.abs(slots[:, 1]), kind="stable")]
    elif layout == "disc":
        slots = _disc(n, spacing_m)
    elif layout == "grid":
        slots = _grid(n, spacing_m)
    else:
        raise ValueError(f"unknown layout {layout!r}; expected one of {', '.join(LAYOUTS)}")
    largest = np.sort(radii)[::-1]
    if n > 1:
        needed = largest[0] + largest[1]
        closest = pdist(slots).min()
        if closest < needed:
            raise ValueError(
                f"slots {closest:.3f} m apart are closer than {needed:.3f} m, the two largest "
                f"drone radii ({largest[0]:.3f} + {largest[1]:.3f} m): neighbours would touch"
            )
    reach = np.hypot(slots[:, 0], slots[:, 1]) + largest[0]
    worst = int(np.argmax(reach))
    if reach[worst] > pad_radius_m:
        raise ValueError(
            f"pad radius {pad_radius_m:.3f} m is too small for {n} drones in layout {layout!r}: "
            f"slot {worst} at {reach[worst] - largest[0]:.3f} m from the centre needs "
            f"{reach[worst]:.3f} m for a drone of radius {largest[0]:.3f} m"
        )
    return slots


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
