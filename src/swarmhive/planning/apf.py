"""The paper's artificial potential field (eqs. 3-5), vectorised over the swarm, and the planner
that integrates it into setpoints every tick.

Per agent i, with every other agent j as an obstacle (paper, eqs. 3-5):

    U_i = xi |p_i - g_i|^2 + sum_j 0.5 eta (1/rho_ij - 1/d0_ij)^2   (rho_ij <= d0_ij, else 0)
    F_i = -dU_i/dp_i = -2 xi (p_i - g_i) + sum_j eta (1/rho_ij - 1/d0_ij) / rho_ij^2 * drho_ij/dp_i

rho_ij is the clearance between the two bodies, |S (p_i - p_j)| - r_i - r_j, not the distance
between centres: the leader (r ~ 0.12 m) and a Crazyflie (r ~ 0.07 m) differ. S = diag(1, 1,
1/vertical_stretch). With vertical_stretch > 1 each body is an ellipsoid stretched along z, so
a drone is held out of the column of downwash above and below another. What it does to the
landing: drones side by side at the same height (dz = 0, the pad's slots) see exactly the
spherical clearance, so their horizontal spacing and landing points are unchanged; a drone
approaching from above or below another is held a vertical gap `vertical_stretch` times larger
and is pushed sideways apart sooner, so stacked approaches separate before they descend.
drho/dp_i = S^2 (p_i - p_j) / |S (p_i - p_j)|, the unit vector between centres when S = I: that
is how we read the paper's (p - q_j)/rho_j, since with rho a clearance, dividing by rho would not
be the gradient (a finite-difference test checks that ours is).

d0_ij is the paper's d0, except with `goal_aware_influence` (the default): it shrinks to the
clearance the two goals will have when that is smaller, so neighbouring pad slots closer than
d0 do not push their drones off the slots (the field then is exactly zero at the formation),
and eta shrinks with it as (d0_ij / d0)^4, which makes the pair's field a scaled copy of the
paper's with the same stiffness at the zone's edge: without it a 1 mm drift into a 3 cm zone
would command over 2 m/s. Safety near such a pair is the braking cap's job (ApfPlanner).

Pairs: all i < j (filtered by distance) up to `DENSE_PAIR_LIMIT` agents (a plain loop up to
`SMALL_PAIR_LIMIT`, compiled above), else a cKDTree query
within the cut-off; farther pairs contribute exactly nothing: O(N) for a sparse swarm.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from swarmhive.config import PlannerSpec
from swarmhive.planning import failure_modes as fm

# Agents; up to here every pair is looked at (compiled: planning/compiled.py), above it a KD-tree
# finds the near ones: the measured cross-over (docs/benchmarks.md, "Compiled inner loops").
DENSE_PAIR_LIMIT = 700
SMALL_PAIR_LIMIT = 8  # agents; up to here a plain loop over the pairs beats numpy's call costs
# Above SMALL_PAIR_LIMIT the pairs' geometry and the field's repulsion are compiled loops
# (planning/compiled.py) with numpy's numbers; False: numpy's (the loops' reference in tests).
COMPILED_PAIRS = True
# Clearances below this (m) are treated as this: bodies already touching get the largest push
# the field can give instead of a division by zero.
RHO_FLOOR_M = 1e-3
# A drone below the planner's floor climbs back at least this fast: 2 1/s x its depth (the
# position loop's bandwidth), at most 0.5 m/s (the mission's gentle vertical speeds).
FLOOR_CLIMB_GAIN = 2.0
FLOOR_CLIMB_MPS = 0.5
# A drone this share of the leash (PlannerSpec.max_lead_m) or more off its modelled point, or
# told to fly this share of the speed cap (max_velocity_mps) or more, is saturated
# (ApfPlanner._excess_lags).
_SATURATED_SHARE = 0.9


@dataclass(frozen=True)
class PairGeometry:
    """Candidate pairs i < j (P,) and, for each, d rho/d p_i (P,3) and the clearance rho (P,)."""

    i: np.ndarray
    j: np.ndarray
    grad: np.ndarray
    clearance: np.ndarray


def candidate_pairs(points: np.ndarray, cutoff_m: float, scale: np.ndarray) -> tuple:
    """Index pairs (i, j), i < j, that may lie within `cutoff_m` in the stretched metric."""
    return PairSearch(points, scale).pairs(cutoff_m)


class PairSearch:
    """candidate_pairs over the same points at several cut-offs: a KD-tree (large swarms) is
    built once, and each cut-off's pairs are those candidate_pairs finds, in its order."""

    def __init__(self, points: np.ndarray, scale: np.ndarray):
        self.points, self.scale = points, scale
        self._tree: cKDTree | None = None
        # A few agents: every pair's squared distance, as _near_pairs_loop measures it, then
        # their geometry (pair_geometry's float path), each computed once for all cut-offs.
        self._all_pairs: list[tuple[int, int, float]] | None = None
        self._all_geometry: tuple[list, list] | None = None

    def pairs(self, cutoff_m: float) -> tuple:
        points, scale = self.points, self.scale
        n = len(points)
        if n <= SMALL_PAIR_LIMIT:
            return self._near_pairs_small(cutoff_m)
        if n <= DENSE_PAIR_LIMIT:
            return _near_pairs_dense(points, cutoff_m, scale)
        if self._tree is None:
            self._tree = cKDTree(points * scale)
        found = self._tree.query_pairs(cutoff_m, output_type="ndarray")
        if len(found) == 0:
            return np.zeros(0, np.intp), np.zeros(0, np.intp)
        i, j = found.astype(np.intp).T.copy()
        return i, j

    def _measure_all_pairs(self) -> list[tuple[int, int, float]]:
        if self._all_pairs is None:
            self._all_pairs = _pair_distances_sq(self.points, self.scale)
        return self._all_pairs

    def _near_pairs_small(self, cutoff_m: float) -> tuple:
        """_near_pairs_loop's pairs, from the squared distances measured once."""
        return _pair_arrays(self._measure_all_pairs(), self._near_rows(cutoff_m))

    def _near_rows(self, cutoff_m: float) -> list[int]:
        """Indices, into every pair, of those within cutoff_m (_near_pairs_loop's test)."""
        limit = cutoff_m * cutoff_m  # not **2: pow() is 1 ulp off x*x for some x
        return [p for p, (_, _, d2) in enumerate(self._measure_all_pairs()) if d2 <= limit]

    def small_geometry(self, radii: np.ndarray, cutoff_m: float) -> tuple | None:
        """((i, j), d rho/d p_i rows, clearances) of pairs(cutoff_m), the last two as lists:
        the numbers pair_geometry's float path gives, every pair measured once; None where
        that path is not taken (more agents, or a position not finite)."""
        if len(self.points) > SMALL_PAIR_LIMIT:
            return None
        every = self._measure_all_pairs()
        if self._all_geometry is None:
            if not np.isfinite(self.points).all():
                return None
            self._all_geometry = _pair_geometry_small(
                self.points.tolist(), radii.tolist(), self.scale.tolist(),
                _pair_arrays(every, range(len(every))))
        grads, clearances = self._all_geometry
        rows = self._near_rows(cutoff_m)
        return (_pair_arrays(every, rows), [grads[p] for p in rows],
                [clearances[p] for p in rows])

    def geometry(self, radii: np.ndarray, cutoff_m: float) -> PairGeometry:
        """pair_geometry of pairs(cutoff_m)."""
        small = self.small_geometry(radii, cutoff_m)
        if small is None:
            return pair_geometry(self.points, radii, self.pairs(cutoff_m), self.scale)
        pairs, grads, clearances = small
        return PairGeometry(pairs[0], pairs[1], np.array(grads, dtype=float).reshape(-1, 3),
                            np.array(clearances, dtype=float))


