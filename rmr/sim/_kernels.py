"""Compiled per-robot kernels of the control step (numba, `cache=True`).

The avoidance law of avoidance.py, written as one loop over the robots
instead of about a hundred fleet-wide numpy calls: at PiBot's 60 Hz
control rate the numpy version spends 1.5-2 ms per step in call overhead
whatever the fleet size. Row i reads only robot i's own readings (its
slice of the neighbour, edge and obstacle lists), exactly as the numpy
reference (`Avoidance.free_distance`, `in_sector`) does; a test checks
the two agree.

Without numba the same functions run as plain Python (slow, same
results).
"""

from __future__ import annotations

import math

import numpy as np

try:
    from numba import njit
except ImportError:                                   # pragma: no cover
    def njit(*args, **kwargs):
        if args and callable(args[0]):
            return args[0]
        return lambda f: f

_PI = math.pi
_TAU = 2.0 * math.pi


@njit(cache=True, inline="always")
def _wrap(a):
    # (a + pi) % (2 pi) - pi, with Python's (and numpy's) modulo sign rule
    r = (a + _PI) % _TAU
    if r < 0:
        r += _TAU
    return r - _PI


@njit(cache=True)
def csr(owner, n):
    """start[i]:start[i+1] indexes the rows of `owner == i` in `order`."""
    start = np.zeros(n + 1, dtype=np.int64)
    for k in range(len(owner)):
        start[owner[k] + 1] += 1
    for i in range(n):
        start[i + 1] += start[i]
    fill = start[:-1].copy()
    order = np.empty(len(owner), dtype=np.int64)
    for k in range(len(owner)):
        o = owner[k]
        order[fill[o]] = k
        fill[o] += 1
    return start, order


@njit(cache=True, inline="always")
def _sweep(ax, ay, bx, by, W):
    """Scalar _sweep_to_segment (avoidance.py)."""
    out = math.inf
    if ax > 0 and abs(ay) < W:
        out = min(out, max(0.0, ax - math.sqrt(max(0.0, W * W - ay * ay))))
    if bx > 0 and abs(by) < W:
        out = min(out, max(0.0, bx - math.sqrt(max(0.0, W * W - by * by))))
    ex = bx - ax
    ey = by - ay
    length = math.hypot(ex, ey)
    ln = max(length, 1e-12)
    nx = -ey / ln
    ny = ex / ln
    g0 = -(nx * ax + ny * ay)
    if g0 < 0:
        nx = -nx
        g0 = -g0
    if nx < -1e-12 and length > 1e-9:
        t = (g0 - W) / -nx if g0 > W else 0.0
        lam = ((t - ax) * ex + (0.0 - ay) * ey) / max(length * length, 1e-18)
        if lam >= 0 and lam <= 1:
            out = min(out, t)
    return out


@njit(cache=True, inline="always")
def _free(i, c, s, cap, nbs, nbo, nf, nl, eds, edo, eax, eay, ebx, eby, W, Wo):
    """How far robot i can move along the body-frame heading whose cosine
    and sine are c, s (at most cap)."""
    free = cap
    lim = (cap + W) * (cap + W)
    for q in range(nbs[i], nbs[i + 1]):
        k = nbo[q]
        f = nf[k]
        l = nl[k]
        if f * f + l * l < lim:
            fr = f * c + l * s
            lat = -f * s + l * c
            if fr > 0 and abs(lat) < W:
                d = max(0.0, fr - math.sqrt(max(0.0, W * W - lat * lat)))
                if d < free:
                    free = d
    for q in range(eds[i], eds[i + 1]):
        k = edo[q]
        ax = eax[k] * c + eay[k] * s
        ay = -eax[k] * s + eay[k] * c
        bx = ebx[k] * c + eby[k] * s
        by = -ebx[k] * s + eby[k] * c
        d = _sweep(ax, ay, bx, by, Wo)
        if d < free:
            free = d
    return min(free, cap)


