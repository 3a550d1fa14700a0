"""The APF's known failure modes, detected and handled on arrays over the swarm.

Pure functions of pair arrays (i < j index pairs with their geometry), so they know nothing of
the planner's state. All positions in the world frame (m), velocities in m/s.

- Unreachable goals: a goal inside another body's safety clearance can never be reached;
  `resolve_unreachable` moves it to the closest feasible point and flags the agent.
- Collisions the field alone cannot prevent (a repulsion that starts at d0 cannot stop two
  drones closing at 2 m/s with a bounded acceleration): `cap_closing_speed` limits every pair's
  closing speed to what both can brake away before the safety clearance.
- Oscillation: force reversals counted with exponential forgetting (`count_reversals`).
- Local minima: `escape_direction` gives the deterministic tangential push.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

# Below this a vector has no usable direction (m or m/s).
_TINY = 1e-9
# Closing speed (m/s) the cap's passes may leave: with the limit's gap/(2 dt) branch it costs at
# most 2 * tolerance * dt (4e-8 m at 50 Hz) of clearance, and it spares a squeeze whose passes
# converge slowly from being stopped dead (a deadlock) for a round-off residual.
_CLOSING_TOLERANCE_MPS = 1e-6
_SLIDE_ROUNDS = 3  # of cap_closing_speed's fallback, before it stops agents dead
# cap_closing_speed's Jacobi passes beyond its first `iterations` go on only while they still
# converge, each two passes cutting the largest excess below this share of it (chains of pairs
# whose limits can all be met converge at 0.2-0.5 per two passes; a squeeze, whose limits
# cannot, stalls near 1), and never beyond _MAX_PASSES in all.
_PASS_CONTRACTION = 0.9
_MAX_PASSES = 64
_AXES = np.arange(3)
# Up to this many pairs cap_closing_speed works in plain arithmetic (_cap_small), above it in
# compiled loops (planning/compiled.py): eight agents' pairs, as the planner's own float path
# (apf.SMALL_PAIR_LIMIT), so that the paper's swarm never imports numba.
SMALL_CAP_PAIRS = 28
# cap_closing_speed's _PairWatch: how far (m/s) an agent's velocity may move before the pairs
# it watches are looked for again among all of them. The passes move the swarm's fastest agent
# 0.1-0.2 m/s (bench_planning), so one look a call is the rule, and it keeps a few pairs per
# agent. The margin covers the round-off of an excess (m/s) and its bound.
_WATCH_SKIN_MPS = 0.1
_WATCH_MARGIN_MPS = 1e-9
_WATCH_EVERY_PAIR_UP_TO = 128  # pairs; fewer are all watched (ten agents have 45)


def row_dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(P,) dot products of rows (P,3), summed as np.einsum("pk,pk->p") sums C-contiguous rows,
    (x0 y0 + x2 y2) + x1 y1, the same numbers, at half its cost on a few rows."""
    products = a * b
    return (products[:, 0] + products[:, 2]) + products[:, 1]


def row_norm(vectors: np.ndarray) -> np.ndarray:
    """(P,) Euclidean norms of rows (P,3): np.linalg.norm's result at a fraction of its cost."""
    return np.sqrt(row_dot(vectors, vectors))


def metric_scale(vertical_stretch: float) -> np.ndarray:
    """(3,) axis scales of the stretched metric |S d|: vertical gaps count 1/stretch as much."""
    return np.array([1.0, 1.0, 1.0 / vertical_stretch])


