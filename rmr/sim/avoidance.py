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
  The thesis' sector alone cannot promise this: a neighbour beside the
  robot, outside a narrow sector, can still be grazed.
* Detour choice with a right-hand rule (liveness). After stopping, the
  robot turns to the free heading closest to its goal direction, trying
  right (clockwise) before left at each angle; "free" means the strip of
  length `depth` along that heading is empty. Two robots meeting head-on
  both turn right and pass like traffic, instead of mirroring each other.
* Commitment: a chosen detour heading is kept for `commit` metres so the
  robot does not swing straight back into the neighbour it just avoided.
* Randomised back-off: when no heading is free the robot waits a random
  0.1-0.6 s before choosing again, which breaks symmetric standoffs.

Only the robot's own sensed pose, its goal, and its neighbours' and
obstacles' relative positions (body frame) enter a robot's decision; the
fleet is processed as arrays, but row i reads only robot i's readings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rmr.sim.world import SensorReadings, wrap_angle

GO, DETOUR, WAIT = 0, 1, 2


@dataclass(frozen=True, slots=True)
class FieldOfView:
    angle: float = math.radians(100)   # full opening angle, rad
    depth: float = 0.12                # m, from the robot's edge to the other's edge


@dataclass(frozen=True, slots=True)
class AvoidanceParams:
    fov: FieldOfView = FieldOfView()
    margin: float = 0.02          # m, added to the body guard (> 2 v_max / control rate)
    commit: float = 0.10          # m driven along a chosen detour heading
    turn_gain: float = 4.0        # rad/s per rad of heading error
    drive_cone: float = 0.5       # rad: turn in place above this heading error
    step_deg: float = 15.0        # spacing of candidate headings
    backoff: tuple[float, float] = (0.1, 0.6)
    max_detour: float = math.radians(90)   # detours turn at most this far from the goal ...
    waits_before_yield: int = 3            # ... until this many back-offs in a row


def _candidate_offsets(step_deg: float) -> np.ndarray:
    """0, -s, +s, -2s, +2s, ... (clockwise first: the right-hand rule)."""
    out = [0.0]
    k = 1
    while k * step_deg < 180.0:
        out += [-k * step_deg, k * step_deg]
        k += 1
    return np.radians(np.array(out))


