"""The pad's slots: where each drone lands, in the platform frame, for a declared layout.

Slots are (x, y) offsets in the platform frame (origin at the pad centre, x forward along the
robot's heading, y to its left, metres). This is the pad's own geometry, so it lives with its
configuration: a file whose slots overlap or leave the pad fails at load time.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial.distance import pdist

if TYPE_CHECKING:
    from swarmhive.config.ground_station import PadSpec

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
    check_slots(slots, pad_radius_m, radii, f"layout {layout!r}")
    return slots




def check_slots(slots: np.ndarray, pad_radius_m: float, radii: np.ndarray, what: str) -> None:
    """Raise ValueError unless neighbouring slots (n,2) are at least the two largest radii apart
    and every slot holds the largest drone inside the pad (any drone may take any slot)."""
    slots = np.asarray(slots, dtype=float)
    radii = np.asarray(radii, dtype=float)
    n = len(slots)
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
            f"pad radius {pad_radius_m:.3f} m is too small for {n} drones in {what}: "
            f"slot {worst} at {reach[worst] - largest[0]:.3f} m from the centre needs "
            f"{reach[worst]:.3f} m for a drone of radius {largest[0]:.3f} m"
        )


def slots_for(pad: PadSpec, radii) -> np.ndarray:
    """(n,2) slots of `pad` for drones of body radii `radii` (n,) m: its explicit `slots_xy`
    when given, else its layout. Raises ValueError naming what is wrong."""
    radii = np.asarray(radii, dtype=float)
    if pad.slots_xy is None:
        return pad_slots(len(radii), pad.layout, pad.slot_spacing_m, pad.radius_m, radii)
    slots = np.asarray(pad.slots_xy, dtype=float).reshape(-1, 2)
    if len(slots) != len(radii):
        raise ValueError(f"slots_xy: {len(slots)} slots for {len(radii)} drones")
    check_slots(slots, pad.radius_m, radii, "slots_xy")
    return slots
