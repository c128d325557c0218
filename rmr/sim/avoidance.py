"""Field-of-view collision avoidance, thesis §3.4.5, made safe and live.

The thesis: a field of view given by orientation, angle and depth; "stop
if dangerous": when another robot or an obstacle is inside it the robot
stops at once, then turns to another direction and continues.

What this module adds, and why (docs/simulation.md has the argument):

* Body guard (safety). Forward motion is refused whenever a neighbour's
  centre lies in the strip the robot's body would sweep next: ahead of it
  (0 < fwd < 2R + margin) and within |left| < 2R + margin (an obstacle
  point: R + margin). Two discs only get closer when one moves towards the
  other, and each robot refuses exactly that, so with a margin above the
  distance two robots cover in one control period no two robots touch.
  Reversing (back-off) is guarded the same way by the strip behind.
* Turning to the freest direction (the "turn" of stop-and-turn). For
  candidate headings around the goal direction the robot measures the free
  distance along each (how far its body could sweep before touching a
  sensed neighbour or obstacle, up to `lookahead`) and steers to the one
  that makes most progress towards the goal: cos(offset) x free distance,
  less a small cost per radian of turning. Headings within 90° of the goal
  only, until the robot has had to back off `waits_before_yield` times in
  a row (then it may yield, turning away from its goal).
* Right-hand rule: right (clockwise) deviations get a small bonus, so two
  robots meeting head-on both pass on the right instead of mirroring each
  other; in crowds it makes them circulate one way.
* Hysteresis: the heading being followed is kept unless another one is
  better by `hysteresis` metres of progress, so robots do not dither.
* Back-off: when no heading makes progress the robot waits a random
  0.1-0.6 s, reversing slowly while the strip behind it is free; this
  breaks symmetric standoffs and thins the front of a jam.

The thesis' sector is kept as the stop trigger: an object inside it and in
the robot's path (free distance along the current heading below the
sector depth) stops the robot, which then turns to the chosen heading.

Only the robot's own sensed pose, its goal, and its neighbours' and
obstacles' relative positions (body frame) enter a robot's decision; the
fleet is processed as arrays, but row i reads only robot i's readings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rmr.sim import _kernels
from rmr.sim.sensing import SensorReadings, wrap_angle

DRIVE, WAIT = 0, 1


@dataclass(frozen=True, slots=True)
class FieldOfView:
    angle: float = math.radians(100)   # full opening angle, rad
    depth: float = 0.03                # m, from the robot's edge to the other's edge


@dataclass(frozen=True, slots=True)
class AvoidanceParams:
    fov: FieldOfView = FieldOfView()
    margin: float = 0.015         # m, added to the body guard (> 2 v_max / control rate)
    obstacle_margin: float = 0.004  # m, the same for obstacles (> v_max / control rate):
                                    # obstacles do not move, and planned paths keep only R
    lookahead: float = 0.25       # m, free distance that counts as fully free
    slow_distance: float = 0.10   # m: below this much free distance ahead, slow down
    turn_cost: float = 0.02       # m of progress one radian of turning is worth
    right_bonus: float = 0.01     # m of progress a right-hand deviation is worth
    hysteresis: float = 0.02      # m of progress needed to switch headings
    turn_gain: float = 4.0        # rad/s per rad of heading error
    drive_cone: float = 0.5       # rad: turn in place above this heading error
    step_deg: float = 15.0        # spacing of candidate headings
    max_detour: float = math.radians(90)   # detours turn at most this far from the goal ...
    waits_before_yield: int = 3            # ... until this many back-offs in a row:
    yield_time: float = 3.0                # then it gives way (heads for free space) this long
    backoff: tuple[float, float] = (0.05, 0.3)  # s, random wait when no heading is free
    backoff_speed: float = 0.3    # of max_speed, reversing while waiting (0: stand)
    min_progress: float = 0.01    # m: a heading making less counts as blocked


def _offsets(step_deg: float) -> np.ndarray:
    out, k = [0.0], 1
    while k * step_deg < 180.0:
        out += [-k * step_deg, k * step_deg]
        k += 1
    return np.radians(np.array(out))


def _rotate(f, l, c, s):
    """Body-frame point (f, l) in the frame of a heading phi from the body's,
    given c = cos(phi), s = sin(phi)."""
    return f * c + l * s, -f * s + l * c


def _sweep_to_segment(ax, ay, bx, by, W):
    """Distance a disc of radius W at the origin moves along +x before it
    touches segment AB (inf if it never does; 0 if it is touching and
    moving closer)."""
    out = np.full(np.broadcast(ax, bx).shape, np.inf)
    for px, py in ((ax, ay), (bx, by)):               # the end points
        hit = (px > 0) & (np.abs(py) < W)
        d = np.maximum(0.0, px - np.sqrt(np.maximum(0.0, W * W - py * py)))
        out = np.where(hit, np.minimum(out, d), out)
    ex, ey = bx - ax, by - ay                          # the inside of the edge
    length = np.hypot(ex, ey)
    nx, ny = -ey / np.maximum(length, 1e-12), ex / np.maximum(length, 1e-12)
    g0 = -(nx * ax + ny * ay)                          # signed distance of the origin
    flip = g0 < 0
    nx, g0 = np.where(flip, -nx, nx), np.abs(g0)
    approach = nx < -1e-12                             # moving towards the line
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = np.where(g0 > W, (g0 - W) / -nx, 0.0)
        lam = ((t - ax) * ex + (0.0 - ay) * ey) / np.maximum(length * length, 1e-18)
    inside = approach & (lam >= 0) & (lam <= 1) & (length > 1e-9)   # a point has no inside
    return np.where(inside, np.minimum(out, t), out)


class Avoidance:
    """Per-robot avoidance state for a fleet of n robots, and the control law."""

    def __init__(self, n: int, radius: float, max_speed: float, max_turn_rate: float,
                 params: AvoidanceParams = AvoidanceParams(), seed: int = 0,
                 control_rate: float = 60.0):
        self.n = n
        # the safety argument needs margins above what one control period moves
        step = max_speed / control_rate
        self.margin = max(params.margin, 2.5 * step)
        self.obstacle_margin = max(params.obstacle_margin, 1.25 * step)
        self.R = radius
        self.vmax = max_speed
        self.wmax = max_turn_rate
        self.p = params
        self.mode = np.zeros(n, dtype=np.int8)
        self.heading = np.full(n, np.nan)       # arena-frame heading being followed
        self.wait_until = np.zeros(n)
        self.waits = np.zeros(n, dtype=np.int64)  # back-offs in a row
        self.yield_until = np.zeros(n)            # giving way: heading for free space
        self.offsets = _offsets(params.step_deg)
        self.rng = np.random.default_rng(seed)
        self.stops = 0                            # sector or guard stops
        self._nocap = np.full(n, np.inf)

    # ------------------------------------------------------------ geometry

    def free_distance(self, r: SensorReadings, rows: np.ndarray, rel: np.ndarray,
                      cap: float) -> np.ndarray:
        """free[a, k]: how far robot rows[a] could move along body-frame
        heading rel[a, k] before its disc, inflated by the margin, touches a
        sensed neighbour's disc or an obstacle/wall edge; at most `cap`."""
        R, m, mo = self.R, self.margin, self.obstacle_margin
        A, K = rel.shape
        free = np.full(A * K, cap)
        pos = np.full(self.n, -1, dtype=np.int64)
        pos[rows] = np.arange(A)
        kk = np.arange(K)[None, :]
        cos, sin = np.cos(rel), np.sin(rel)             # once per robot, not per reading
        if len(r.nb_robot):
            a = pos[r.nb_robot]
            W = 2 * R + m
            near = (a >= 0) & (r.nb_fwd ** 2 + r.nb_left ** 2 < (cap + W) ** 2)
            if near.any():
                a = a[near]
                f, lat = _rotate(r.nb_fwd[near, None], r.nb_left[near, None], cos[a], sin[a])
                hit = (f > 0) & (np.abs(lat) < W)
                dist = np.maximum(0.0, f - np.sqrt(np.maximum(0.0, W * W - lat * lat)))
                np.minimum.at(free, (a[:, None] * K + kk)[hit], dist[hit])
        if len(r.ed_robot):
            a = pos[r.ed_robot]
            sel = a >= 0
            if sel.any():
                a = a[sel]
                c, sn = cos[a], sin[a]
                ax, ay = _rotate(r.ed_a[sel, 0, None], r.ed_a[sel, 1, None], c, sn)
                bx, by = _rotate(r.ed_b[sel, 0, None], r.ed_b[sel, 1, None], c, sn)
                dist = _sweep_to_segment(ax, ay, bx, by, R + mo)
                hit = np.isfinite(dist)
                np.minimum.at(free, (a[:, None] * K + kk)[hit], dist[hit])
        return np.minimum(free, cap).reshape(A, K)

    def in_sector(self, r: SensorReadings) -> np.ndarray:
        """Thesis §3.4.5: another robot or obstacle inside the field of view."""
        R, fov = self.R, self.p.fov
        half = fov.angle / 2
        seen = np.zeros(self.n, dtype=bool)
        if len(r.nb_robot):
            d = np.hypot(r.nb_fwd, r.nb_left)
            bearing = np.abs(np.arctan2(r.nb_left, r.nb_fwd))
            widen = np.arcsin(np.clip(R / np.maximum(d, 1e-9), 0.0, 1.0))
            hit = (d - 2 * R <= fov.depth) & (bearing <= half + widen)
            seen[r.nb_robot[hit]] = True
        if len(r.ob_robot):
            d = np.hypot(r.ob_fwd, r.ob_left)
            bearing = np.abs(np.arctan2(r.ob_left, r.ob_fwd))
            hit = (d - R <= fov.depth) & (bearing <= half)
            seen[r.ob_robot[hit]] = True
        return seen

    def guard(self, r: SensorReadings, rows: np.ndarray, backwards: bool = False) -> np.ndarray:
        """Moving (forwards, or backwards) would sweep into something: the
        free distance along that direction is below the margin."""
        rel = np.full((len(rows), 1), np.pi if backwards else 0.0)
        return self.free_distance(r, rows, rel, 1.0)[:, 0] < self.obstacle_margin

    # ------------------------------------------------------------ control

    def _choose(self, r, rows, goal_rel, keep_rel, keep_off):
        """Best heading (body frame) and its progress score for robots rows,
        among the candidates around the goal and the heading being kept."""
        p = self.p
        A = len(rows)
        rel = np.concatenate([goal_rel[:, None] + self.offsets[None, :], keep_rel[:, None]], axis=1)
        rel = wrap_angle(rel)
        off = np.concatenate([np.broadcast_to(self.offsets, (A, len(self.offsets))),
                              keep_off[:, None]], axis=1)
        free = self.free_distance(r, rows, rel, p.lookahead)
        yielding = (r.time < self.yield_until[rows])[:, None]
        # a yielding robot heads for free space, whatever its goal
        gain = np.where(yielding, 1.0, np.cos(off))
        score = gain * free - p.turn_cost * np.abs(rel) + p.right_bonus * (off < -1e-9)
        score[(np.abs(off) > p.max_detour + 1e-9) & ~yielding] = -np.inf
        kbest = np.argmax(score, axis=1)
        best = score[np.arange(A), kbest]
        kept = score[:, -1]
        switch = best > kept + p.hysteresis
        return (np.where(switch, rel[np.arange(A), kbest], rel[:, -1]),
                np.where(switch, best, kept))

    def control(self, r: SensorReadings, goal: np.ndarray, active: np.ndarray,
                speed_cap: np.ndarray | None = None, dt: float = 1 / 60):
        """Wheel command (v, w) for every robot steering to goal[i] (arena
        frame) while active[i]; inactive robots stand still. Runs the
        compiled kernel (_kernels.control: one loop over the robots, the
        same law as `control_numpy`)."""
        p = self.p
        lo, hi = p.backoff
        has_cap = speed_cap is not None
        v, w, stops = _kernels.control(
            float(r.time), r.pose, np.ascontiguousarray(goal, dtype=float),
            np.ascontiguousarray(active, dtype=np.bool_),
            speed_cap if has_cap else self._nocap, has_cap, self.rng.random(self.n),
            r.nb_robot, r.nb_fwd, r.nb_left, r.ed_robot,
            np.ascontiguousarray(r.ed_a[:, 0]), np.ascontiguousarray(r.ed_a[:, 1]),
            np.ascontiguousarray(r.ed_b[:, 0]), np.ascontiguousarray(r.ed_b[:, 1]),
            r.ob_robot, r.ob_fwd, r.ob_left,
            self.mode, self.heading, self.wait_until, self.waits, self.yield_until, self.offsets,
            self.R, self.margin, self.obstacle_margin, self.vmax, self.wmax,
            p.fov.angle / 2, p.fov.depth, p.lookahead, p.slow_distance, p.turn_cost,
            p.right_bonus, p.hysteresis, p.turn_gain, p.drive_cone, p.max_detour,
            p.waits_before_yield, p.yield_time, lo, hi, p.backoff_speed, p.min_progress)
        self.stops += int(stops)
        return v, w

    def control_numpy(self, r: SensorReadings, goal: np.ndarray, active: np.ndarray,
                      speed_cap: np.ndarray | None = None, dt: float = 1 / 60):
        """The same law as fleet-wide numpy operations (the reference the
        kernel is tested against)."""
        n, p = self.n, self.p
        x, y, th = r.pose[:, 0], r.pose[:, 1], r.pose[:, 2]
        goal_heading = np.arctan2(goal[:, 1] - y, goal[:, 0] - x)
        v = np.zeros(n)
        w = np.zeros(n)
        self.mode[~active] = DRIVE
        self.heading[~active] = np.nan
        self.waits[~active] = 0
        waiting = active & (self.mode == WAIT)
        done_waiting = waiting & (r.time >= self.wait_until)
        self.mode[done_waiting] = DRIVE
        rows = np.nonzero(active & (self.mode == DRIVE))[0]

        if len(rows):
            goal_rel = wrap_angle(goal_heading[rows] - th[rows])
            keep = np.where(np.isnan(self.heading[rows]), goal_heading[rows], self.heading[rows])
            keep_rel = wrap_angle(keep - th[rows])
            # first the straight way: goal heading and current heading only
            quick = self.free_distance(r, rows, np.column_stack([goal_rel, np.zeros(len(rows))]),
                                       p.lookahead)
            chosen_rel = goal_rel.copy()
            progress = quick[:, 0] - p.turn_cost * np.abs(goal_rel)
            ahead = quick[:, 1]
            # the rest choose among all candidate headings
            hard = np.nonzero((quick[:, 0] < p.lookahead) | (r.time < self.yield_until[rows]))[0]
            if len(hard):
                chosen_rel[hard], progress[hard] = self._choose(
                    r, rows[hard], goal_rel[hard], keep_rel[hard],
                    wrap_angle(keep[hard] - goal_heading[rows[hard]]))

            heading = wrap_angle(th[rows] + chosen_rel)
            self.heading[rows] = heading
            err = chosen_rel
            wr = np.clip(p.turn_gain * err, -self.wmax, self.wmax)
            vr = self.vmax * np.clip(np.cos(err), 0.0, 1.0) ** 2
            vr[np.abs(err) > p.drive_cone] = 0.0
            vr = np.minimum(vr, self.vmax * np.clip(ahead / p.slow_distance, 0.0, 1.0))
            # stop if dangerous (thesis): something in the sector and in the path
            danger = self.in_sector(r)[rows] & (ahead < p.fov.depth)
            vr[danger] = 0.0
            vr[ahead < self.obstacle_margin] = 0.0    # the body guard (margins are in free)
            self.stops += int(danger.sum())
            # stuck: nothing makes progress, or aligned with the chosen heading
            # and still unable to move
            stuck = (progress <= p.min_progress) | ((vr <= 0) & (np.abs(err) <= p.drive_cone))
            vr[stuck] = 0.0
            self.waits[rows[~stuck & (vr > 0)]] = 0
            s_rows = rows[stuck]
            if len(s_rows):
                # while it waits, the robot turns towards its freest direction
                # (right first), ready to continue that way
                rel = wrap_angle(goal_rel[stuck][:, None] + self.offsets[None, :])
                free = self.free_distance(r, s_rows, rel, p.lookahead)
                escape = free - p.turn_cost * np.abs(rel) + p.right_bonus * (self.offsets < 0)
                kesc = np.argmax(escape, axis=1)
                self.heading[s_rows] = wrap_angle(th[s_rows] + rel[np.arange(len(s_rows)), kesc])
                self.mode[s_rows] = WAIT
                self.waits[s_rows] += 1
                lo, hi = p.backoff
                self.wait_until[s_rows] = r.time + self.rng.uniform(lo, hi, len(s_rows))
                give_way = s_rows[self.waits[s_rows] >= p.waits_before_yield]
                self.yield_until[give_way] = self.wait_until[give_way] + p.yield_time
                self.waits[give_way] = 0

            v[rows] = vr
            w[rows] = wr

        back = np.nonzero(active & (self.mode == WAIT))[0]
        if len(back):
            err = wrap_angle(self.heading[back] - th[back])
            w[back] = np.clip(p.turn_gain * err, -self.wmax, self.wmax)
        if p.backoff_speed > 0:
            if len(back):
                clear = ~self.guard(r, back, backwards=True)
                v[back[clear]] = -p.backoff_speed * self.vmax
        if speed_cap is not None:
            v = np.minimum(v, speed_cap)
        return v, w