def resolve_unreachable(
    anchors: np.ndarray,
    radii: np.ndarray,
    movable: np.ndarray,
    clearance_m: float,
    scale: np.ndarray,
    pairs: tuple[np.ndarray, np.ndarray],
    iterations: int = 3,
) -> tuple[np.ndarray, np.ndarray]:
    """Move goals that lie inside another agent's clearance to the closest feasible point.

    anchors (N,3): where each agent will rest (its goal if planned, its position if not).
    movable (N,) bool: planned agents, whose anchor may move. pairs: candidate (i, j), i < j.
    A conflicting pair (stretched clearance below `clearance_m`) moves the anchor of the
    movable one radially away from the other, onto the clearance surface (the closest point of
    the feasible set for one blocker); when both are movable the higher index yields, so the
    result is deterministic. Returns (effective anchors (N,3), unreachable (N,) bool).
    """
    anchors = np.array(anchors, dtype=float)
    unreachable = np.zeros(len(anchors), dtype=bool)
    i, j = pairs
    if len(i) == 0:
        return anchors, unreachable
    if len(i) <= SMALL_CAP_PAIRS and np.isfinite(anchors).all():
        return _resolve_small(anchors, radii, movable, clearance_m, scale, pairs, iterations)
    required = radii[i] + radii[j] + clearance_m
    for _ in range(iterations):
        offset = (anchors[i] - anchors[j]) * scale
        distance = row_norm(offset)
        conflict = (distance < required * (1.0 - 1e-9)) & (movable[i] | movable[j])
        if not conflict.any():
            break
        # The yielding agent and the one it yields to.
        mover = np.where(movable[j], j, i)[conflict]
        other = np.where(movable[j], i, j)[conflict]
        sign = np.where(mover == i[conflict], 1.0, -1.0)[:, None]
        direction = sign * offset[conflict]
        norm = distance[conflict][:, None]
        # Coincident anchors: push along +y, a fixed choice keeps it deterministic.
        fallback = np.tile([0.0, 1.0, 0.0], (len(mover), 1))
        unit = np.where(norm > _TINY, direction / np.maximum(norm, _TINY), fallback)
        target = anchors[other] + unit * required[conflict][:, None] / scale
        # One mover with several blockers takes the last; the next iteration sees the rest.
        anchors[mover] = target
        unreachable[mover] = True
    return anchors, unreachable


def _resolve_small(anchors, radii, movable, clearance_m, scale, pairs, iterations):
    """resolve_unreachable in plain arithmetic for a few pairs: the same operations in the
    same order, every conflict of an iteration measured before any anchor moves, movers
    written in pair order (numpy's assignment: the last one stays), so the same numbers."""
    rows, r, can_move = anchors.tolist(), radii.tolist(), movable.tolist()
    sx, sy, sz = scale.tolist()
    pi, pj = pairs[0].tolist(), pairs[1].tolist()
    unreachable = [False] * len(rows)
    required = [r[a] + r[b] + clearance_m for a, b in zip(pi, pj, strict=True)]
    for _ in range(iterations):
        moves = []
        for p, (a, b) in enumerate(zip(pi, pj, strict=True)):
            (ax, ay, az), (bx, by, bz) = rows[a], rows[b]
            ox, oy, oz = (ax - bx) * sx, (ay - by) * sy, (az - bz) * sz
            distance = math.sqrt((ox * ox + oz * oz) + oy * oy)
            if not (distance < required[p] * (1.0 - 1e-9) and (can_move[a] or can_move[b])):
                continue
            mover, other = (b, a) if can_move[b] else (a, b)
            sign = 1.0 if mover == a else -1.0
            if distance > _TINY:
                safe = max(distance, _TINY)
                unit = [sign * ox / safe, sign * oy / safe, sign * oz / safe]
            else:
                unit = [0.0, 1.0, 0.0]
            base = rows[other]
            moves.append((mover, [base[0] + unit[0] * required[p] / sx,
                                  base[1] + unit[1] * required[p] / sy,
                                  base[2] + unit[2] * required[p] / sz]))
        if not moves:
            break
        for mover, target in moves:
            rows[mover] = target
            unreachable[mover] = True
    return (np.array(rows, dtype=float).reshape(anchors.shape),
            np.array(unreachable, dtype=bool))