@njit(cache=True)
def free_many(rows, rel, cap, n, nb_robot, nf, nl, ed_robot, eax, eay, ebx, eby, W, Wo):
    """free[a, k] for robot rows[a] along rel[a, k] (the kernel version of
    Avoidance.free_distance)."""
    nbs, nbo = csr(nb_robot, n)
    eds, edo = csr(ed_robot, n)
    out = np.empty(rel.shape)
    for a in range(len(rows)):
        for k in range(rel.shape[1]):
            out[a, k] = _free(rows[a], math.cos(rel[a, k]), math.sin(rel[a, k]), cap,
                              nbs, nbo, nf, nl, eds, edo, eax, eay, ebx, eby, W, Wo)
    return out


@njit(cache=True, inline="always")
def _score(free, off, rel, yielding, turn_cost, right_bonus, max_detour):
    """A candidate heading's progress score (Avoidance._choose)."""
    if abs(off) > max_detour + 1e-9 and not yielding:
        return -math.inf
    gain = 1.0 if yielding else math.cos(off)
    sc = gain * free - turn_cost * abs(rel)
    if off < -1e-9:
        sc += right_bonus
    return sc


@njit(cache=True)
def control(time, pose, goal, active, cap, has_cap, u,
            nb_robot, nf, nl, ed_robot, eax, eay, ebx, eby, ob_robot, of, ol,
            mode, heading, wait_until, waits, yield_until, offsets,
            R, margin, omargin, vmax, wmax,
            fov_half, fov_depth, lookahead, slow_distance, turn_cost, right_bonus,
            hysteresis, turn_gain, drive_cone, max_detour, waits_before_yield, yield_time,
            back_lo, back_hi, backoff_speed, min_progress):
    """Avoidance.control for the whole fleet in one pass; updates the state
    arrays in place, returns (v, w, stops)."""
    n = pose.shape[0]
    nbs, nbo = csr(nb_robot, n)
    eds, edo = csr(ed_robot, n)
    obs, obo = csr(ob_robot, n)
    W = 2 * R + margin
    Wo = R + omargin
    K = len(offsets)
    v = np.zeros(n)
    w = np.zeros(n)
    stops = 0
    rel = np.empty(K + 1)
    off = np.empty(K + 1)
    frees = np.empty(K + 1)
    done = np.zeros(K + 1, dtype=np.bool_)
    co = np.cos(offsets)
    so = np.sin(offsets)
    for i in range(n):
        if not active[i]:
            mode[i] = 0
            heading[i] = np.nan
            waits[i] = 0
            continue
        x = pose[i, 0]
        y = pose[i, 1]
        th = pose[i, 2]
        if mode[i] == 1 and time >= wait_until[i]:
            mode[i] = 0
        if mode[i] == 0:
            gh = math.atan2(goal[i, 1] - y, goal[i, 0] - x)
            goal_rel = _wrap(gh - th)
            keep = gh if math.isnan(heading[i]) else heading[i]
            keep_rel = _wrap(keep - th)
            cg = math.cos(goal_rel)
            sg = math.sin(goal_rel)
            q0 = _free(i, cg, sg, lookahead, nbs, nbo, nf, nl, eds, edo,
                       eax, eay, ebx, eby, W, Wo)
            ahead = _free(i, 1.0, 0.0, lookahead, nbs, nbo, nf, nl, eds, edo,
                          eax, eay, ebx, eby, W, Wo)
            have = False
            chosen = goal_rel
            progress = q0 - turn_cost * abs(goal_rel)
            yielding = time < yield_until[i]
            if q0 < lookahead or yielding:
                keep_off = _wrap(keep - gh)
                for k in range(K):
                    rel[k] = _wrap(goal_rel + offsets[k])
                    off[k] = offsets[k]
                rel[K] = _wrap(keep_rel)
                off[K] = keep_off
                # the kept heading first, then the candidates in order; a
                # candidate whose best possible score (free = lookahead)
                # cannot beat the best so far is not measured (the same
                # argmax: scores only fall as free distance falls)
                have = True
                fr = _free(i, math.cos(rel[K]), math.sin(rel[K]), lookahead, nbs, nbo, nf, nl,
                           eds, edo, eax, eay, ebx, eby, W, Wo)
                kept = _score(fr, off[K], rel[K], yielding, turn_cost, right_bonus, max_detour)
                best = -math.inf
                kbest = 0
                for k in range(K):
                    done[k] = False
                    gain = 1.0 if yielding else co[k]
                    sc = _score(lookahead if gain > 0 else 0.0, off[k], rel[k], yielding,
                                turn_cost, right_bonus, max_detour)
                    if sc <= best:
                        continue
                    fr = _free(i, cg * co[k] - sg * so[k], sg * co[k] + cg * so[k], lookahead,
                               nbs, nbo, nf, nl, eds, edo, eax, eay, ebx, eby, W, Wo)
                    frees[k] = fr
                    done[k] = True
                    sc = _score(fr, off[k], rel[k], yielding, turn_cost, right_bonus, max_detour)
                    if sc > best:
                        best = sc
                        kbest = k
                if kept > best:
                    best = kept
                    kbest = K
                if best > kept + hysteresis:
                    chosen = rel[kbest]
                    progress = best
                else:
                    chosen = rel[K]
                    progress = kept
            heading[i] = _wrap(th + chosen)
            err = chosen
            wr = min(max(turn_gain * err, -wmax), wmax)
            ce = min(max(math.cos(err), 0.0), 1.0)
            vr = vmax * ce * ce
            if abs(err) > drive_cone:
                vr = 0.0
            vr = min(vr, vmax * min(max(ahead / slow_distance, 0.0), 1.0))
            if ahead < fov_depth:
                danger = False
                for q in range(nbs[i], nbs[i + 1]):
                    k = nbo[q]
                    d = math.hypot(nf[k], nl[k])
                    bearing = abs(math.atan2(nl[k], nf[k]))
                    widen = math.asin(min(max(R / max(d, 1e-9), 0.0), 1.0))
                    if d - 2 * R <= fov_depth and bearing <= fov_half + widen:
                        danger = True
                        break
                if not danger:
                    for q in range(obs[i], obs[i + 1]):
                        k = obo[q]
                        d = math.hypot(of[k], ol[k])
                        bearing = abs(math.atan2(ol[k], of[k]))
                        if d - R <= fov_depth and bearing <= fov_half:
                            danger = True
                            break
                if danger:
                    vr = 0.0
                    stops += 1
            if ahead < omargin:
                vr = 0.0
            stuck = progress <= min_progress or (vr <= 0 and abs(err) <= drive_cone)
            if stuck:
                vr = 0.0
                best = -math.inf
                hbest = 0.0
                for k in range(K):
                    r2 = _wrap(goal_rel + offsets[k])
                    if have and done[k]:        # measured above
                        fr = frees[k]
                    else:
                        fr = _free(i, cg * co[k] - sg * so[k], sg * co[k] + cg * so[k],
                                   lookahead, nbs, nbo, nf, nl, eds, edo,
                                   eax, eay, ebx, eby, W, Wo)
                    sc = fr - turn_cost * abs(r2)
                    if offsets[k] < 0:
                        sc += right_bonus
                    if sc > best:
                        best = sc
                        hbest = r2
                heading[i] = _wrap(th + hbest)
                mode[i] = 1
                waits[i] += 1
                wait_until[i] = time + (back_lo + (back_hi - back_lo) * u[i])
                if waits[i] >= waits_before_yield:
                    yield_until[i] = wait_until[i] + yield_time
                    waits[i] = 0
            elif vr > 0:
                waits[i] = 0
            v[i] = vr
            w[i] = wr
        if mode[i] == 1:
            err = _wrap(heading[i] - th)
            w[i] = min(max(turn_gain * err, -wmax), wmax)
            if backoff_speed > 0:
                back = _free(i, -1.0, 0.0, 1.0, nbs, nbo, nf, nl, eds, edo,
                             eax, eay, ebx, eby, W, Wo)
                if back >= omargin:
                    v[i] = -backoff_speed * vmax
        if has_cap and cap[i] < v[i]:
            v[i] = cap[i]
    return v, w, stops