def _near_pairs_dense(points: np.ndarray, cutoff_m: float, scale: np.ndarray) -> tuple:
    """Every pair i < j within cutoff_m, in triu order, looked at one by one (compiled)."""
    from swarmhive.planning import compiled  # numba: imported by the planner for N > 8

    # Keep only pairs that can interact, so everything downstream is O(close pairs).
    return compiled.near_pairs(np.ascontiguousarray(points, dtype=float),
                               np.ascontiguousarray(scale, dtype=float), float(cutoff_m))


def _near_pairs_loop(points: np.ndarray, cutoff_m: float, scale: np.ndarray) -> tuple:
    """_near_pairs_dense in plain arithmetic, for the few agents where numpy's fixed cost per
    call is most of the work: the same products and sums in the same order, the same pairs."""
    limit = cutoff_m * cutoff_m  # as the squared distances are: a product, not pow()
    every = _pair_distances_sq(points, scale)
    return _pair_arrays(every, [p for p, (_, _, d2) in enumerate(every) if d2 <= limit])


def _pair_arrays(every: list[tuple[int, int, float]], rows) -> tuple:
    """(i, j) index arrays of the pairs every[rows]."""
    return (np.array([every[p][0] for p in rows], dtype=np.intp),
            np.array([every[p][1] for p in rows], dtype=np.intp))


def _pair_distances_sq(points: np.ndarray, scale: np.ndarray) -> list[tuple[int, int, float]]:
    """(i, j, squared stretched distance) of every pair i < j in triu order, the squares
    summed as _near_pairs_loop has always summed them, (x^2 + y^2) + z^2."""
    rows = np.asarray(points, dtype=float).tolist()
    sx, sy, sz = np.asarray(scale, dtype=float).tolist()
    every = []
    for a, (xa, ya, za) in enumerate(rows):
        for b in range(a + 1, len(rows)):
            xb, yb, zb = rows[b]
            dx, dy, dz = (xa - xb) * sx, (ya - yb) * sy, (za - zb) * sz
            every.append((a, b, dx * dx + dy * dy + dz * dz))
    return every


def pair_geometry(
    positions: np.ndarray, radii: np.ndarray, pairs: tuple, scale: np.ndarray
) -> PairGeometry:
    if len(positions) <= SMALL_PAIR_LIMIT and np.isfinite(positions).all():
        grads, clearances = _pair_geometry_small(positions.tolist(), radii.tolist(),
                                                 scale.tolist(), pairs)
        return PairGeometry(pairs[0], pairs[1], np.array(grads, dtype=float).reshape(-1, 3),
                            np.array(clearances, dtype=float))
    i, j = pairs
    # Unstretched, the products with the scale (x * 1.0 == x) are skipped: the same numbers.
    stretched = not bool((scale == 1.0).all())
    if COMPILED_PAIRS and len(positions) > SMALL_PAIR_LIMIT:
        from swarmhive.planning import compiled  # numba: imported by the planner for N > 8

        grad, clearance = compiled.pair_geometry(
            np.ascontiguousarray(positions, dtype=float), np.ascontiguousarray(radii, float),
            np.ascontiguousarray(i, np.intp), np.ascontiguousarray(j, np.intp),
            np.ascontiguousarray(scale, float), stretched)
        return PairGeometry(i, j, grad, clearance)
    # ndarray.take: the same rows as positions[i], at a fraction of fancy indexing's cost.
    offset = positions.take(i, axis=0) - positions.take(j, axis=0)
    scaled = offset * scale if stretched else offset
    distance = fm.row_norm(scaled)
    safe = np.maximum(distance, 1e-12)[:, None]
    direction = scaled * scale / safe if stretched else scaled / safe
    # Coincident centres have no direction: push i along +x, deterministic and symmetric.
    apart = distance > 1e-12
    grad = direction if apart.all() else np.where(apart[:, None], direction, [1.0, 0.0, 0.0])
    return PairGeometry(i, j, grad, distance - radii.take(i) - radii.take(j))


def pair_influence(
    anchors: np.ndarray, radii: np.ndarray, geometry: PairGeometry, spec: PlannerSpec
) -> np.ndarray:
    """(P,) radius of influence d0_ij (m) for each pair; see the module docstring."""
    d0 = np.full(len(geometry.i), spec.d0_m)
    if not spec.goal_aware_influence or len(d0) == 0:
        return d0
    i, j = geometry.i, geometry.j
    scale = fm.metric_scale(spec.vertical_stretch)
    goal_clearance = fm.row_norm((anchors[i] - anchors[j]) * scale) - radii[i] - radii[j]
    return np.clip(goal_clearance, 2.0 * RHO_FLOOR_M, spec.d0_m)


def _stiffness(d0: np.ndarray, spec: PlannerSpec) -> np.ndarray:
    """Per pair eta (P,): a shrunken zone keeps the paper's stiffness at its edge, eta scaled
    by (d0_ij / d0)^4, which makes the field a scaled copy of the paper's, so the planner's
    step stays as stable. Products, not a power: numpy's power runs SIMD code on some CPUs
    (AVX-512) and libm's elsewhere, 1 ulp apart, and the float and compiled paths must give
    the same numbers on every machine."""
    shrink = (d0 / spec.d0_m) * (d0 / spec.d0_m)
    return spec.eta * (shrink * shrink)


def _pair_terms(geometry: PairGeometry, d0: np.ndarray, eta: np.ndarray):
    """Per pair: the repulsive potential (P,) and its force magnitude along drho/dp (P,)."""
    rho = np.maximum(geometry.clearance, RHO_FLOOR_M)
    inside = rho <= d0
    excess = np.where(inside, 1.0 / rho - 1.0 / d0, 0.0)
    return 0.5 * eta * excess**2, eta * excess / rho**2


def _scatter3(i: np.ndarray, j: np.ndarray, per_pair: np.ndarray, n: int) -> np.ndarray:
    """(n,3): per_pair (P,3) added to agent i and subtracted from agent j."""
    return fm.scatter_rows(i, per_pair, n) - fm.scatter_rows(j, per_pair, n)


def _pair_geometry_small(rows: list, r: list, scale: list, pairs: tuple) -> tuple[list, list]:
    """pair_geometry in plain arithmetic (rows, radii r and the scale as lists): each pair's
    d rho/d p_i and clearance, the same operations in the same order, so the same numbers."""
    sx, sy, sz = scale
    stretched = not (sx == 1.0 and sy == 1.0 and sz == 1.0)
    grads, clearances = [], []
    for a, b in zip(pairs[0].tolist(), pairs[1].tolist(), strict=True):
        (ax, ay, az), (bx, by, bz) = rows[a], rows[b]
        dx, dy, dz = ax - bx, ay - by, az - bz
        if stretched:
            dx, dy, dz = dx * sx, dy * sy, dz * sz
        distance = math.sqrt((dx * dx + dz * dz) + dy * dy)
        if distance > 1e-12:
            safe = max(distance, 1e-12)
            if stretched:
                grads.append([dx * sx / safe, dy * sy / safe, dz * sz / safe])
            else:
                grads.append([dx / safe, dy / safe, dz / safe])
        else:
            grads.append([1.0, 0.0, 0.0])
        clearances.append(distance - r[a] - r[b])
    return grads, clearances