def braking_speed_limit(
    gap_m: np.ndarray, brake_accel: float, dt: float, response_time_s: float = 0.0
) -> np.ndarray:
    """Largest closing speed (m/s) from which two agents, each braking at `brake_accel`, stop
    within `gap_m`; and no more than half the gap per tick, so one tick never crosses it.

    A drone follows a new velocity setpoint only after its response time tau: the pair keeps
    closing at v for tau, then brakes at 2 a, so gap = v tau + v^2 / (4 a), solved for v:
    v = 2 a (sqrt(tau^2 + gap / a) - tau). tau = 0 gives the instant-response 2 sqrt(a gap).
    A negative gap (the pair already inside the margin) gives a negative limit: the pair must
    open at gap / tau."""
    gap = np.maximum(gap_m, 0.0)
    tau = response_time_s
    stop = 2.0 * brake_accel * (np.sqrt(tau * tau + gap / brake_accel) - tau)
    limit = np.minimum(stop, gap / (2.0 * dt))
    # Already inside the margin (a negative gap): open it again within a response time.
    return np.where(gap_m < 0.0, np.asarray(gap_m) / max(tau, 2.0 * dt), limit)


def cap_closing_speed(
    velocities: np.ndarray,
    movable: np.ndarray,
    pairs: tuple[np.ndarray, np.ndarray],
    grad: np.ndarray,
    gap_m: np.ndarray,
    brake_accel: float,
    dt: float,
    max_speed: float = np.inf,
    iterations: int = 8,
    response_time_s: float = 0.0,
    yield_weights: np.ndarray | None = None,
) -> np.ndarray:
    """Limit each pair's closing speed -d(rho)/dt to `braking_speed_limit(gap_m)`.

    velocities (N,3); grad (P,3) = d rho / d p_i for each pair (unit-length or shorter in the
    stretched metric); gap_m (P,) = clearance minus the safety clearance. The excess is removed
    along grad, shared by two movable agents in proportion to `yield_weights` (None: equally),
    all by the one movable agent otherwise;
    Jacobi passes settle agents with several neighbours: `iterations` of them, then more while
    they still converge (_PASS_CONTRACTION), until every pair is within
    _CLOSING_TOLERANCE_MPS of its limit; speeds are clipped back to max_speed. Limits that can
    all be met are met by the passes, however slowly they converge: the fallback would remove
    a pair's whole closing speed for a residual of micrometres per second, a step of tenths of
    a m/s where the limits asked for hundredths. A pair still closing too fast after the
    passes (a squeeze: its limits cannot all be met) first stops closing (its velocities
    along its line averaged), and a squeeze that still remains moves as one body at its mean
    velocity: relative motion is what collides, so nobody is stopped dead in a moving swarm
    (a 2 m/s swarm told to stop at once keeps going for its response time, and scatters).
    Negative limits (a pair inside the margin) ask it to open. This is the
    planner's last word: it may exceed max_accel, never max_speed.
    """
    v = np.array(velocities, dtype=float)
    i, j = pairs
    if len(i) == 0:
        return v
    if len(i) <= SMALL_CAP_PAIRS:
        small = _cap_small(v, movable, i, j, grad, gap_m, brake_accel, dt, max_speed,
                           iterations, response_time_s, yield_weights)
        if small is not None:
            return small
    if len(i) > SMALL_CAP_PAIRS:
        capped = _cap_compiled(v, movable, pairs, grad, gap_m, brake_accel, dt, iterations,
                               max_speed, response_time_s, yield_weights)
        if capped is not None:
            return capped
    limit = braking_speed_limit(gap_m, brake_accel, dt, response_time_s)
    return _cap_numpy(v, movable, pairs, grad, limit, iterations, max_speed, yield_weights)