@njit(cache=True)
def navigate(pos, target, from_pt, final, active, last, best_left, progress_at, time,
             waypoint_tol, arrive_tol, replan_dist, use_offpath):
    """The navigator's per-tick tests in one pass: code[i] = 1 waypoint
    reached, 2 arrived, 3 pushed off its path segment (else 0); best_left /
    progress_at updated (2 cm of progress); the speed cap near the goal."""
    n = pos.shape[0]
    code = np.zeros(n, dtype=np.int8)
    cap = np.empty(n)
    for i in range(n):
        x = pos[i, 0]
        y = pos[i, 1]
        df = math.hypot(final[i, 0] - x, final[i, 1] - y)
        cap[i] = max(0.02, 1.5 * df)
        if df < best_left[i] - 0.02:
            best_left[i] = df
            progress_at[i] = time
        if not active[i]:
            continue
        if not last[i] and math.hypot(target[i, 0] - x, target[i, 1] - y) < waypoint_tol:
            code[i] = 1
        if df < arrive_tol:
            code[i] = 2
            continue
        if use_offpath and code[i] == 0:
            ax = from_pt[i, 0]
            ay = from_pt[i, 1]
            ex = target[i, 0] - ax
            ey = target[i, 1] - ay
            l2 = max(ex * ex + ey * ey, 1e-12)
            t = min(max(((x - ax) * ex + (y - ay) * ey) / l2, 0.0), 1.0)
            if math.hypot(x - (ax + t * ex), y - (ay + t * ey)) > replan_dist:
                code[i] = 3
    return code, cap


