"""The planner's inner loops, over pairs and over drones, compiled with numba for swarms of
more than 8.

numpy pays a fixed cost of about a microsecond per call, and `cap_closing_speed` makes some
thirty calls a pass for up to 64 passes: at N = 100 that overhead, not the arithmetic, was 58 %
of the planner's tick. Compiled, a pass is one loop over the pairs. The loops do the numpy
passes' operations on the same numbers in the same order (each row dot summed (x0 y0 + x2 y2)
+ x1 y1 as `row_dot` sums it; each agent's pushes summed from 0 in pair order as bincount sums
them, the i-role pushes apart from the j-role ones; IEEE arithmetic, no fast-math), so they give
the same velocities: tests/planning/test_cap_paths.py and test_compiled.py compare them bit
for bit. So do the pair search, the pairs' geometry, the field's repulsion and the per-drone
steer and settle.

The planner imports this module (and numba) when it is built for more than 8 agents
(apf.warm_up, which compiles every loop then, or loads it from numba's disk cache), not with
the package: a trial of the paper's three drones never takes this path and never pays for the
import or the compilation.
"""

from __future__ import annotations

import numba
import numpy as np

from swarmhive.planning import failure_modes as fm


def _jit(function):
    """numba.njit: IEEE arithmetic only (no fast-math: it would reorder sums), compiled once
    and cached on disk; where numba finds no folder it can write its cache to (a read-only
    install and no writable home), compiled in each process instead of failing the import."""
    try:
        return numba.njit(cache=True, nogil=True)(function)
    except RuntimeError:  # "cannot cache function ...: no locator available"
        return numba.njit(nogil=True)(function)