def _cap_numpy(v: np.ndarray, movable: np.ndarray, pairs: tuple, grad: np.ndarray,
               limit: np.ndarray, iterations: int, max_speed: float,
               yield_weights: np.ndarray | None) -> np.ndarray:
    """cap_closing_speed's passes and fallback in numpy, on v (N,3) in place, for inputs
    that are not all finite (numpy's rules for those) and as the compiled passes' reference."""
    i, j = pairs
    n = len(v)
    # The passes and the fallback below act on closing-too-fast pairs only, and a far pair
    # cannot become one without its agents' velocities moving far: they look only at the
    # pairs _PairWatch keeps (a few per agent), the same pairs in the same order as a look at
    # every pair would find, so the same numbers.
    watch = _PairWatch(i, j, grad, limit, v, movable, yield_weights)
    if not watch.any_violated:
        return v
    # A pair closes no faster than the sum of its speeds: pairs within their limit at those
    # speeds are skipped, and later passes see only pairs touching an agent just pushed. A
    # pair that touches no changed agent keeps the velocities it was checked with.
    changed_any = np.zeros(n, dtype=bool)
    changed: np.ndarray | None = None  # the agents the last pass pushed
    largest = []  # the largest excess before each pass (pairs outside `work` are within limit)
    for pass_ in range(max(iterations, _MAX_PASSES)):
        w = watch.current(v)
        if changed is None:
            speed = row_norm(v)
            in_work = (movable.take(w.i) | movable.take(w.j)) & (
                speed.take(w.i) + speed.take(w.j) > w.limit)
        else:
            in_work = changed.take(w.i) | changed.take(w.j)
        ends = v.take(w.agents, axis=0)  # v_i of every watched pair, then v_j
        excess = -row_dot(w.grad, ends[:len(w.i)] - ends[len(w.i):])
        excess -= w.limit
        violated = in_work & (excess > 1e-12)
        top = np.max(excess, where=violated, initial=-np.inf)
        if top == -np.inf:  # none violated
            break
        largest.append(top)
        if pass_ >= max(iterations, 2) and (largest[-1] <= _CLOSING_TOLERANCE_MPS
                                            or largest[-1] > _PASS_CONTRACTION * largest[-3]):
            break  # close enough for the check below, or a squeeze: the fallback's
        # Every watched pair pushes, the ones within their limit by zero: adding a zero leaves
        # each agent's sum as it was, so the sums are those of the violated pairs alone.
        push = (np.where(violated, excess, 0.0) / w.grad_sq)[:, None] * w.grad
        # v += (pushes on i); v -= (pushes on j): one bincount, its two halves summed apart.
        summed = np.bincount(w.flat, (push * w.shares).ravel(), 6 * n).reshape(2, n, 3)
        v += summed[0]
        v -= summed[1]
        changed = np.bincount(w.agents, np.concatenate([violated, violated]), n) > 0
        changed_any |= changed
    if not changed_any.any():
        return v
    # The passes may lengthen v a little where several pushes add up: back to max_speed.
    v *= np.minimum(1.0, max_speed / np.maximum(row_norm(v), _TINY))[:, None]
    return _squeeze_fallback(v, movable, pairs, grad, limit, changed_any, watch)


def _cap_compiled(v: np.ndarray, movable: np.ndarray, pairs: tuple, grad: np.ndarray,
                  gap_m: np.ndarray, brake_accel: float, dt: float, iterations: int,
                  max_speed: float, response_time_s: float,
                  yield_weights: np.ndarray | None) -> np.ndarray | None:
    """cap_closing_speed compiled (planning/compiled.py): the numpy code's numbers; a squeeze
    the passes leave goes on in numpy (_squeeze_fallback). None: an input not finite."""
    from swarmhive.planning import compiled  # numba: imported by the planner for N > 8

    i, j = pairs
    grad = np.ascontiguousarray(grad, dtype=float)
    gap = np.ascontiguousarray(gap_m, dtype=float)
    weights = (np.zeros(len(v)) if yield_weights is None
               else np.ascontiguousarray(yield_weights, dtype=float))
    v, changed_any, status = compiled.cap_passes(
        v, np.ascontiguousarray(movable, dtype=bool), np.ascontiguousarray(i, dtype=np.intp),
        np.ascontiguousarray(j, dtype=np.intp), grad, gap, float(brake_accel), float(dt),
        float(response_time_s), weights, yield_weights is not None, iterations, _MAX_PASSES,
        _CLOSING_TOLERANCE_MPS, _PASS_CONTRACTION, float(max_speed), _WATCH_SKIN_MPS,
        _WATCH_MARGIN_MPS, _TINY)
    if status == 2:
        return None
    if status == 0:
        return v
    limit = braking_speed_limit(gap, brake_accel, dt, response_time_s)
    return _squeeze_fallback(v, movable, pairs, grad, limit, changed_any,
                             _PairWatch(i, j, grad, limit, v, movable, yield_weights))