def _pair_field_small(positions, radii, spec, anchors, pairs, yield_weights, scale,
                      geometry_rows=None):
    """_field's pair terms for a few agents in plain arithmetic, where numpy's cost per call is
    most of the work: pair_geometry, pair_influence, _pair_terms and the scatters, the same
    operations in the same order (each sum from 0 in pair order, as bincount adds; squares as
    products, as numpy squares), so the same numbers. `geometry_rows`: the pairs' (grads,
    clearances) lists as _pair_geometry_small gives them, when already measured. Returns (the
    geometry of every pair, repulsion (N,3), repulsive potential (N,))."""
    n = len(positions)
    goal_rows = anchors.tolist()
    r = radii.tolist()
    sx, sy, sz = scale.tolist()
    pi, pj = pairs[0].tolist(), pairs[1].tolist()
    grads, clearances = (_pair_geometry_small(positions.tolist(), r, [sx, sy, sz], pairs)
                         if geometry_rows is None else geometry_rows)
    weights = None if yield_weights is None else np.asarray(yield_weights, float).tolist()
    on_i = [[0.0, 0.0, 0.0] for _ in range(n)]
    on_j = [[0.0, 0.0, 0.0] for _ in range(n)]
    potentials = []  # (i, j, potential) of the field's pairs
    for p, (a, b) in enumerate(zip(pi, pj, strict=True)):
        clearance = clearances[p]
        if clearance > spec.d0_m:  # the braking cap's wider pairs: not the field's
            continue
        d0 = spec.d0_m
        if spec.goal_aware_influence:  # pair_influence
            (ax, ay, az), (bx, by, bz) = goal_rows[a], goal_rows[b]
            gx, gy, gz = (ax - bx) * sx, (ay - by) * sy, (az - bz) * sz
            goal_clearance = math.sqrt((gx * gx + gz * gz) + gy * gy) - r[a] - r[b]
            d0 = min(max(goal_clearance, 2.0 * RHO_FLOOR_M), spec.d0_m)
        shrink = (d0 / spec.d0_m) * (d0 / spec.d0_m)
        eta = spec.eta * (shrink * shrink)  # _stiffness's products
        rho = max(clearance, RHO_FLOOR_M)  # _pair_terms
        excess = 1.0 / rho - 1.0 / d0 if rho <= d0 else 0.0
        potential = 0.5 * eta * (excess * excess)
        magnitude = eta * excess / (rho * rho)
        share_i = share_j = 1.0
        if weights is not None:  # yield_shares, every agent movable
            wi, wj = weights[a] * 1.0, weights[b] * 1.0
            total = wi + wj
            share_i, share_j = (wi / total, wj / total) if total > 0 else (0.5, 0.5)
        gx, gy, gz = grads[p]
        push_x, push_y, push_z = magnitude * gx, magnitude * gy, magnitude * gz
        row_i, row_j = on_i[a], on_j[b]
        if weights is None:
            row_i[0] += push_x
            row_i[1] += push_y
            row_i[2] += push_z
            row_j[0] += push_x
            row_j[1] += push_y
            row_j[2] += push_z
        else:
            row_i[0] += push_x * share_i
            row_i[1] += push_y * share_i
            row_i[2] += push_z * share_i
            row_j[0] += push_x * share_j
            row_j[1] += push_y * share_j
            row_j[2] += push_z * share_j
        potentials.append((a, b, potential))
    repulsion = np.array(on_i) - np.array(on_j)
    if weights is not None:
        repulsion = 2.0 * repulsion
    # As bincount over the i's then the j's adds: each agent's i-role terms, then its j-role's.
    u_rep = [0.0] * n
    for a, _, potential in potentials:
        u_rep[a] += potential
    for _, b, potential in potentials:
        u_rep[b] += potential
    geometry = PairGeometry(pairs[0], pairs[1], np.array(grads, dtype=float).reshape(-1, 3),
                            np.array(clearances, dtype=float))
    return geometry, repulsion, np.array(u_rep)


def _field(positions, goals, radii, spec, anchors, pairs=None, yield_weights=None,
           geometry_rows=None, with_potential=True):
    """(potential (N,), attraction (N,3), repulsion (N,3), the geometry of `pairs`).
    geometry_rows: the pairs' geometry as lists (PairSearch.small_geometry), when measured;
    with_potential False: the potential is not computed (None), the planner's step needs
    only the force."""
    positions = np.asarray(positions, dtype=float)
    goals = np.asarray(goals, dtype=float)
    radii = np.asarray(radii, dtype=float)
    scale = fm.metric_scale(spec.vertical_stretch)
    if pairs is None:
        pairs = candidate_pairs(positions, spec.d0_m + 2.0 * radii.max(initial=0.0), scale)
    attraction = -2.0 * spec.xi * (positions - goals)
    n = len(positions)
    if n <= SMALL_PAIR_LIMIT and (geometry_rows is not None or np.isfinite(positions).all()):
        geometry_all, repulsion, u_rep = _pair_field_small(
            positions, radii, spec, np.asarray(anchors, dtype=float), pairs, yield_weights, scale,
            geometry_rows)
        if not with_potential:
            return None, attraction, repulsion, geometry_all
        u_att = spec.xi * fm.row_dot(positions - goals, positions - goals)
        return u_att + u_rep, attraction, repulsion, geometry_all
    geometry = pair_geometry(positions, radii, pairs, scale)
    if COMPILED_PAIRS and not with_potential and np.isfinite(positions).all():
        return None, attraction, _repulsion_compiled(geometry, anchors, radii, spec, scale,
                                                     yield_weights, n), geometry
    if (geometry.clearance > spec.d0_m).any():  # the braking cap's wider pairs: not the field's
        near = geometry.clearance <= spec.d0_m
        geometry_all, geometry = geometry, PairGeometry(
            geometry.i[near], geometry.j[near], geometry.grad[near], geometry.clearance[near])
    else:
        geometry_all = geometry
    d0 = pair_influence(anchors, radii, geometry, spec)
    potential, magnitude = _pair_terms(geometry, d0, _stiffness(d0, spec))
    per_pair = magnitude[:, None] * geometry.grad
    if yield_weights is None:
        repulsion = _scatter3(geometry.i, geometry.j, per_pair, n)
    else:
        # A pair's push goes to its agents in proportion to their yield weights, doubled so
        # the pair separates as fast as under the paper's equal split.
        share_i, share_j = fm.yield_shares(geometry.i, geometry.j, np.ones(n, bool),
                                           yield_weights)
        repulsion = 2.0 * (fm.scatter_rows(geometry.i, per_pair * share_i[:, None], n)
                           - fm.scatter_rows(geometry.j, per_pair * share_j[:, None], n))
    if not with_potential:
        return None, attraction, repulsion, geometry_all
    u_rep = np.bincount(
        np.concatenate([geometry.i, geometry.j]), np.concatenate([potential, potential]), n
    )
    u_att = spec.xi * fm.row_dot(positions - goals, positions - goals)
    return u_att + u_rep, attraction, repulsion, geometry_all


def _repulsion_compiled(geometry: PairGeometry, anchors, radii, spec: PlannerSpec, scale,
                        yield_weights, n: int) -> np.ndarray:
    """_field's repulsion (N,3), compiled (planning/compiled.py): the numpy path's numbers."""
    from swarmhive.planning import compiled

    if yield_weights is None:
        share_i = share_j = np.zeros(len(geometry.i))
    else:
        share_i, share_j = fm.yield_shares(geometry.i, geometry.j, np.ones(n, bool),
                                           yield_weights)
    return compiled.pair_repulsion(
        n, np.ascontiguousarray(geometry.i, np.intp), np.ascontiguousarray(geometry.j, np.intp),
        geometry.grad, geometry.clearance, np.ascontiguousarray(anchors, dtype=float), radii,
        np.ascontiguousarray(scale, float), float(spec.d0_m), float(spec.eta),
        bool(spec.goal_aware_influence), RHO_FLOOR_M, share_i, share_j,
        yield_weights is not None)