@njit(cache=True)
def press(parked, nb_robot, nf, nl, last_near, press_t, press_agit, dt, close, need_t, need_agit):
    """Parked robots: time a close neighbour has been pressing and how much
    it moved meanwhile (GiveWay); True where the robot should give way."""
    n = len(parked)
    near = np.full(n, np.inf)
    for k in range(len(nb_robot)):
        i = nb_robot[k]
        if parked[i]:
            d = math.hypot(nf[k], nl[k])
            if d < near[i]:
                near[i] = d
    out = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        if not parked[i]:
            continue
        moved = 0.0
        if near[i] < math.inf and last_near[i] < math.inf:
            moved = min(abs(near[i] - last_near[i]), 0.05)
        last_near[i] = near[i]
        if near[i] < close:
            press_t[i] += dt
            press_agit[i] += moved
            out[i] = press_t[i] >= need_t and press_agit[i] >= need_agit
        else:
            press_t[i] = max(0.0, press_t[i] - dt)
            if press_t[i] <= 0:
                press_agit[i] = 0.0
    return out


@njit(cache=True)
def verlet_moved(x, y, x0, y0, half2):
    """Some robot moved more than sqrt(half2) since the list was built."""
    for i in range(len(x)):
        dx = x[i] - x0[i]
        dy = y[i] - y0[i]
        if dx * dx + dy * dy > half2:
            return True
    return False


@njit(cache=True)
def neighbours(x, y, c, s, ui, uj, r):
    """The ordered pairs within r from the Verlet list's unordered pairs
    (ui, uj): first each kept pair (i, j), then the same pairs (j, i); the
    other's centre in the sensing robot's body frame (fwd, left)."""
    r2 = r * r
    keep = np.empty(len(ui), dtype=np.bool_)
    m = 0
    for k in range(len(ui)):
        dx = x[uj[k]] - x[ui[k]]
        dy = y[uj[k]] - y[ui[k]]
        keep[k] = dx * dx + dy * dy <= r2
        if keep[k]:
            m += 1
    I = np.empty(2 * m, dtype=np.intp)
    J = np.empty(2 * m, dtype=np.intp)
    F = np.empty(2 * m)
    L = np.empty(2 * m)
    q = 0
    for k in range(len(ui)):
        if not keep[k]:
            continue
        i = ui[k]
        j = uj[k]
        dx = x[j] - x[i]
        dy = y[j] - y[i]
        I[q] = i
        J[q] = j
        F[q] = dx * c[i] + dy * s[i]
        L[q] = -dx * s[i] + dy * c[i]
        I[m + q] = j
        J[m + q] = i
        F[m + q] = -dx * c[j] - dy * s[j]
        L[m + q] = dx * s[j] - dy * c[j]
        q += 1
    return I, J, F, L