def _squeeze_fallback(v: np.ndarray, movable: np.ndarray, pairs: tuple, grad: np.ndarray,
                      limit: np.ndarray, changed_any: np.ndarray, watch: _PairWatch) -> np.ndarray:
    """cap_closing_speed after its passes, v (N,3) clipped back to max_speed: the squeezes."""
    i, j = pairs
    n = len(v)
    # Any pair still closing too fast (a squeeze the passes did not settle): first its agents
    # lose their whole velocity along the pair's line, averaged over their offending pairs, so
    # they can still slide past each other (a chain pressed along a line keeps moving across
    # it: zeroing it would deadlock the swarm); if that is not enough, they stop. Changing one
    # agent may make a neighbour's approach too fast, so repeat until no pair is.
    touched = changed_any
    fallback = v.copy()  # the velocities the fallback averages, fixed so that it converges
    edges = np.zeros(len(i), dtype=bool)
    members = None
    for round_ in range(n + _SLIDE_ROUNDS):
        w = watch.current(v)
        check = np.flatnonzero(touched.take(w.i) | touched.take(w.j))
        closing = -row_dot(w.grad.take(check, axis=0),
                             v.take(w.i.take(check), axis=0) - v.take(w.j.take(check), axis=0))
        bad = w.rows.take(check[closing > w.limit.take(check) + _CLOSING_TOLERANCE_MPS])
        bad = bad[movable[i[bad]] | movable[j[bad]]]
        if not len(bad):
            break
        if round_ < _SLIDE_ROUNDS:
            # Each offending pair's velocities along its line replaced by their mean (the
            # movable one takes the other's when only one can move): the pair stops closing
            # but keeps moving with the swarm and across the line (a chain pressed along a line
            # still slides past), and nobody brakes harder than the pair's own motion needs.
            bi, bj = i[bad], j[bad]
            unit = grad[bad] / np.maximum(row_norm(grad[bad]), _TINY)[:, None]
            si, sj = yield_shares(bi, bj, movable, weights=None)
            relative = row_dot(v[bi] - v[bj], unit)[:, None] * unit
            count = np.bincount(np.concatenate([bi, bj]), minlength=n).clip(1)[:, None]
            v -= (scatter_rows(bi, relative * si[:, None], n)
                  - scatter_rows(bj, relative * sj[:, None], n)) / count
        else:
            # Still squeezed: each cluster of offending pairs moves as one body, at the mean
            # velocity of its members (the fixed ones' if it has any), so no pair in it closes.
            edges[bad] = True
            grown = _clusters(i[edges], j[edges], n)
            if members is not None and np.array_equal(grown, members):
                break
            members = grown
            for label in np.unique(members[members >= 0]):
                cluster = members == label
                fixed = cluster & ~movable
                v[cluster & movable] = fallback[fixed if fixed.any() else cluster].mean(axis=0)
        touched = np.zeros(n, dtype=bool)
        touched[i[bad]] = touched[j[bad]] = True
    return v


