"""Sensing -> facts: the prelude's sensed predicates of one robot.

For each of `position(R,X,Y)`, `heading(R,T)`, `neighbor(R,N)`,
`obstacle(R,X,Y)` (stdlib/prelude.rmr) that the program reads (a rule body
or an assertion matches it), the robot inserts and retracts facts when its
sensed value changes: positions and obstacle points on the 5 cm cell
(position with 1 cm hysteresis, so sensor noise does not flicker),
headings on 15° steps (2° hysteresis), in the thesis' convention (radians
clockwise from +y); neighbours as the set of robots it senses within
range. Changes are computed as array differences over the fleet's
readings; only robots whose facts changed are activated.
"""

from __future__ import annotations

import math

import numpy as np

from rmr.sim.sensing import SensorReadings, wrap_angle

CELL = 0.05                     # m, quantum of sensed positions and obstacle points
POS_HYSTERESIS = 0.01           # m
HEADING_STEP = math.radians(15)
HEADING_HYSTERESIS = math.radians(2)


class SensedFacts:
    """Turns sensor sweeps into fact insertions and retractions, for the
    sensed predicates the program reads, only when a value changes."""

    def __init__(self, program, names: list[str], activate) -> None:
        # activate(robot id, apply): run apply(vm) in that robot's VM
        self.names = names
        self.activate = activate
        p = program
        n = len(names)

        def used(name):
            pred = p.pred_by_name.get(name)
            if pred is None:
                return None
            reads = bool(p.access[pred]) or pred in p.by_start or pred in p.by_finish
            return pred if reads else None

        self.pos = used("position")
        self.head = used("heading")
        self.nb = used("neighbor")
        self.ob = used("obstacle")
        self.used = any(x is not None for x in (self.pos, self.head, self.nb, self.ob))
        self.cell = np.full((n, 2), np.iinfo(np.int64).min // 4, dtype=np.int64)
        self.hbin = np.full(n, 10**6, dtype=np.int64)
        self.nb_keys = np.empty(0, dtype=np.int64)
        self.ob_keys = np.empty(0, dtype=np.int64)
        self.G = 1 << 20

    def update(self, r: SensorReadings) -> None:
        names = self.names
        n = len(names)
        changes: dict[int, list] = {}

        def add(i, op, pred, args):
            changes.setdefault(int(i), []).append((op, pred, args))

        if self.pos is not None:
            xy = r.pose[:, :2]
            lo = self.cell * CELL - POS_HYSTERESIS
            hi = (self.cell + 1) * CELL + POS_HYSTERESIS
            moved = np.nonzero(((xy < lo) | (xy > hi)).any(axis=1))[0]
            if len(moved):
                new = np.floor(xy[moved] / CELL).astype(np.int64)
                for i, (cx, cy) in zip(moved.tolist(), new.tolist()):
                    ox, oy = self.cell[i]
                    if ox > -10**15:
                        add(i, "-", self.pos, (names[i], _q(ox), _q(oy)))
                    add(i, "+", self.pos, (names[i], _q(cx), _q(cy)))
                self.cell[moved] = new
        if self.head is not None:
            t = wrap_angle(np.pi / 2 - r.pose[:, 2])           # clockwise from +y
            off = np.abs(wrap_angle(t - self.hbin * HEADING_STEP))
            moved = np.nonzero((off > HEADING_STEP / 2 + HEADING_HYSTERESIS) | (self.hbin == 10**6))[0]
            if len(moved):
                new = np.round(t[moved] / HEADING_STEP).astype(np.int64)
                for i, b in zip(moved.tolist(), new.tolist()):
                    old = int(self.hbin[i])
                    if old != 10**6:
                        add(i, "-", self.head, (names[i], round(old * HEADING_STEP, 4)))
                    add(i, "+", self.head, (names[i], round(b * HEADING_STEP, 4)))
                self.hbin[moved] = new
        if self.nb is not None:
            keys = np.unique(r.nb_robot.astype(np.int64) * n + r.nb_other)
            gone = np.setdiff1d(self.nb_keys, keys, assume_unique=True)
            came = np.setdiff1d(keys, self.nb_keys, assume_unique=True)
            for k in gone.tolist():
                add(k // n, "-", self.nb, (names[k // n], names[k % n]))
            for k in came.tolist():
                add(k // n, "+", self.nb, (names[k // n], names[k % n]))
            self.nb_keys = keys
        if self.ob is not None:
            i = r.ob_robot
            x, y, th = r.pose[i, 0], r.pose[i, 1], r.pose[i, 2]
            c, s = np.cos(th), np.sin(th)
            px = x + r.ob_fwd * c - r.ob_left * s
            py = y + r.ob_fwd * s + r.ob_left * c
            G = self.G
            cx = np.floor(px / CELL).astype(np.int64) + G // 2
            cy = np.floor(py / CELL).astype(np.int64) + G // 2
            keys = np.unique((i.astype(np.int64) * G + cx) * G + cy)
            gone = np.setdiff1d(self.ob_keys, keys, assume_unique=True)
            came = np.setdiff1d(keys, self.ob_keys, assume_unique=True)
            for op, ks in (("-", gone), ("+", came)):
                for k in ks.tolist():
                    rb, rest = divmod(k, G * G)
                    kx, ky = divmod(rest, G)
                    add(rb, op, self.ob, (names[rb], _q(kx - G // 2), _q(ky - G // 2)))
            self.ob_keys = keys
        for i in sorted(changes):
            ops = changes[i]

            def apply(vm, ops=ops):
                for op, pred, args in ops:
                    if op == "+":
                        vm.insert_fact(pred, args)
                    else:
                        vm.retract_fact(pred, args)
            self.activate(names[i], apply)


def _q(c: int) -> float:
    return round((c + 0.5) * CELL, 3)