def apf_potential(positions, goals, radii, spec: PlannerSpec) -> np.ndarray:
    """(N,) potential U_i of each agent (paper eqs. 3-5) at positions (N,3) with goals (N,3), m.

    radii (N,) m. Every other agent is an obstacle; with goal_aware_influence the goals set
    each pair's radius of influence (module docstring)."""
    return _field(positions, goals, radii, spec, np.asarray(goals, float))[0]


def apf_force(positions, goals, radii, spec: PlannerSpec) -> np.ndarray:
    """(N,3) force F_i = -dU_i/dp_i, the other agents held fixed (paper eq. 5)."""
    _, attraction, repulsion, _ = _field(positions, goals, radii, spec, np.asarray(goals, float))
    return attraction + repulsion


@dataclass(frozen=True)
class PlannerOutput:
    """Setpoints for one tick, world frame: position (N,3) m, velocity (N,3) m/s, acceleration
    (N,3) m/s^2; per-agent flags (N,) bool; goals (N,3): the goals actually steered to (an
    unreachable goal moved to its closest feasible point).

    overridden (N,): a safety override changed the agent's velocity after the acceleration
    limit this tick (the braking cap, or the floor's climb or stop), so its acceleration may
    exceed max_accel; every other agent's is within max_accel."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    oscillating: np.ndarray
    local_minimum: np.ndarray
    unreachable: np.ndarray
    goals: np.ndarray
    overridden: np.ndarray


def _fastest(vectors: np.ndarray) -> float:
    """The largest row norm of (N,3) vectors, 0 for none: fm.row_norm's, on floats for a few
    rows (numpy's when one is not finite: its max keeps a NaN, Python's max may not)."""
    if len(vectors) <= SMALL_PAIR_LIMIT:
        norms = [_norm3(x, y, z) for x, y, z in vectors.tolist()]
        if math.isfinite(sum(norms)):
            return max(norms, default=0.0)
    return float(fm.row_norm(vectors).max(initial=0.0))


def _clip_norm(vectors: np.ndarray, limit: float) -> np.ndarray:
    norm = fm.row_norm(vectors)[:, None]
    return vectors * np.minimum(1.0, limit / np.maximum(norm, 1e-12))


class ApfPlanner:
    """The paper's planner: the field integrated into the motion of a modelled point per agent.

    Every tick: force F from the measured positions; velocity setpoint v = goal velocity (feed-
    forward) + velocity_gain * F, saturated at max_velocity, its change limited to max_accel
    * dt; then every pair's closing speed capped so both can brake before the safety clearance
    (the one step allowed past max_accel, with the floor's below: PlannerOutput.overridden
    says where they acted). The acceleration setpoint is the applied change of v over dt. The
    position setpoint is the modelled point, integrated from v and held within max_lead of the
    measured drone, so it never runs away from a drone that cannot follow.

    Inactive agents (landed, or not planned) stay obstacles but get no setpoint change: their
    position setpoint is held, velocity and acceleration are zero; on becoming active again they
    restart from their measured position at rest. Failure modes, per agent: unreachable goals
    are moved to the closest feasible point; force reversals beyond oscillation_flips per
    window cut the gain by oscillation_damping; a stall away from the goal for local_min_time_s
    adds a tangential push (failure_modes.escape_direction) for escape_hold_s, to the left
    first and to the other side each time the agent stalls again before reaching its goal.
    """

    def __init__(self, spec: PlannerSpec, radii: np.ndarray,
                 yield_weights: np.ndarray | None = None, lag_margin: float = 0.0,
                 lag_deadband_m: float = 0.0, lag_yield_floor: float = 1.0,
                 lag_steady_s: float = 0.0):
        self.spec = spec
        for name, value in (("lag_margin", lag_margin), ("lag_deadband_m", lag_deadband_m),
                            ("lag_steady_s", lag_steady_s)):
            if not (value >= 0 and math.isfinite(value)):
                raise ValueError(f"{name} must be a finite number >= 0, got {value}")
        if not 0.0 <= lag_yield_floor <= 1.0:
            raise ValueError(f"lag_yield_floor must be in [0, 1], got {lag_yield_floor}")
        if lag_yield_floor < 1.0 and not lag_deadband_m > 0:
            raise ValueError("lag_yield_floor below 1 needs lag_deadband_m > 0: the share a "
                             "drone keeps falls over one deadband of excess lag")
        self.lag_margin, self.lag_deadband_m = float(lag_margin), float(lag_deadband_m)
        self.lag_yield_floor = float(lag_yield_floor)
        self.lag_steady_s = float(lag_steady_s)
        self.radii = np.asarray(radii, dtype=float)
        if self.radii.ndim != 1 or (self.radii <= 0).any():
            raise ValueError(f"radii must be a 1-D array of positive metres, got {self.radii}")
        self.yield_weights = None
        if yield_weights is not None:
            self.yield_weights = np.asarray(yield_weights, dtype=float)
            if self.yield_weights.shape != self.radii.shape or (self.yield_weights < 0).any():
                raise ValueError("yield_weights must be (N,) non-negative, one per agent, got "
                                 f"{self.yield_weights}")
        if self.yield_weights is None and self.lag_yield_floor < 1.0:
            self.yield_weights = np.ones(len(self.radii))  # the equal split, shifted by lag
        # Fixed by the spec and the radii: computed once, not every tick.
        self._scale = fm.metric_scale(spec.vertical_stretch)
        self._widest_pair_m = 2.0 * self.radii.max()  # the two largest bodies' radii, bounded
        self._field_cutoff = max(spec.d0_m, spec.safety_clearance_m) + self._widest_pair_m
        self._brake = spec.braking_accel_fraction * spec.max_accel_mps2
        self.reset()
        warm_up(spec, self.radii, self.yield_weights)

    def reset(self) -> None:
        n = len(self.radii)
        self._model: np.ndarray | None = None
        self._velocity = np.zeros((n, 3))
        self._previous_force = np.zeros((n, 3))
        self._reversals = np.zeros(n)
        self._oscillating = np.zeros(n, dtype=bool)
        self._stalled_s = np.zeros(n)
        self._escape_left_s = np.zeros(n)
        self._escape_side = np.ones(n)  # +1: push to the left of the attraction, -1: right
        self._escaped_before = np.zeros(n, dtype=bool)
        self._was_active = np.zeros(n, dtype=bool)
        self._steady_lag = np.zeros((n, 2))  # each drone's slow average offset (lag_steady_s)

    def step(
        self,
        positions: np.ndarray,
        goals: np.ndarray,
        dt: float,
        goal_velocities: np.ndarray | None = None,
        active: np.ndarray | None = None,
        floor_z: np.ndarray | float | None = None,
        measured_velocities: np.ndarray | None = None,
        lag_opens_pairs: bool = True,
        measured_accelerations: np.ndarray | None = None,
    ) -> PlannerOutput:
        """One tick. positions, goals, goal_velocities (N,3) world frame; dt s; active (N,).

        floor_z (N,) or scalar, m: no setpoint is moved below it, and an agent below it climbs
        back (at least FLOOR_CLIMB_GAIN x its depth, up to FLOOR_CLIMB_MPS). The field knows
        only the other agents: a drone pushed down by one above it would otherwise be pressed
        into the robot's pad, or fly low into its edge.

        measured_velocities (N,3) m/s, the drones' own (from motion capture): when given, the
        braking cap counts what a pair already closes at. A drone's velocity lags the velocity
        it aims at by its response time, so a pair closing at c keeps closing for about
        response_time_s whatever is commanded: that distance comes off the pair's gap.

        measured_accelerations (N,3) m/s^2, with measured_velocities: what each drone's tilted
        thrust accelerates it at now (from motion capture's attitude). A drone keeps the
        acceleration it has while its attitude turns, as it keeps its velocity, so a pair
        whose closing accelerates at a closes c tau + a tau^2 / 2 over the response time:
        that distance comes off the gap instead. A follower tilted toward a braking leader
        went on closing from 0.35 to 1 m/s after both were told to part.

        lag_opens_pairs False: the lag margin may hold a pair's closing at zero but never asks
        it to open (only the safety clearance itself does). At the pad each drone's goal is its
        slot, which the pad's layout already spaces; a pair opened there for a lag pushes a
        follower past its slot, to be cut beyond the pad's edge."""
        spec, radii = self.spec, self.radii
        n = len(radii)
        positions = _owned(positions, float, (n, 3))
        goals = _owned(goals, float, (n, 3))
        if not dt > 0:
            raise ValueError(f"dt must be positive, got {dt}")
        feed_forward = (
            np.zeros((n, 3)) if goal_velocities is None
            else _owned(goal_velocities, float, (n, 3))
        )
        active = np.ones(n, bool) if active is None else _owned(active, bool, (n,))
        if self._model is None:
            self._model = positions.copy()
        woken = active & ~self._was_active
        if woken.any():
            self._model[woken] = positions[woken]
            self._velocity[woken] = 0.0
        self._was_active = active.copy()

        scale, cutoff, brake = self._scale, self._field_cutoff, self._brake
        lags = self._excess_lags(positions, active, dt)
        weights = self._lag_yield_weights(lags)
        anchors = np.where(active[:, None], goals, positions)
        # Goals conflict only within the safety clearance of another body.
        anchor_pairs = candidate_pairs(anchors, spec.safety_clearance_m + self._widest_pair_m,
                                       scale)
        anchors, unreachable = fm.resolve_unreachable(
            anchors, radii, active, spec.safety_clearance_m, scale, anchor_pairs
        )
        search = PairSearch(positions, scale)  # the field's pairs, then the cap's wider ones
        small_pairs = search.small_geometry(radii, cutoff)
        pairs = search.pairs(cutoff) if small_pairs is None else small_pairs[0]
        _, attraction, repulsion, geometry = _field(
            positions, anchors, radii, spec, anchors, pairs, weights,
            None if small_pairs is None else small_pairs[1:], with_potential=False)
        floor = (None if floor_z is None else np.full(n, floor_z) if isinstance(floor_z, float)
                 else _owned(np.broadcast_to(np.asarray(floor_z, float), (n,)), float, (n,)))
        measured = (None if measured_velocities is None
                    else _owned(measured_velocities, float, (n, 3)))
        accelerations = (None if measured is None or measured_accelerations is None
                         else _owned(measured_accelerations, float, (n, 3)))
        small = _SmallSwarm.of(n, positions, anchors, feed_forward, measured, floor,
                               attraction, repulsion, self)
        compiled_swarm = (small is None and COMPILED_PAIRS and n > SMALL_PAIR_LIMIT
                          and _all_finite(positions, anchors, feed_forward, attraction, repulsion,
                                          self._model, self._velocity, self._previous_force,
                                          measured, floor))
        if small is not None:
            velocity, pull, climbed, local_minimum = small.steer(self, active, dt)
        elif compiled_swarm:
            velocity, pull, climbed, local_minimum = self._steer_compiled(
                positions, anchors, feed_forward, active, dt, floor, measured, attraction,
                repulsion)
        else:
            velocity, pull, climbed, local_minimum = self._steer(
                positions, anchors, feed_forward, active, dt, floor, measured,
                attraction, repulsion)
        response = spec.response_time_s
        uncapped = velocity + pull
        margin_lags = None if self.lag_margin == 0.0 else lags
        geometry = self._cap_pairs(search, uncapped, measured, geometry, cutoff, brake,
                                   margin_lags, accelerations)
        gap = geometry.clearance - spec.safety_clearance_m
        if margin_lags is not None:
            lagged = gap - self.lag_margin * (margin_lags.take(geometry.i)
                                              + margin_lags.take(geometry.j))
            gap = lagged if lag_opens_pairs else np.maximum(lagged, np.minimum(gap, 0.0))
        if measured is not None:
            closing = -fm.row_dot(geometry.grad,
                                 measured.take(geometry.i, axis=0)
                                 - measured.take(geometry.j, axis=0))
            if accelerations is None:
                gap = gap - response * np.maximum(closing, 0.0)
            else:
                speeding = -fm.row_dot(geometry.grad,
                                      accelerations.take(geometry.i, axis=0)
                                      - accelerations.take(geometry.j, axis=0))
                # A closing that slows is counted at its speed, one that speeds up with it.
                gap = gap - np.maximum(response * closing + 0.5 * response * response
                                       * np.maximum(speeding, 0.0), 0.0)
        aimed = fm.cap_closing_speed(
            uncapped, active, (geometry.i, geometry.j), geometry.grad, gap,
            brake, dt, max_speed=np.inf, response_time_s=response,
            yield_weights=weights,
        )
        if small is not None:
            velocity, acceleration, overridden = small.settle(self, aimed, uncapped, pull,
                                                              climbed, active, dt)
        elif compiled_swarm and np.isfinite(aimed).all():
            velocity, acceleration, overridden = self._settle_compiled(
                positions, aimed, uncapped, pull, climbed, active, dt, floor)
        else:
            velocity, acceleration, overridden = self._settle(
                positions, aimed, uncapped, pull, climbed, active, dt, floor)
        return PlannerOutput(
            position=self._model.copy(), velocity=velocity.copy(), acceleration=acceleration,
            oscillating=self._oscillating.copy(), local_minimum=local_minimum,
            unreachable=unreachable & active, goals=anchors, overridden=overridden,
        )

    def _steer(self, positions, anchors, feed_forward, active, dt, floor, measured,
               attraction, repulsion):
        """The tick's velocities before the braking cap: the field's force (with the escape's
        push and the oscillation's damping) through the speed and acceleration limits and the
        floor's climb; inactive agents at rest or as measured. Returns (velocity (N,3), the
        pull of the modelled points (N,3), climbed (N,), local_minimum (N,))."""
        spec, n = self.spec, len(self.radii)
        force = attraction + repulsion
        local_minimum = self._update_escape(positions, anchors, feed_forward, active, dt)
        # No agent escaping adds only zeros, and attraction + repulsion is never -0.0 (the
        # repulsion's sums start at +0.0): skipping them leaves the force bit for bit.
        if spec.escape_gain > 0 and local_minimum.any():
            push = spec.escape_gain * fm.row_norm(attraction)[:, None]
            side = (local_minimum * self._escape_side)[:, None]
            force += side * push * fm.escape_direction(attraction)
        gain = spec.velocity_gain * np.where(self._update_oscillation(force, active, dt),
                                             spec.oscillation_damping, 1.0)

        desired = _clip_norm(feed_forward + gain[:, None] * force, spec.max_velocity_mps)
        velocity = self._velocity + _clip_norm(desired - self._velocity, spec.max_accel_mps2 * dt)
        climbed = np.zeros(n, dtype=bool)
        if floor is not None:
            # Below the floor (pushed there by a drone above): climb back, at least at
            # FLOOR_CLIMB_GAIN x the depth, before the cap sees the velocities.
            climb = np.minimum(FLOOR_CLIMB_GAIN * (floor - positions[:, 2]), FLOOR_CLIMB_MPS)
            climbed = active & (climb > 0) & (climb > velocity[:, 2])
            velocity[:, 2] = np.where(climbed, climb, velocity[:, 2])
        # The cap must see inactive agents as they move: standing still, or measured (a drone
        # landed on the moving pad rides it). Their setpoints do not change (zeroed below).
        velocity[~active] = 0.0
        if measured is not None:
            velocity[~active] = measured[~active]
        # The drones chase their modelled points (the position setpoints), which lead them by
        # up to max_lead: onboard, the velocity each drone aims at is v + kp_pos (point - p).
        # The cap must limit that velocity, not v alone, or a pair whose points lead them
        # together closes faster than the cap allowed; its correction is then taken off v.
        pull = np.where(active[:, None],
                        spec.tracking_gain_per_s * (self._model + velocity * dt - positions), 0.0)
        return velocity, pull, climbed, local_minimum

    def _steer_compiled(self, positions, anchors, feed_forward, active, dt, floor, measured,
                        attraction, repulsion):
        """_steer compiled (planning/compiled.py), on finite inputs: its numbers."""
        from swarmhive.planning import compiled

        spec = self.spec
        state = [np.array(a, dtype=float) for a in (self._stalled_s, self._escape_left_s,
                                                     self._escape_side)]
        flags = [np.array(a, dtype=bool) for a in (self._escaped_before, self._oscillating)]
        reversals, previous = np.array(self._reversals, dtype=float), self._previous_force.copy()
        settings = tuple(float(x) for x in (  # one tuple type: floats, whatever the spec
                    spec.local_min_speed_mps, spec.local_min_goal_distance_m,
                    spec.local_min_time_s, spec.escape_hold_s, spec.escape_gain,
                    spec.local_min_speed_mps / spec.velocity_gain,
                    float(np.exp(-dt / spec.oscillation_window_s)), spec.oscillation_flips,
                    spec.oscillation_damping, spec.velocity_gain, spec.max_velocity_mps,
                    spec.max_accel_mps2 * dt, FLOOR_CLIMB_GAIN, FLOOR_CLIMB_MPS,
                    spec.tracking_gain_per_s))
        none = np.zeros((0, 3))
        out = compiled.steer(
            positions, self._velocity, feed_forward, attraction, repulsion,
            np.ascontiguousarray(anchors, dtype=float), self._model, previous,
            none if measured is None else np.ascontiguousarray(measured),
            measured is not None, np.zeros(0) if floor is None else np.ascontiguousarray(floor),
            floor is not None, np.ascontiguousarray(active, dtype=bool), state[0], state[1],
            state[2], flags[0], reversals, flags[1], float(dt), settings)
        self._stalled_s, self._escape_left_s, self._escape_side = state
        self._escaped_before, self._oscillating = flags
        self._reversals, self._previous_force = reversals, previous
        return out

    def _settle_compiled(self, positions, aimed, uncapped, pull, climbed, active, dt, floor):
        """_settle compiled (planning/compiled.py), on finite inputs: its numbers."""
        from swarmhive.planning import compiled

        assert self._model is not None  # set by step before
        spec = self.spec
        velocity, acceleration, self._model, overridden = compiled.settle(
            positions, self._velocity, self._model, aimed, uncapped, pull, climbed,
            np.ascontiguousarray(active, dtype=bool),
            np.zeros(0) if floor is None else np.ascontiguousarray(floor, dtype=float),
            floor is not None, float(dt), spec.max_velocity_mps, spec.max_lead_m)
        self._velocity = velocity
        return velocity, acceleration, overridden

    def _settle(self, positions, aimed, uncapped, pull, climbed, active, dt, floor):
        """After the braking cap: the setpoints' velocity (N,3), acceleration (N,3) and the
        overridden flags (N,); the planner's velocity and modelled points advanced."""
        spec = self.spec
        assert self._model is not None  # set by step before
        # The cap returns the rows it leaves alone bit for bit.
        overridden = active & (climbed | (aimed != uncapped).any(axis=1))
        velocity = _clip_norm(aimed - pull, spec.max_velocity_mps)
        velocity[~active] = 0.0
        if floor is not None:  # and the cap's corrections may not sink anyone below it
            sinking = (self._model[:, 2] + velocity[:, 2] * dt < floor) & (velocity[:, 2] < 0)
            velocity[sinking, 2] = 0.0
            overridden |= active & sinking
        acceleration = np.where(active[:, None], (velocity - self._velocity) / dt, 0.0)
        self._velocity = velocity

        model = self._model + velocity * dt
        model = positions + _clip_norm(model - positions, spec.max_lead_m)
        self._model = np.where(active[:, None], model, self._model)
        return velocity, acceleration, overridden

    def _excess_lags(self, positions, active, dt: float) -> np.ndarray | None:
        """(N,) how far (m) each active drone trails its position setpoint (the modelled point
        it chases) horizontally beyond lag_deadband_m, or None where the planner counts no lag.

        The modelled point is held within max_lead_m of its drone: a drone that follows its
        setpoints trails them by a few centimetres at speed, one that cannot (saturated in a
        gust) by the whole leash, and where it goes next is not the velocity it is told. The
        braking cap takes lag_margin times the excess of both drones off each pair's gap, and
        the field and the cap shift each pair's yield toward the drone that can still follow
        (_lag_yield_weights).

        With lag_steady_s, the offset counted is the one beyond the drone's average offset over
        that time constant (an exponential average, updated after it is read). In steady wind
        the onboard loops hold a drone 8-13 cm behind its setpoint for tens of seconds (their
        integral's time constant, ki_vel / kp_vel, is 27 s) while it still answers every
        command; a gust that saturates it moves its offset within a second or two, faster than
        the average follows. A drone held within a tenth of the whole leash (max_lead_m), or
        told within a tenth of the speed cap, counts its whole offset: the leash holds the
        modelled point only where the drone does not keep up, and at the cap no faster setpoint
        can close its offset, so it is saturated whatever its average (a gust on top of a
        steady offset closed a pair to 5.3 cm, the offset beyond the average 10 cm of 15; two
        drones at the 2 m/s cap 9-10 cm behind their setpoints in 3.8 m/s of wind touched)."""
        if (self.lag_margin == 0.0 and self.lag_yield_floor == 1.0) or self._model is None:
            return None
        offset = self._model[:, :2] - positions[:, :2]
        lag = np.sqrt(offset[:, 0] * offset[:, 0] + offset[:, 1] * offset[:, 1])
        if self.lag_steady_s > 0.0:
            steady = self._steady_lag
            counted = offset - steady
            share = -math.expm1(-dt / self.lag_steady_s)
            self._steady_lag = np.where(active[:, None], steady + share * counted, 0.0)
            beyond = np.sqrt(counted[:, 0] * counted[:, 0] + counted[:, 1] * counted[:, 1])
            # A drone at the leash or at the speed cap is saturated whatever its average: the
            # whole offset. (The velocity it was told last tick: this tick's is not yet made.)
            told = self._velocity
            speed = np.sqrt(told[:, 0] * told[:, 0] + told[:, 1] * told[:, 1]
                            + told[:, 2] * told[:, 2])
            saturated = ((lag >= _SATURATED_SHARE * self.spec.max_lead_m)
                         | (speed >= _SATURATED_SHARE * self.spec.max_velocity_mps))
            lag = np.where(saturated, lag, beyond)
        return np.where(active, np.maximum(lag - self.lag_deadband_m, 0.0), 0.0)

    def _lag_yield_weights(self, lags: np.ndarray | None) -> np.ndarray | None:
        """This tick's yield weights: each drone's own, times max(lag_yield_floor,
        1 - excess lag / lag_deadband_m). A drone at its thrust's limit cannot fly the
        avoidance it is given; its partner with headroom takes the larger share. Without it a
        saturated follower was told to give way to the leader (its right of way) and did not:
        contact. Drones within the deadband keep their weights, bit for bit."""
        if lags is None or self.lag_yield_floor == 1.0 or self.yield_weights is None:
            return self.yield_weights
        if not lags.any():
            return self.yield_weights
        share = np.maximum(self.lag_yield_floor, 1.0 - lags / self.lag_deadband_m)
        return self.yield_weights * share

    def _cap_pairs(self, search: PairSearch, aimed, measured, field_geometry: PairGeometry,
                   field_cutoff: float, brake: float,
                   lags: np.ndarray | None = None,
                   accelerations: np.ndarray | None = None) -> PairGeometry:
        """Every pair the braking cap must see this tick. A pair closes at most at twice the
        fastest aimed speed v; beyond a gap of 2 v tau + v^2 / a_brake (the cap's limit there
        is 2 v), and the measured closing's 2 v_measured tau (and a_measured tau^2, at twice
        the largest measured acceleration) on top, no pair can exceed its limit. The cut-off
        follows this tick's speeds, not the planner's maximum: a settled swarm pays for its
        neighbours, not for 1.5 m of worst case."""
        spec = self.spec
        v, v_measured = _fastest(aimed), 0.0 if measured is None else _fastest(
            np.asarray(measured, float).reshape(-1, 3))
        tau = spec.response_time_s
        cutoff = (spec.safety_clearance_m + self._widest_pair_m + 2.0 * v * tau + v * v / brake
                  + 2.0 * v_measured * tau)
        if accelerations is not None:
            cutoff += _fastest(accelerations) * tau * tau
        if lags is not None:  # the lag margin takes up to twice the largest excess off a gap
            cutoff += 2.0 * self.lag_margin * float(lags.max(initial=0.0))
        if cutoff <= field_cutoff:
            return field_geometry
        return search.geometry(self.radii, cutoff)

    def _update_escape(self, positions, goals, feed_forward, active, dt) -> np.ndarray:
        """Local minimum: the last setpoint barely moved the agent relative to its goal's own
        motion for local_min_time_s while it is away from the goal. Returns escaping (N,)."""
        spec = self.spec
        slow = fm.row_norm(self._velocity - feed_forward) < spec.local_min_speed_mps
        away = fm.row_norm(positions - goals) > spec.local_min_goal_distance_m
        stalled = active & slow & away & (self._escape_left_s <= 0)
        self._stalled_s = np.where(stalled, self._stalled_s + dt, 0.0)
        trigger = self._stalled_s >= spec.local_min_time_s
        self._escape_left_s = np.where(
            trigger, spec.escape_hold_s, np.maximum(self._escape_left_s - dt, 0.0)
        )
        self._stalled_s[trigger] = 0.0
        # An escape that did not free the agent (stalled again before reaching its goal) turns
        # the other way next time: a pushed-left agent whose left is blocked tries its right.
        self._escape_side = np.where(~away, 1.0, np.where(trigger & self._escaped_before,
                                                          -self._escape_side, self._escape_side))
        self._escaped_before = (self._escaped_before | trigger) & away
        return active & (self._escape_left_s > 0)

    def _update_oscillation(self, force, active, dt) -> np.ndarray:
        """Oscillating (N,): decayed count of force reversals, on at oscillation_flips, off
        below half of it (hysteresis). Forces too weak to move the agent are not counted."""
        spec = self.spec
        strong = spec.local_min_speed_mps / spec.velocity_gain
        significant = fm.row_norm(force) > strong
        decay = np.exp(-dt / spec.oscillation_window_s)
        counted = fm.count_reversals(self._reversals, force, self._previous_force, decay)
        self._reversals = np.where(active & significant, counted, self._reversals * decay)
        self._previous_force = np.where(significant[:, None], force, self._previous_force)
        threshold = np.where(self._oscillating, 0.5 * spec.oscillation_flips,
                             spec.oscillation_flips)
        self._oscillating = active & (self._reversals >= threshold)
        return self._oscillating


def _owned(values, dtype, shape: tuple) -> np.ndarray:
    """values as a C-contiguous, writable array of `shape`: the one array type the compiled
    loops are compiled for (numba compiles anew, mid-flight, for another layout or a read-only
    array; warm_up compiled them at construction). A copy only when values are not already."""
    array = np.asarray(values, dtype=dtype).reshape(shape)
    if array.flags.c_contiguous and array.flags.writeable:
        return array
    return np.array(array, dtype=dtype, order="C")


def warm_up(spec: PlannerSpec, radii: np.ndarray, yield_weights: np.ndarray | None) -> None:
    """Compile (or load from numba's cache) every loop a swarm of len(radii) flies through, by
    a few ticks of a throwaway planner over a packed swarm: the field, the braking cap's passes
    and the steer and settle, with and without measured velocities and a floor. A first
    compilation takes 10-20 s and a load from the cache 0.2 s, which a ground station must not
    spend in its first tick in flight. Once per process and swarm size class."""
    n = len(radii)
    if not COMPILED_PAIRS or n <= SMALL_PAIR_LIMIT or (n > DENSE_PAIR_LIMIT) in _WARMED:
        return
    _WARMED.add(n > DENSE_PAIR_LIMIT)
    rng = np.random.default_rng(0)
    side = 0.3 * np.cbrt(n)  # every drone within a few tenths of a metre of its neighbours
    positions = rng.uniform(0.0, side, (n, 3)) + [0.0, 0.0, 1.0]
    goals = positions[::-1].copy()
    # Measured at 1 m/s, half one way, half the other: the braking cap sees every pair (its
    # compiled passes run only above SMALL_CAP_PAIRS pairs), and some close.
    closing = np.zeros((n, 3))
    closing[:, 0] = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    planner = ApfPlanner(spec, radii, yield_weights)
    for tick in range(3):
        measured = closing if tick else None
        out = planner.step(positions, goals, 0.02, floor_z=None if tick == 1 else 0.2,
                           measured_velocities=measured)
        positions = positions + out.velocity * 0.02


# Which swarm size classes warm_up has run in this process: the dense pair search (False) or
# the KD-tree's (True).
_WARMED: set[bool] = set()


def _all_finite(*arrays) -> bool:
    """Every value of the arrays given (None: none) finite."""
    return all(a is None or bool(np.isfinite(a).all()) for a in arrays)


def _row_norm(x: list[float]) -> float:
    """fm.row_norm of one row: the same sum order, (x0^2 + x2^2) + x1^2."""
    return math.sqrt((x[0] * x[0] + x[2] * x[2]) + x[1] * x[1])


def _norm3(x: float, y: float, z: float) -> float:
    """_row_norm of the row (x, y, z), without building it."""
    return math.sqrt((x * x + z * z) + y * y)


def _clip_row(x: list[float], limit: float) -> list[float]:
    """_clip_norm of one row, the same operations."""
    factor = min(1.0, limit / max(_row_norm(x), 1e-12))
    return [x[0] * factor, x[1] * factor, x[2] * factor]


def _clip3(x: float, y: float, z: float, limit: float) -> tuple[float, float, float]:
    """_clip_row of the row (x, y, z), the same operations."""
    factor = min(1.0, limit / max(_norm3(x, y, z), 1e-12))
    return x * factor, y * factor, z * factor


class _SmallSwarm:
    """ApfPlanner.step's per-agent arithmetic (`_steer` before the braking cap, `_settle`
    after it) on plain floats, for up to SMALL_PAIR_LIMIT agents, where numpy's fixed cost per
    call is most of the work: the same operations on the same numbers in the same order (rows'
    norms as fm.row_norm sums them, numpy's minimum and maximum as min and max with the same
    argument order), so the same setpoints and the same planner state. Rows are unpacked into
    their three components: a list built per vector costs more than the arithmetic on it.
    tests/planning/test_small_swarm_pairs.py compares every tick with the numpy path's."""

    def __init__(self, rows: dict[str, list], floor: list[float] | None):
        self.rows, self.floor = rows, floor

    @staticmethod
    def of(n, positions, anchors, feed_forward, measured, floor, attraction, repulsion,
           planner: ApfPlanner) -> _SmallSwarm | None:
        """The float path for this tick, or None: too many agents, or a value not finite
        (numpy's rules for those are not min's and max's)."""
        if n > SMALL_PAIR_LIMIT:
            return None
        arrays = {"p": positions, "anchor": anchors, "ff": feed_forward, "att": attraction,
                  "rep": repulsion, "model": planner._model, "v": planner._velocity,
                  "prev": planner._previous_force}
        if measured is not None:
            arrays["measured"] = measured
        rows = {name: a.tolist() for name, a in arrays.items()}
        floor_rows = None if floor is None else np.asarray(floor, dtype=float).tolist()
        # Every value finite: their sum is (a NaN or an infinity makes it so; finite values
        # that overflow it only send the tick to the numpy path, which gives the same numbers).
        chain = itertools.chain.from_iterable
        if not math.isfinite(sum(chain(chain(rows.values()))) + sum(floor_rows or ())):
            return None
        return _SmallSwarm(rows, floor_rows)

    def steer(self, planner: ApfPlanner, active: np.ndarray, dt: float):
        """ApfPlanner._steer, drone by drone."""
        spec, rows = planner.spec, self.rows
        act = active.tolist()
        stalled_s, left_s = planner._stalled_s.tolist(), planner._escape_left_s.tolist()
        sides, before = planner._escape_side.tolist(), planner._escaped_before.tolist()
        reversals, previous = planner._reversals.tolist(), rows["prev"]
        oscillating = planner._oscillating.tolist()
        strong = spec.local_min_speed_mps / spec.velocity_gain
        decay = float(np.exp(-dt / spec.oscillation_window_s))
        accel_step = spec.max_accel_mps2 * dt
        min_speed, min_distance = spec.local_min_speed_mps, spec.local_min_goal_distance_m
        escape_gain, max_speed = spec.escape_gain, spec.max_velocity_mps
        flips, tracking = spec.oscillation_flips, spec.tracking_gain_per_s
        measured = rows.get("measured")
        velocities, pulls, climbed, local_minimum = [], [], [], []
        for i, ((px, py, pz), (vx, vy, vz), (fx, fy, fz)) in enumerate(
                zip(rows["p"], rows["v"], rows["ff"], strict=True)):
            (ax, ay, az), (rx, ry, rz) = rows["att"][i], rows["rep"][i]
            force_x, force_y, force_z = ax + rx, ay + ry, az + rz
            # _update_escape
            gx, gy, gz = rows["anchor"][i]
            slow = _norm3(vx - fx, vy - fy, vz - fz) < min_speed
            away = _norm3(px - gx, py - gy, pz - gz) > min_distance
            stalled = act[i] and slow and away and left_s[i] <= 0
            stalled_s[i] = stalled_s[i] + dt if stalled else 0.0
            trigger = stalled_s[i] >= spec.local_min_time_s
            left_s[i] = spec.escape_hold_s if trigger else max(left_s[i] - dt, 0.0)
            if trigger:
                stalled_s[i] = 0.0
            sides[i] = 1.0 if not away else (-sides[i] if trigger and before[i] else sides[i])
            before[i] = (before[i] or trigger) and away
            escaping = act[i] and left_s[i] > 0
            local_minimum.append(escaping)
            if escape_gain > 0 and escaping:  # not escaping adds zeros (see _steer)
                ex, ey, ez = fm.escape_push_floats(ax, ay, az, 1.0 * sides[i], escape_gain)
                force_x, force_y, force_z = force_x + ex, force_y + ey, force_z + ez
            # _update_oscillation
            significant = _norm3(force_x, force_y, force_z) > strong
            qx, qy, qz = previous[i]
            dot = (force_x * qx + force_z * qz) + force_y * qy
            counted = reversals[i] * decay + (1.0 if dot < 0.0 else 0.0)
            reversals[i] = counted if act[i] and significant else reversals[i] * decay
            if significant:
                previous[i] = [force_x, force_y, force_z]
            threshold = 0.5 * flips if oscillating[i] else flips
            oscillating[i] = act[i] and reversals[i] >= threshold
            gain = spec.velocity_gain * (spec.oscillation_damping if oscillating[i] else 1.0)
            dx, dy, dz = _clip3(fx + gain * force_x, fy + gain * force_y, fz + gain * force_z,
                                max_speed)
            cx, cy, cz = _clip3(dx - vx, dy - vy, dz - vz, accel_step)
            velocity = [vx + cx, vy + cy, vz + cz]
            rose = False
            if self.floor is not None:
                climb = min(FLOOR_CLIMB_GAIN * (self.floor[i] - pz), FLOOR_CLIMB_MPS)
                rose = act[i] and climb > 0 and climb > velocity[2]
                if rose:
                    velocity[2] = climb
            climbed.append(rose)
            if act[i]:
                mx, my, mz = rows["model"][i]
                wx, wy, wz = velocity
                pulls.append([tracking * ((mx + wx * dt) - px), tracking * ((my + wy * dt) - py),
                              tracking * ((mz + wz * dt) - pz)])
            else:
                velocity = list(measured[i]) if measured is not None else [0.0, 0.0, 0.0]
                pulls.append([0.0, 0.0, 0.0])
            velocities.append(velocity)
        planner._stalled_s, planner._escape_left_s = np.array(stalled_s), np.array(left_s)
        planner._escape_side = np.array(sides)
        planner._escaped_before = np.array(before, dtype=bool)
        planner._reversals = np.array(reversals)
        planner._previous_force = np.array(previous, dtype=float).reshape(-1, 3)
        planner._oscillating = np.array(oscillating, dtype=bool)
        return (np.array(velocities, dtype=float).reshape(-1, 3),
                np.array(pulls, dtype=float).reshape(-1, 3),
                np.array(climbed, dtype=bool), np.array(local_minimum, dtype=bool))

    def settle(self, planner: ApfPlanner, aimed, uncapped, pull, climbed, active, dt):
        """ApfPlanner._settle, drone by drone."""
        spec, rows = planner.spec, self.rows
        act, rose = active.tolist(), climbed.tolist()
        aimed_rows, uncapped_rows, pull_rows = aimed.tolist(), uncapped.tolist(), pull.tolist()
        max_speed, max_lead = spec.max_velocity_mps, spec.max_lead_m
        velocities, accelerations, overridden, models = [], [], [], []
        for i, ((px, py, pz), (vx, vy, vz), model) in enumerate(
                zip(rows["p"], rows["v"], rows["model"], strict=True)):
            a = aimed_rows[i]
            flagged = act[i] and (rose[i] or a != uncapped_rows[i])
            (ax, ay, az), (lx, ly, lz) = a, pull_rows[i]
            wx, wy, wz = _clip3(ax - lx, ay - ly, az - lz, max_speed) if act[i] else \
                (0.0, 0.0, 0.0)
            if self.floor is not None:
                sinking = model[2] + wz * dt < self.floor[i] and wz < 0
                if sinking:
                    wz = 0.0
                flagged = flagged or (act[i] and sinking)
            overridden.append(flagged)
            if act[i]:
                accelerations.append([(wx - vx) / dt, (wy - vy) / dt, (wz - vz) / dt])
                mx, my, mz = model
                ex, ey, ez = _clip3((mx + wx * dt) - px, (my + wy * dt) - py,
                                    (mz + wz * dt) - pz, max_lead)
                models.append([px + ex, py + ey, pz + ez])
            else:
                accelerations.append([0.0, 0.0, 0.0])
                models.append(model)
            velocities.append([wx, wy, wz])
        velocity_array = np.array(velocities, dtype=float).reshape(-1, 3)
        planner._velocity = velocity_array
        planner._model = np.array(models, dtype=float).reshape(-1, 3)
        return (velocity_array, np.array(accelerations, dtype=float).reshape(-1, 3),
                np.array(overridden, dtype=bool))