def _cap_small(v, movable, i, j, grad, gap_m, brake_accel, dt, max_speed, iterations,
               response_time_s, yield_weights) -> np.ndarray | None:
    """cap_closing_speed for a few pairs in plain arithmetic, where numpy's cost per call is
    most of the work: the same operations on the same numbers in the same order (each sum of
    pushes from 0 in pair order, as bincount adds; each row dot as row_dot), so the same
    result. A squeeze left after the passes goes on in numpy (_squeeze_fallback); None: an
    input not finite, left to numpy's rules for it."""
    rows = v.tolist()
    gaps = np.asarray(gap_m, dtype=float).tolist()
    grads = np.asarray(grad, dtype=float).tolist()
    values = [x for row in rows for x in row] + gaps + [x for g in grads for x in g]
    if not all(map(math.isfinite, values)):
        return None
    pi, pj = i.tolist(), j.tolist()
    can_move = movable.tolist()
    n, count = len(rows), len(pi)
    tau = response_time_s
    limits = []
    for g in gaps:  # braking_speed_limit
        gap = max(g, 0.0)
        stop = 2.0 * brake_accel * (math.sqrt(tau * tau + gap / brake_accel) - tau)
        limits.append(g / max(tau, 2.0 * dt) if g < 0.0 else min(stop, gap / (2.0 * dt)))
    speed = [math.sqrt((x * x + z * z) + y * y) for x, y, z in rows]
    work = [p for p in range(count) if (can_move[pi[p]] or can_move[pj[p]])
            and speed[pi[p]] + speed[pj[p]] > limits[p]]
    if not work:
        return v
    grad_sq = [max((gx * gx + gz * gz) + gy * gy, _TINY) for gx, gy, gz in grads]
    weights = None if yield_weights is None else np.asarray(yield_weights, float).tolist()
    shares = []
    for a, b in zip(pi, pj, strict=True):  # yield_shares
        mi, mj = float(can_move[a]), float(can_move[b])
        equal_i, equal_j = (0.5 if mj > 0 else 1.0) * mi, (0.5 if mi > 0 else 1.0) * mj
        if weights is None:
            shares.append((equal_i, equal_j))
            continue
        wi, wj = weights[a] * mi, weights[b] * mj
        total = wi + wj
        shares.append((wi / total, wj / total) if total > 0 else (equal_i, equal_j))

    def closing_of(p):  # -row_dot(grad, v_i - v_j)
        (ax, ay, az), (bx, by, bz) = rows[pi[p]], rows[pj[p]]
        gx, gy, gz = grads[p]
        return -((gx * (ax - bx) + gz * (az - bz)) + gy * (ay - by))

    changed_any: set[int] = set()
    largest: list[float] = []
    for pass_ in range(max(iterations, _MAX_PASSES)):
        violated = [(p, e) for p in work if (e := closing_of(p) - limits[p]) > 1e-12]
        if not violated:
            break
        largest.append(max(e for _, e in violated))
        if pass_ >= max(iterations, 2) and (largest[-1] <= _CLOSING_TOLERANCE_MPS
                                            or largest[-1] > _PASS_CONTRACTION * largest[-3]):
            break
        on_i = [[0.0, 0.0, 0.0] for _ in range(n)]
        on_j = [[0.0, 0.0, 0.0] for _ in range(n)]
        changed: set[int] = set()
        for p, e in violated:
            ratio = e / grad_sq[p]
            share_i, share_j = shares[p]
            a, b = pi[p], pj[p]
            gx, gy, gz = grads[p]
            push_x, push_y, push_z = ratio * gx, ratio * gy, ratio * gz
            row_i, row_j = on_i[a], on_j[b]
            row_i[0] += push_x * share_i
            row_i[1] += push_y * share_i
            row_i[2] += push_z * share_i
            row_j[0] += push_x * share_j
            row_j[1] += push_y * share_j
            row_j[2] += push_z * share_j
            changed.update((a, b))
        rows = [[(x + di) - dj for x, di, dj in zip(row, si, sj, strict=True)]
                for row, si, sj in zip(rows, on_i, on_j, strict=True)]
        changed_any |= changed
        work = [p for p in range(count) if pi[p] in changed or pj[p] in changed]
    if not changed_any:
        return np.array(rows, dtype=float).reshape(v.shape)
    # The passes may lengthen v a little where several pushes add up: back to max_speed.
    scaled = []
    for x, y, z in rows:
        factor = min(1.0, max_speed / max(math.sqrt((x * x + z * z) + y * y), _TINY))
        scaled.append([x * factor, y * factor, z * factor])
    rows = scaled
    squeezed = any((can_move[pi[p]] or can_move[pj[p]])
                   and closing_of(p) > limits[p] + _CLOSING_TOLERANCE_MPS
                   for p in range(count) if pi[p] in changed_any or pj[p] in changed_any)
    out = np.array(rows, dtype=float).reshape(v.shape)
    if not squeezed:
        return out
    limit = np.array(limits)
    touched = np.zeros(n, dtype=bool)
    touched[list(changed_any)] = True
    return _squeeze_fallback(out, movable, (i, j), grad, limit, touched,
                             _PairWatch(i, j, grad, limit, out, movable, yield_weights))