@njit(cache=True)
def walls(x, y, c, s, w, h, rng):
    """The arena walls within range of each robot, wall by wall (x = 0,
    x = w, y = 0, y = h), robots in index order: the nearest point and the
    wall as an edge, in the body frame."""
    n = len(x)
    m = 0
    for i in range(n):
        m += (x[i] <= rng) + (w - x[i] <= rng) + (y[i] <= rng) + (h - y[i] <= rng)
    R = np.empty(m, dtype=np.intp)
    F = np.empty(m)
    L = np.empty(m)
    A = np.empty((m, 2))
    B = np.empty((m, 2))
    q = 0
    for wall in range(4):
        for i in range(n):
            if wall == 0:
                near, px, py, ax, ay, bx, by = x[i] <= rng, 0.0, y[i], 0.0, 0.0, 0.0, h
            elif wall == 1:
                near, px, py, ax, ay, bx, by = w - x[i] <= rng, w, y[i], w, 0.0, w, h
            elif wall == 2:
                near, px, py, ax, ay, bx, by = y[i] <= rng, x[i], 0.0, 0.0, 0.0, w, 0.0
            else:
                near, px, py, ax, ay, bx, by = h - y[i] <= rng, x[i], h, 0.0, h, w, h
            if not near:
                continue
            R[q] = i
            dx = px - x[i]
            dy = py - y[i]
            F[q] = dx * c[i] + dy * s[i]
            L[q] = -dx * s[i] + dy * c[i]
            dx = ax - x[i]
            dy = ay - y[i]
            A[q, 0] = dx * c[i] + dy * s[i]
            A[q, 1] = -dx * s[i] + dy * c[i]
            dx = bx - x[i]
            dy = by - y[i]
            B[q, 0] = dx * c[i] + dy * s[i]
            B[q, 1] = -dx * s[i] + dy * c[i]
            q += 1
    return R, F, L, A, B


@njit(cache=True)
def wheel_command(v, w, half, vmax, wheel):
    """World.command: scale (v, w) down together until no wheel exceeds vmax."""
    for i in range(len(v)):
        peak = max(abs(v[i] - w[i] * half), abs(v[i] + w[i] * half))
        scale = vmax / max(peak, 1e-12) if peak > vmax else 1.0
        wheel[i, 0] = v[i] * scale
        wheel[i, 1] = w[i] * scale


@njit(cache=True)
def body_velocities(vel, rows, robots, pose, wheel):
    """The batch API's velocity records from the wheel commands."""
    for k in range(len(rows)):
        i = robots[k]
        v = wheel[i, 0]
        th = pose[i, 2]
        vel[rows[k], 0] = v * math.cos(th)
        vel[rows[k], 1] = v * math.sin(th)
        vel[rows[k], 2] = wheel[i, 1]


@njit(cache=True)
def poses_from_records(rec, rows, robots, pose):
    """Robot poses from the batch API's [angle, x, y] records."""
    for k in range(len(rows)):
        i = robots[k]
        pose[i, 0] = rec[rows[k], 1]
        pose[i, 1] = rec[rows[k], 2]
        pose[i, 2] = rec[rows[k], 0]


@njit(cache=True)
def sense_poses(pose, noise_xy, noise_th):
    """True positions, cos and sin of the true headings, and the sensed
    poses (true pose plus the drawn noise; empty noise arrays: none)."""
    n = pose.shape[0]
    x = np.empty(n)
    y = np.empty(n)
    c = np.empty(n)
    s = np.empty(n)
    sensed = np.empty((n, 3))
    for i in range(n):
        th = _wrap(pose[i, 2])
        x[i] = pose[i, 0]
        y[i] = pose[i, 1]
        c[i] = math.cos(th)
        s[i] = math.sin(th)
        sensed[i, 0] = x[i]
        sensed[i, 1] = y[i]
        sensed[i, 2] = th
        if len(noise_xy):
            sensed[i, 0] += noise_xy[i, 0]
            sensed[i, 1] += noise_xy[i, 1]
        if len(noise_th):
            sensed[i, 2] = _wrap(th + noise_th[i])
    return x, y, c, s, sensed


@njit(cache=True)
def nearest_slot(holder, pref, ij, pts, ci, cj, rings, px, py):
    """The free preferred slot nearest to (px, py) among those within
    `rings` lattice steps of (ci, cj); the lowest index of equal ones; -1:
    none."""
    best = -1
    best_d = math.inf
    for k in range(len(holder)):
        if holder[k] >= 0 or not pref[k]:
            continue
        if abs(ij[k, 0] - ci) > rings or abs(ij[k, 1] - cj) > rings:
            continue
        d = math.hypot(pts[k, 0] - px, pts[k, 1] - py)
        if d < best_d:
            best, best_d = k, d
    return best