@_jit
def cap_passes(v, movable, i, j, grad, gap, brake_accel, dt, tau, weights, weighted,
               iterations, max_passes, tolerance, contraction, max_speed, skin, margin, tiny):
    """cap_closing_speed on finite inputs, without its squeeze fallback, on v (N,3) in place:
    the limits (braking_speed_limit of gap (P,)), the shares (yield_shares, by `weights` (N,)
    where `weighted`), the passes and the clip to max_speed, each as the numpy code computes
    it. i, j (P,) pairs; grad (P,3).

    As _PairWatch does, the passes look only at the pairs whose excess at the velocities last
    gathered is above a slack of -(2 skin max|grad| + margin), gathered again from every pair
    once an agent's velocity component has moved skin / sqrt(3): the others cannot be closing
    too fast meanwhile. Returns (v, changed_any (N,), status): 0 done; 1 a squeeze: a pair that
    touches a changed agent, with a movable agent, still closes faster than limit + tolerance
    (the caller's fallback takes over); 2 an input not finite, v untouched (numpy's rules)."""
    n, count = v.shape[0], i.shape[0]
    for a in range(n):
        for k in range(3):
            if not np.isfinite(v[a, k]):
                return v, np.zeros(n, dtype=np.bool_), 2
    widest = 0.0
    for p in range(count):
        if not (np.isfinite(gap[p]) and np.isfinite(grad[p, 0]) and np.isfinite(grad[p, 1])
                and np.isfinite(grad[p, 2])):
            return v, np.zeros(n, dtype=np.bool_), 2
        widest = max(widest, (grad[p, 0] * grad[p, 0] + grad[p, 2] * grad[p, 2])
                     + grad[p, 1] * grad[p, 1])
    slack = -(2.0 * skin * np.sqrt(widest) + margin)
    limit = np.empty(count)
    grad_sq = np.empty(count)
    share_i = np.empty(count)
    share_j = np.empty(count)
    for p in range(count):
        g = gap[p]
        if g < 0.0:  # already inside the margin: open it again within a response time
            limit[p] = g / max(tau, 2.0 * dt)
        else:
            stop = 2.0 * brake_accel * (np.sqrt(tau * tau + g / brake_accel) - tau)
            limit[p] = min(stop, g / (2.0 * dt))
        grad_sq[p] = max((grad[p, 0] * grad[p, 0] + grad[p, 2] * grad[p, 2])
                         + grad[p, 1] * grad[p, 1], tiny)
        mi, mj = 1.0 if movable[i[p]] else 0.0, 1.0 if movable[j[p]] else 0.0
        share_i[p] = (0.5 if mj > 0 else 1.0) * mi
        share_j[p] = (0.5 if mi > 0 else 1.0) * mj
        if weighted:
            wi, wj = weights[i[p]] * mi, weights[j[p]] * mj
            total = wi + wj
            if total > 0:
                share_i[p], share_j[p] = wi / total, wj / total
    n, count = v.shape[0], i.shape[0]
    changed = np.zeros(n, dtype=np.bool_)
    changed_any = np.zeros(n, dtype=np.bool_)
    watched = np.empty(count, dtype=np.intp)
    reference = v.copy()
    in_work = np.zeros(count, dtype=np.bool_)
    violated = np.zeros(count, dtype=np.bool_)
    excess = np.empty(count)
    on_i = np.empty((n, 3))
    on_j = np.empty((n, 3))
    largest = np.empty(max(iterations, max_passes))
    component_skin = skin / np.sqrt(3.0)
    kept = _gather(v, i, j, grad, limit, slack, watched, reference)
    for pass_ in range(max(iterations, max_passes)):
        if pass_ > 0 and _moved(v, reference, component_skin):
            kept = _gather(v, i, j, grad, limit, slack, watched, reference)
        top, any_violated = -np.inf, False
        for q in range(kept):
            p = watched[q]
            a, b = i[p], j[p]
            if pass_ == 0:  # pairs that could close faster than their limit
                speed_a = np.sqrt((v[a, 0] * v[a, 0] + v[a, 2] * v[a, 2]) + v[a, 1] * v[a, 1])
                speed_b = np.sqrt((v[b, 0] * v[b, 0] + v[b, 2] * v[b, 2]) + v[b, 1] * v[b, 1])
                in_work[p] = (movable[a] or movable[b]) and speed_a + speed_b > limit[p]
            else:  # pairs touching an agent the last pass pushed
                in_work[p] = changed[a] or changed[b]
            violated[p] = False
            if not in_work[p]:
                continue
            dx, dy, dz = v[a, 0] - v[b, 0], v[a, 1] - v[b, 1], v[a, 2] - v[b, 2]
            excess[p] = -((grad[p, 0] * dx + grad[p, 2] * dz) + grad[p, 1] * dy) - limit[p]
            if excess[p] > 1e-12:
                violated[p] = any_violated = True
                top = max(top, excess[p])
        if not any_violated:
            break
        largest[pass_] = top
        if pass_ >= max(iterations, 2) and (top <= tolerance
                                            or top > contraction * largest[pass_ - 2]):
            break
        on_i[:] = 0.0
        on_j[:] = 0.0
        changed[:] = False
        for q in range(kept):  # a zero push from the others: the sums are the violated pairs'
            p = watched[q]
            if not violated[p]:
                continue
            a, b = i[p], j[p]
            ratio = excess[p] / grad_sq[p]
            for k in range(3):
                push = ratio * grad[p, k]
                on_i[a, k] += push * share_i[p]
                on_j[b, k] += push * share_j[p]
            changed[a] = changed[b] = True
        for a in range(n):
            for k in range(3):
                v[a, k] = (v[a, k] + on_i[a, k]) - on_j[a, k]
            changed_any[a] = changed_any[a] or changed[a]
    if not changed_any.any():
        return v, changed_any, 0
    for a in range(n):  # several pushes may add up: back to max_speed
        norm = np.sqrt((v[a, 0] * v[a, 0] + v[a, 2] * v[a, 2]) + v[a, 1] * v[a, 1])
        factor = min(1.0, max_speed / max(norm, tiny))
        for k in range(3):
            v[a, k] *= factor
    if _moved(v, reference, component_skin):
        kept = _gather(v, i, j, grad, limit, slack, watched, reference)
    for q in range(kept):
        p = watched[q]
        a, b = i[p], j[p]
        if not (changed_any[a] or changed_any[b]) or not (movable[a] or movable[b]):
            continue
        dx, dy, dz = v[a, 0] - v[b, 0], v[a, 1] - v[b, 1], v[a, 2] - v[b, 2]
        if -((grad[p, 0] * dx + grad[p, 2] * dz) + grad[p, 1] * dy) > limit[p] + tolerance:
            return v, changed_any, 1
    return v, changed_any, 0