class _PairWatch:
    """The pairs of cap_closing_speed that can be closing too fast while no agent's velocity
    has moved more than _WATCH_SKIN_MPS from `reference`, the velocities they were last
    measured at; rebuilt from every pair when one has (`current`).

    A pair's excess over its limit, -grad . (v_i - v_j) - limit, grows by at most |grad| (|dv_i|
    + |dv_j|) when the velocities move by dv: a pair whose excess at `reference` is below
    -2 _WATCH_SKIN_MPS max|grad| stays within its limit, and within the fallback's tolerance,
    until one of its agents has moved the skin. `rows` are the kept pairs' indices into the
    caller's, ascending: the order a look at every pair would meet them in; the other arrays
    are the pairs' own values at those rows. Up to _WATCH_EVERY_PAIR_UP_TO pairs it keeps
    them all: the look would cost more than it saves. `any_violated` False: no pair is closing
    too fast at `reference` (True may be said of a pair that is not)."""

    def __init__(self, i, j, grad, limit, v, movable, weights):
        self._all = (i, j, grad, limit)
        self._movable, self._weights = movable, weights
        self._n = len(v)
        self.every = len(i) <= _WATCH_EVERY_PAIR_UP_TO
        if not self.every:
            grad_sq = row_dot(grad, grad)
            self._slack = -(2.0 * _WATCH_SKIN_MPS * float(np.sqrt(grad_sq.max()))
                            + _WATCH_MARGIN_MPS)
        self._gather(v)

    def _gather(self, v: np.ndarray) -> None:
        i, j, grad, limit = self._all
        self.reference = v.copy()
        if self.every:
            self.any_violated = True
            self.rows = rows = np.arange(len(i))
            self.i, self.j, self.grad, self.limit = i, j, grad, limit
        else:
            excess = -row_dot(grad, v.take(i, axis=0) - v.take(j, axis=0))
            excess -= limit
            self.any_violated = bool((excess > 1e-12).any())
            self.rows = rows = np.flatnonzero(excess > self._slack)
            self.i, self.j = i.take(rows), j.take(rows)
            self.grad, self.limit = grad.take(rows, axis=0), limit.take(rows)
        # The same elementwise numbers as for every pair, gathered.
        self.grad_sq = np.maximum(row_dot(self.grad, self.grad), _TINY)
        # (2, P, 1): each pair's share of its push for agent i, then for agent j.
        shares = yield_shares(self.i, self.j, self._movable, self._weights)
        self.shares = np.stack(shares)[..., None]
        # scatter_rows' flat bins of (2, P, 3) pushes: agent i's three, then agent j's after all
        # n agents'; and the agents, i then j.
        self.agents = np.concatenate([self.i, self.j])
        self.flat = (3 * (self.agents + np.repeat([0, self._n], len(rows)))[:, None]
                     + _AXES).ravel()

    def current(self, v: np.ndarray) -> _PairWatch:
        """Self, gathered again first if an agent's velocity moved the skin since."""
        # Each component within skin / sqrt(3): the vector within the skin.
        if (not self.every and np.abs(v - self.reference).max(initial=0.0)
                > _WATCH_SKIN_MPS / np.sqrt(3.0)):
            self._gather(v)
        return self