class Avoidance:
    """Per-robot avoidance state for a fleet of n robots, and the control law."""

    def __init__(self, n: int, radius: float, max_speed: float, max_turn_rate: float,
                 params: AvoidanceParams = AvoidanceParams(), seed: int = 0):
        self.n = n
        self.R = radius
        self.vmax = max_speed
        self.wmax = max_turn_rate
        self.p = params
        self.mode = np.zeros(n, dtype=np.int8)
        self.detour_heading = np.zeros(n)
        self.detour_left = np.zeros(n)
        self.wait_until = np.zeros(n)
        self.waits = np.zeros(n, dtype=np.int64)     # consecutive choices with no free heading
        self.offsets = _candidate_offsets(params.step_deg)
        self.rng = np.random.default_rng(seed)
        self.stops = 0                  # times the FOV or the guard stopped a robot

    # ------------------------------------------------------------ geometry

    def _strip_blocked(self, rows, heading_rel, nb_rows, nb_fwd, nb_left, ob_rows, ob_fwd,
                       ob_left, length_nb, length_ob):
        """blocked[k] for each (robot rows[k], relative heading heading_rel[k]):
        does the strip swept along that heading hold a neighbour or obstacle?
        nb_rows/ob_rows index into rows (not robot ids)."""
        R, m = self.R, self.p.margin
        blocked = np.zeros(len(rows), dtype=bool)
        for src, fwd, left, width, length in (
                (nb_rows, nb_fwd, nb_left, 2 * R + m, length_nb),
                (ob_rows, ob_fwd, ob_left, R + m, length_ob)):
            if len(src) == 0:
                continue
            c, s = np.cos(heading_rel[src]), np.sin(heading_rel[src])
            f = fwd * c + left * s
            lat = -fwd * s + left * c
            hit = (f > 0) & (f < length) & (np.abs(lat) < width)
            blocked |= np.bincount(src[hit], minlength=len(rows)).astype(bool)
        return blocked

    def _in_sector(self, r: SensorReadings) -> np.ndarray:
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

    def _guard(self, r: SensorReadings) -> np.ndarray:
        """Forward motion would sweep into a neighbour or obstacle."""
        R, m = self.R, self.p.margin
        rows = np.arange(self.n)
        zero = np.zeros(self.n)
        return self._strip_blocked(rows, zero, r.nb_robot, r.nb_fwd, r.nb_left,
                                   r.ob_robot, r.ob_fwd, r.ob_left,
                                   2 * R + m, R + m)

    # ------------------------------------------------------------ control

    def control(self, r: SensorReadings, goal: np.ndarray, active: np.ndarray,
                speed_cap: np.ndarray | None = None, dt: float = 1 / 60):
        """Wheel command (v, w) for every robot steering to goal[i] (arena
        frame) while active[i]; inactive robots stand still."""
        n, p = self.n, self.p
        x, y, th = r.pose[:, 0], r.pose[:, 1], r.pose[:, 2]
        goal_heading = np.arctan2(goal[:, 1] - y, goal[:, 0] - x)
        sector = self._in_sector(r)
        guard = self._guard(r)

        mode = self.mode
        mode[~active] = GO
        going = active & (mode == GO)
        detouring = active & (mode == DETOUR)
        waiting = active & (mode == WAIT)
        # a detour heading stays valid while its strip is free
        detour_rel = wrap_angle(self.detour_heading - th)
        if detouring.any():
            rows = np.nonzero(detouring)[0]
            # hysteresis: a detour is chosen with a strip `depth` long, and
            # kept until the short guard strip along it is blocked
            blocked = self._subset_strips(r, rows, detour_rel[rows][:, None], short=True)[:, 0]
            expired = self.detour_left[rows] <= 0
            mode[rows[expired & ~blocked]] = GO
            redo = rows[blocked]
        else:
            redo = np.empty(0, dtype=np.int64)
        choose = np.concatenate([
            np.nonzero(going & (sector | guard))[0], redo,
            np.nonzero(waiting & (r.time >= self.wait_until))[0]])
        if len(choose):
            self.stops += int((going & (sector | guard)).sum())
            self._choose(r, choose, goal_heading[choose], th[choose])

        heading = np.where(mode == DETOUR, self.detour_heading, goal_heading)
        err = wrap_angle(heading - th)
        w = np.clip(p.turn_gain * err, -self.wmax, self.wmax)
        v = self.vmax * np.clip(np.cos(err), 0.0, 1.0) ** 2
        v[np.abs(err) > p.drive_cone] = 0.0
        if speed_cap is not None:
            v = np.minimum(v, speed_cap)
        # stop at once when dangerous: a fresh choice turns first, moves after
        v[np.isin(np.arange(n), choose) & (np.abs(err) > 0.05)] = 0.0
        stand = ~active | (mode == WAIT)
        v[stand] = 0.0
        w[stand] = 0.0
        v[guard] = 0.0
        self.detour_left[mode == DETOUR] -= v[mode == DETOUR] * dt
        return v, w

    def _subset_strips(self, r: SensorReadings, rows: np.ndarray, rel: np.ndarray,
                       short: bool = False) -> np.ndarray:
        """blocked[a, k]: strip of length depth along relative heading rel[a, k]
        of robot rows[a] is occupied."""
        R = self.R
        K = rel.shape[1]
        pos = np.full(self.n, -1, dtype=np.int64)
        pos[rows] = np.arange(len(rows))
        nsel = pos[r.nb_robot] >= 0 if len(r.nb_robot) else np.zeros(0, dtype=bool)
        osel = pos[r.ob_robot] >= 0 if len(r.ob_robot) else np.zeros(0, dtype=bool)
        nb_a = pos[r.nb_robot[nsel]]
        ob_a = pos[r.ob_robot[osel]]
        flat_rows = np.repeat(np.arange(len(rows)), K)
        # expand each reading over the K candidates of its robot
        nb_src = (nb_a[:, None] * K + np.arange(K)[None, :]).ravel()
        ob_src = (ob_a[:, None] * K + np.arange(K)[None, :]).ravel()
        blocked = self._strip_blocked(
            flat_rows, rel.ravel(),
            nb_src, np.repeat(r.nb_fwd[nsel], K), np.repeat(r.nb_left[nsel], K),
            ob_src, np.repeat(r.ob_fwd[osel], K), np.repeat(r.ob_left[osel], K),
            *((2 * R + self.p.margin, R + self.p.margin) if short
              else (2 * R + self.p.fov.depth, R + self.p.fov.depth)))
        return blocked.reshape(len(rows), K)

    def _choose(self, r, rows, goal_heading, th):
        cand = wrap_angle(goal_heading[:, None] + self.offsets[None, :])     # arena frame
        blocked = self._subset_strips(r, rows, wrap_angle(cand - th[:, None]))
        # headings away from the goal only after repeated waits (yielding)
        away = np.abs(self.offsets) > self.p.max_detour
        blocked[:, away] |= (self.waits[rows] < self.p.waits_before_yield)[:, None]
        free = ~blocked
        has = free.any(axis=1)
        first = np.argmax(free, axis=1)
        ok = rows[has]
        self.mode[ok] = DETOUR
        self.detour_heading[ok] = cand[has, first[has]]
        self.detour_left[ok] = self.p.commit
        self.waits[ok] = 0
        stuck = rows[~has]
        self.waits[stuck] += 1
        self.mode[stuck] = WAIT
        lo, hi = self.p.backoff
        self.wait_until[stuck] = r.time + self.rng.uniform(lo, hi, len(stuck))