@_jit
def _moved(v, reference, component_skin):
    """Whether a velocity component moved more than component_skin from the reference."""
    for a in range(v.shape[0]):
        for k in range(3):
            if abs(v[a, k] - reference[a, k]) > component_skin:
                return True
    return False


@_jit
def _gather(v, i, j, grad, limit, slack, watched, reference):
    """The pairs (ascending, into `watched`) whose excess at v is above slack; v becomes the
    reference. Returns their count."""
    kept = 0
    for p in range(i.shape[0]):
        a, b = i[p], j[p]
        dx, dy, dz = v[a, 0] - v[b, 0], v[a, 1] - v[b, 1], v[a, 2] - v[b, 2]
        if -((grad[p, 0] * dx + grad[p, 2] * dz) + grad[p, 1] * dy) - limit[p] > slack:
            watched[kept] = p
            kept += 1
    reference[:] = v
    return kept


@_jit
def near_pairs(points, scale, cutoff):
    """(i, j) of the pairs i < j, in np.triu_indices order, whose squared stretched distance
    |S (p_i - p_j)|^2, summed ((x^2 + z^2) + y^2) as row_dot sums it, is at most cutoff^2
    (a product, as the numpy search squares it): the numpy dense search's pairs, without its
    (P,3) temporaries over every pair."""
    n = points.shape[0]
    limit = cutoff * cutoff
    i = np.empty(n * (n - 1) // 2, dtype=np.intp)
    j = np.empty(n * (n - 1) // 2, dtype=np.intp)
    found = 0
    for a in range(n):
        for b in range(a + 1, n):
            dx = (points[a, 0] - points[b, 0]) * scale[0]
            dy = (points[a, 1] - points[b, 1]) * scale[1]
            dz = (points[a, 2] - points[b, 2]) * scale[2]
            if (dx * dx + dz * dz) + dy * dy <= limit:
                i[found], j[found] = a, b
                found += 1
    return i[:found].copy(), j[:found].copy()


@_jit
def pair_geometry(positions, radii, i, j, scale, stretched):
    """(grad (P,3), clearance (P,)) of the pairs (i, j): apf.pair_geometry's numbers, its
    operations in its order (the offset scaled only when stretched, the norm as row_norm sums
    it, a direction only where the centres are more than 1e-12 apart, else +x)."""
    count = i.shape[0]
    grad = np.empty((count, 3))
    clearance = np.empty(count)
    for p in range(count):
        a, b = i[p], j[p]
        dx = positions[a, 0] - positions[b, 0]
        dy = positions[a, 1] - positions[b, 1]
        dz = positions[a, 2] - positions[b, 2]
        if stretched:
            dx, dy, dz = dx * scale[0], dy * scale[1], dz * scale[2]
        distance = np.sqrt((dx * dx + dz * dz) + dy * dy)
        if distance > 1e-12:
            if stretched:
                grad[p, 0] = dx * scale[0] / distance
                grad[p, 1] = dy * scale[1] / distance
                grad[p, 2] = dz * scale[2] / distance
            else:
                grad[p, 0], grad[p, 1], grad[p, 2] = dx / distance, dy / distance, dz / distance
        else:
            grad[p, 0], grad[p, 1], grad[p, 2] = 1.0, 0.0, 0.0
        clearance[p] = (distance - radii[a]) - radii[b]
    return grad, clearance


@_jit
def pair_repulsion(n, i, j, grad, clearance, anchors, radii, scale, d0_m, eta, goal_aware,
                   rho_floor, share_i, share_j, shared):
    """(N,3) repulsion of the pairs (i, j) whose clearance is at most d0_m: apf._field's
    numbers (pair_influence, _stiffness, _pair_terms and the scatters, in their order).
    shared: each pair's push split by share_i, share_j and doubled (yield weights), else
    given whole to both."""
    on_i = np.zeros((n, 3))
    on_j = np.zeros((n, 3))
    for p in range(i.shape[0]):
        if not clearance[p] <= d0_m:
            continue  # the braking cap's wider pairs: not the field's
        a, b = i[p], j[p]
        d0, pair_eta = d0_m, eta
        if goal_aware:
            gx = (anchors[a, 0] - anchors[b, 0]) * scale[0]
            gy = (anchors[a, 1] - anchors[b, 1]) * scale[1]
            gz = (anchors[a, 2] - anchors[b, 2]) * scale[2]
            goal_clearance = (np.sqrt((gx * gx + gz * gz) + gy * gy) - radii[a]) - radii[b]
            d0 = min(max(goal_clearance, 2.0 * rho_floor), d0_m)
            shrink = (d0 / d0_m) * (d0 / d0_m)
            pair_eta = eta * (shrink * shrink)  # apf._stiffness
        rho = max(clearance[p], rho_floor)
        excess = 1.0 / rho - 1.0 / d0 if rho <= d0 else 0.0
        magnitude = pair_eta * excess / (rho * rho)
        for k in range(3):
            push = magnitude * grad[p, k]
            if shared:
                on_i[a, k] += push * share_i[p]
                on_j[b, k] += push * share_j[p]
            else:
                on_i[a, k] += push
                on_j[b, k] += push
    repulsion = on_i - on_j
    if shared:
        repulsion = 2.0 * repulsion
    return repulsion


# The float path's own function, compiled: one escape push for both paths.
_escape_push = _jit(fm.escape_push_floats)


@_jit
def _norm3(x, y, z):
    return np.sqrt((x * x + z * z) + y * y)  # row_norm's order


@_jit
def _clip_factor(x, y, z, limit):
    return min(1.0, limit / max(_norm3(x, y, z), 1e-12))  # apf._clip_norm's factor


@_jit
def steer(p, v, ff, att, rep, anchor, model, previous, measured, has_measured, floor,
          has_floor, active, stalled_s, left_s, sides, before, reversals, oscillating, dt,
          settings):
    """ApfPlanner._steer drone by drone, as apf._SmallSwarm.steer does it in floats: the same
    operations in the same order, so numpy's numbers. The escape and oscillation state
    (stalled_s ... oscillating, (N,)) and `previous` (N,3) are updated in place. settings:
    (local_min_speed, local_min_goal_distance, local_min_time, escape_hold, escape_gain,
    strong, decay, flips, damping, velocity_gain, max_speed, accel_step, floor_climb_gain,
    floor_climb_max, tracking_gain). Returns (velocity, pull (N,3), climbed, local_minimum)."""
    (min_speed, min_distance, min_time, hold, escape_gain, strong, decay, flips,
     damping, velocity_gain, max_speed, accel_step, climb_gain, climb_max, tracking) = settings
    n = p.shape[0]
    velocity = np.empty((n, 3))
    pull = np.zeros((n, 3))
    climbed = np.zeros(n, dtype=np.bool_)
    local_minimum = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        px, py, pz = p[i, 0], p[i, 1], p[i, 2]
        vx, vy, vz = v[i, 0], v[i, 1], v[i, 2]
        fx, fy, fz = ff[i, 0], ff[i, 1], ff[i, 2]
        ax, ay, az = att[i, 0], att[i, 1], att[i, 2]
        force_x, force_y, force_z = ax + rep[i, 0], ay + rep[i, 1], az + rep[i, 2]
        # _update_escape
        slow = _norm3(vx - fx, vy - fy, vz - fz) < min_speed
        away = _norm3(px - anchor[i, 0], py - anchor[i, 1], pz - anchor[i, 2]) > min_distance
        stalled = active[i] and slow and away and left_s[i] <= 0
        stalled_s[i] = stalled_s[i] + dt if stalled else 0.0
        trigger = stalled_s[i] >= min_time
        left_s[i] = hold if trigger else max(left_s[i] - dt, 0.0)
        if trigger:
            stalled_s[i] = 0.0
        if not away:
            sides[i] = 1.0
        elif trigger and before[i]:
            sides[i] = -sides[i]
        before[i] = (before[i] or trigger) and away
        escaping = active[i] and left_s[i] > 0
        local_minimum[i] = escaping
        if escape_gain > 0 and escaping:  # not escaping adds zeros (see _steer)
            ex, ey, ez = _escape_push(ax, ay, az, 1.0 * sides[i], escape_gain)
            force_x, force_y, force_z = force_x + ex, force_y + ey, force_z + ez
        # _update_oscillation
        significant = _norm3(force_x, force_y, force_z) > strong
        qx, qy, qz = previous[i, 0], previous[i, 1], previous[i, 2]
        dot = (force_x * qx + force_z * qz) + force_y * qy
        counted = reversals[i] * decay + (1.0 if dot < 0.0 else 0.0)
        reversals[i] = counted if active[i] and significant else reversals[i] * decay
        if significant:
            previous[i, 0], previous[i, 1], previous[i, 2] = force_x, force_y, force_z
        threshold = 0.5 * flips if oscillating[i] else flips
        oscillating[i] = active[i] and reversals[i] >= threshold
        gain = velocity_gain * (damping if oscillating[i] else 1.0)
        dx, dy, dz = fx + gain * force_x, fy + gain * force_y, fz + gain * force_z
        factor = _clip_factor(dx, dy, dz, max_speed)
        dx, dy, dz = dx * factor, dy * factor, dz * factor
        cx, cy, cz = dx - vx, dy - vy, dz - vz
        factor = _clip_factor(cx, cy, cz, accel_step)
        wx, wy, wz = vx + cx * factor, vy + cy * factor, vz + cz * factor
        if has_floor:
            climb = min(climb_gain * (floor[i] - pz), climb_max)
            if active[i] and climb > 0 and climb > wz:
                wz = climb
                climbed[i] = True
        if active[i]:
            pull[i, 0] = tracking * ((model[i, 0] + wx * dt) - px)
            pull[i, 1] = tracking * ((model[i, 1] + wy * dt) - py)
            pull[i, 2] = tracking * ((model[i, 2] + wz * dt) - pz)
        elif has_measured:
            wx, wy, wz = measured[i, 0], measured[i, 1], measured[i, 2]
        else:
            wx, wy, wz = 0.0, 0.0, 0.0
        velocity[i, 0], velocity[i, 1], velocity[i, 2] = wx, wy, wz
    return velocity, pull, climbed, local_minimum


@_jit
def settle(p, v, model, aimed, uncapped, pull, climbed, active, floor, has_floor, dt,
           max_speed, max_lead):
    """ApfPlanner._settle drone by drone, as apf._SmallSwarm.settle does it in floats.
    Returns (velocity, acceleration, the new modelled points (N,3), overridden (N,))."""
    n = p.shape[0]
    velocity = np.zeros((n, 3))
    acceleration = np.zeros((n, 3))
    new_model = model.copy()
    overridden = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        changed = (aimed[i, 0] != uncapped[i, 0] or aimed[i, 1] != uncapped[i, 1]
                   or aimed[i, 2] != uncapped[i, 2])
        flagged = active[i] and (climbed[i] or changed)
        wx, wy, wz = 0.0, 0.0, 0.0
        if active[i]:
            lx = aimed[i, 0] - pull[i, 0]
            ly = aimed[i, 1] - pull[i, 1]
            lz = aimed[i, 2] - pull[i, 2]
            factor = _clip_factor(lx, ly, lz, max_speed)
            wx, wy, wz = lx * factor, ly * factor, lz * factor
        if has_floor and model[i, 2] + wz * dt < floor[i] and wz < 0:
            wz = 0.0
            flagged = flagged or active[i]
        overridden[i] = flagged
        velocity[i, 0], velocity[i, 1], velocity[i, 2] = wx, wy, wz
        if active[i]:
            acceleration[i, 0] = (wx - v[i, 0]) / dt
            acceleration[i, 1] = (wy - v[i, 1]) / dt
            acceleration[i, 2] = (wz - v[i, 2]) / dt
            ex = (model[i, 0] + wx * dt) - p[i, 0]
            ey = (model[i, 1] + wy * dt) - p[i, 1]
            ez = (model[i, 2] + wz * dt) - p[i, 2]
            factor = _clip_factor(ex, ey, ez, max_lead)
            new_model[i, 0] = p[i, 0] + ex * factor
            new_model[i, 1] = p[i, 1] + ey * factor
            new_model[i, 2] = p[i, 2] + ez * factor
    return velocity, acceleration, new_model, overridden