def _clusters(i: np.ndarray, j: np.ndarray, n: int) -> np.ndarray:
    """(n,) connected-component label of each agent over the edges (i, j); -1: on no edge."""
    graph = coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    on_edge = np.zeros(n, dtype=bool)
    on_edge[i] = on_edge[j] = True
    return np.where(on_edge, labels, -1)


def yield_shares(
    i: np.ndarray, j: np.ndarray, movable: np.ndarray, weights: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """(P,), (P,): each pair's avoidance split between its agents, in proportion to their
    yield weights among the movable ones (equal weights: half each; a weight-0 agent, such as
    a leader given priority, is avoided by the other, which takes all of it). A pair whose
    movable agents all have weight 0 splits equally between them."""
    mi, mj = movable[i].astype(float), movable[j].astype(float)
    equal_i = np.where(mj > 0, 0.5, 1.0) * mi
    equal_j = np.where(mi > 0, 0.5, 1.0) * mj
    if weights is None:
        return equal_i, equal_j
    wi, wj = weights[i] * mi, weights[j] * mj
    total = wi + wj
    has = total > 0
    return (np.where(has, wi / np.where(has, total, 1.0), equal_i),
            np.where(has, wj / np.where(has, total, 1.0), equal_j))


def count_reversals(
    count: np.ndarray, force: np.ndarray, previous_force: np.ndarray, decay: float
) -> np.ndarray:
    """Decayed count of force reversals (the force turning by more than 90 degrees in a tick).

    count (N,), forces (N,3); decay = exp(-dt / window) in (0, 1)."""
    reversed_ = row_dot(force, previous_force) < 0.0
    return count * decay + reversed_


def escape_direction(attraction: np.ndarray) -> np.ndarray:
    """(N,3) unit push for agents in a local minimum: the horizontal attraction turned 90 degrees
    to the left (z x a), so two drones stuck head-on both keep right and pass each other. A
    purely vertical attraction (a drone stacked over its goal's blocker) pushes along +x."""
    left = np.stack([-attraction[:, 1], attraction[:, 0], np.zeros(len(attraction))], axis=1)
    norm = row_norm(left)[:, None]
    fallback = np.tile([1.0, 0.0, 0.0], (len(attraction), 1))
    return np.where(norm > _TINY, left / np.maximum(norm, _TINY), fallback)


def escape_push_floats(ax: float, ay: float, az: float, side: float,
                       gain: float) -> tuple[float, float, float]:
    """One agent's escape push on floats: side x gain x |a| along escape_direction(a), with
    escape_direction's and the numpy planner's operations in their order (|a| summed as
    row_norm sums it). The planner's float path calls it, and planning/compiled.py compiles
    this same function for its loop (numba: plain arithmetic and math only)."""
    push = gain * math.sqrt((ax * ax + az * az) + ay * ay)
    tx, ty = -ay, ax  # z x a, its z zero
    norm = math.sqrt((tx * tx + 0.0 * 0.0) + ty * ty)
    if norm > _TINY:
        safe = max(norm, _TINY)
        ux, uy, uz = tx / safe, ty / safe, 0.0 / safe
    else:
        ux, uy, uz = 1.0, 0.0, 0.0
    return side * push * ux, side * push * uy, side * push * uz


def scatter_rows(index: np.ndarray, values: np.ndarray, n: int) -> np.ndarray:
    """Sum rows of values (P,3) into (n,3) by index (P,): np.add.at, but with bincount's speed."""
    flat = (3 * index[:, None] + _AXES).ravel()
    return np.bincount(flat, weights=values.ravel(), minlength=3 * n).reshape(n, 3)
