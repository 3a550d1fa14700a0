"""Which drone takes which slot: the assignment minimising the sum of squared travel distances.

Why squared distances (Turpin, Michael and Kumar, "CAPT", IJRR 2014): for any two drones a, b
sent to slots A, B by the optimal squared-distance assignment, swapping their slots cannot
lower the cost, |a-A|^2 + |b-B|^2 <= |a-B|^2 + |b-A|^2, which expands to (a-b).(A-B) >= 0.
If all drones fly straight lines and arrive together (positions a + t (A - a), t in [0, 1]),
their separation is (1-t)(a-b) + t(A-B), whose square is
(1-t)^2 |a-b|^2 + t^2 |A-B|^2 + 2 t (1-t) (a-b).(A-B) >= min(|a-b|, |A-B|)^2 / 2, so no two
paths ever meet: the separation never drops below 1/sqrt(2) of the smaller of the start and
goal separations. (Segments may still cross in space at different times; what cannot happen
is two drones at the crossing together.) Minimising plain distances gives no such bound.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment


def assign_slots(
    positions: np.ndarray, slots: np.ndarray, fixed: dict[int, int] | None = None
) -> np.ndarray:
    """(N,) slot index per drone, minimising the total squared horizontal travel.

    positions (N,2) or (N,3) m, world or platform frame (the same as slots); slots (M,2),
    M >= N. fixed maps drone index -> slot index (e.g. {leader_index: 0} pins the leader to the
    centre slot); the others are assigned optimally among the remaining slots."""
    xy = np.asarray(positions, dtype=float)[:, :2]
    slots = np.asarray(slots, dtype=float)
    n, m = len(xy), len(slots)
    if m < n:
        raise ValueError(f"{n} drones need at least {n} slots, got {m}")
    fixed = dict(fixed or {})
    if len(set(fixed.values())) != len(fixed):
        raise ValueError(f"two drones pinned to one slot: {fixed}")
    for drone, slot in fixed.items():
        if not (0 <= drone < n and 0 <= slot < m):
            raise ValueError(f"pin {drone} -> {slot} is out of range ({n} drones, {m} slots)")
    assignment = np.full(n, -1, dtype=int)
    for drone, slot in fixed.items():
        assignment[drone] = slot
    free_drones = np.setdiff1d(np.arange(n), list(fixed))
    free_slots = np.setdiff1d(np.arange(m), list(fixed.values()))
    if len(free_drones):
        delta = xy[free_drones, None, :] - slots[None, free_slots, :]
        cost = np.einsum("ijk,ijk->ij", delta, delta)
        rows, cols = linear_sum_assignment(cost)
        assignment[free_drones[rows]] = free_slots[cols]
    return assignment
