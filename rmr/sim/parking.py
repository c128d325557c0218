"""Parking slots of the areas (moveto's targets).

The slots of an area are points of the map: a lattice inside the area,
2R + 6 cm apart (2R + 2 cm when the area must hold the fleet that way),
R + 2 cm clear of walls and obstacles. Every robot computes the same
lattice from the map it carries (`SlotMap`).

Which robot parks where is agreed by radio (`Parking`), not handed out:

* a robot starting a moveto picks the free slot nearest to its sensed
  position (or, after a bottleneck, the farthest reachable one), free by
  what it has heard, and broadcasts its claim `(area, slot, arrived, t, id)`;
  a new claim replaces the robot's previous one everywhere;
* claims are ranked by (not yet arrived, t, id): a robot parked on a slot
  outranks any robot driving there, then the earliest claim, then the
  lowest id;
* a robot that hears a claim on the slot it holds answers with its own
  claim when its own ranks first, and otherwise gives the slot up, picks
  the next free one by what it has heard and broadcasts that;
* a robot driving to its slot repeats its claim every RESEND_S (a lost
  claim, or one out of range when it was made, is heard again), and once
  more when it arrives (it then outranks newcomers).

The summary counts these messages (`radio.parking_messages`) and the slots
given up (`radio.parking_yields`).
"""

from __future__ import annotations

import math

import numpy as np

from rmr.sim import _kernels
from rmr.sim.scenario import Scenario


class SlotMap:
    """The slots of every area (built on first use; the same for every
    robot, as it is computed from the map alone) and the choice of a free
    one given which are held (`holder[k]`: the robot holding slot k, -1)."""

    def __init__(self, scenario: Scenario, radius: float, want: int = 1):
        self.sc = scenario
        self.R = radius
        self.want = want                 # slots an area should have (the fleet size)
        self.slots: dict[str, np.ndarray] = {}
        self.preferred: dict[str, np.ndarray] = {}
        self.lattice: dict[str, tuple] = {}     # area -> (x0, y0, spacing, {(i, j): slot})
        self.ij: dict[str, np.ndarray] = {}     # area -> each slot's lattice (i, j)

    def _make(self, name: str) -> None:
        sc, R = self.sc, self.R
        a = sc.areas[name]
        x0, y0, x1, y1 = a.bounds()
        best = None
        # roomy slots if the area holds the fleet that way, else tighter ones;
        # the grid anchored at the centroid or at a corner, whichever fits more
        for sp in (2 * R + 0.06, 2 * R + 0.02):
            for ax, ay in (a.anchor(), (x0 + R + 0.02, y0 + R + 0.02)):
                pts, pref, ij = self._grid(a, ax, ay, sp)
                if best is None or len(pts) > len(best[0]):
                    best = (pts, pref, ij, (ax, ay, sp))
            if len(best[0]) >= self.want:
                break
        pts, pref, ij, lattice = best
        if not pts:                              # a tiny area: its anchor
            pts, pref, ij = [a.anchor()], [True], [(0, 0)]
            lattice = (*a.anchor(), 1.0)
        self.slots[name] = np.array(pts)
        self.preferred[name] = np.array(pref)
        self.lattice[name] = (*lattice, {c: k for k, c in enumerate(ij)})
        self.ij[name] = np.array(ij, dtype=np.int64).reshape(-1, 2)

    def _grid(self, a, cx, cy, sp):
        sc, R = self.sc, self.R
        x0, y0, x1, y1 = a.bounds()
        kx = int((x1 - x0) / sp) + 2
        ky = int((y1 - y0) / sp) + 2
        cand = [(cx + i * sp, cy + j * sp, i, j)
                for i in range(-kx, kx + 1) for j in range(-ky, ky + 1)]
        ax, ay = a.anchor()
        cand.sort(key=lambda p: (math.hypot(p[0] - ax, p[1] - ay), p))
        pts, pref, ij = [], [], []
        obstacles = [o for o in sc.obstacles if _near_box(o, x0 - 3 * R, y0 - 3 * R,
                                                          x1 + 3 * R, y1 + 3 * R)]
        for x, y, i, j in cand:
            if not (x0 <= x <= x1 and y0 <= y <= y1) or not a.contains(x, y):
                continue
            if min(x, y, sc.width - x, sc.height - y) < R + 0.02:
                continue
            ob = min((o.distance(x, y) for o in obstacles), default=math.inf)
            if ob < R + 0.02:
                continue
            pts.append((x, y))
            ij.append((i, j))
            pref.append(ob >= 3 * R + 0.02)     # leaves a passage to a neighbouring obstacle
        return pts, pref, ij

    def _nearest_free(self, name: str, holder, pos, rings: int = 12):
        """The nearest free preferred slot within `rings` lattice steps of
        the slot nearest to pos (ties: the lowest slot number); None: fall
        back to a scan."""
        ax, ay, sp, index = self.lattice[name]
        pref, pts = self.preferred[name], self.slots[name]
        x0, y0, x1, y1 = self.sc.areas[name].bounds()
        pos = (min(max(pos[0], x0), x1), min(max(pos[1], y0), y1))   # from outside: its edge
        ci, cj = round((pos[0] - ax) / sp), round((pos[1] - ay) / sp)
        k = _kernels.nearest_slot(holder, pref, self.ij[name], pts, ci, cj, rings,
                                  float(pos[0]), float(pos[1]))
        return None if k < 0 else int(k)

    def _reachable(self, pts, holder, order, free, origin, fallback) -> int:
        """The first free slot in `order` whose straight way from `origin`
        passes no held slot closer than 2R + 2 cm: robots coming through a
        bottleneck fill the area from the far side without walling in the
        slots still to be taken."""
        held = pts[holder >= 0]
        clear = 2 * self.R + 0.02
        ox, oy = origin
        for k in order:
            if not free[k]:
                break
            if len(held):
                ex, ey = pts[k, 0] - ox, pts[k, 1] - oy
                l2 = max(ex * ex + ey * ey, 1e-12)
                t = np.clip(((held[:, 0] - ox) * ex + (held[:, 1] - oy) * ey) / l2, 0.0, 1.0)
                d = np.hypot(held[:, 0] - (ox + t * ex), held[:, 1] - (oy + t * ey))
                if (d < clear).any():
                    continue
            return int(k)
        return fallback

    def choose(self, name: str, holder: np.ndarray, pos, away_from=None) -> int | None:
        """A free slot of area `name`: the nearest to `pos`, or, when
        `away_from` is given (the robot comes through a bottleneck there),
        the farthest from it, so that later robots can still get past.
        None when every slot is held."""
        pts = self.slots[name]
        if away_from is None:
            k = self._nearest_free(name, holder, pos)
            if k is not None:
                return k
        free = holder < 0
        if not free.any():
            return None                                   # full
        if away_from is not None:
            d = np.hypot(pts[:, 0] - away_from[0], pts[:, 1] - away_from[1])
            score = -d
        else:
            score = np.hypot(pts[:, 0] - pos[0], pts[:, 1] - pos[1])
        score = score + np.where(self.preferred[name], 0.0, 1e3) + np.where(free, 0.0, 1e6)
        k = int(np.argmin(score))
        if away_from is not None:
            k = self._reachable(pts, holder, np.argsort(score, kind="stable"), free, away_from, k)
        return k

    def area(self, name: str) -> np.ndarray:
        if name not in self.slots:
            self._make(name)
        return self.slots[name]


def _near_box(poly, x0, y0, x1, y1) -> bool:
    bx0, by0, bx1, by1 = poly.bounds()
    return bx0 <= x1 and bx1 >= x0 and by0 <= y1 and by1 >= y0


SIZE = 12                       # bytes of a claim: area u16, slot u16, flag u8, t f32, id u16
RESEND_S = 1.0                  # s between the repeats of a driving robot's claim
ANSWER_S = 0.2                  # s between a robot's answers to claims on its slot


class Parking:
    """Each robot's parking: its own claim and the claims it has heard."""

    negotiates = True

    def __init__(self, scenario: Scenario, n: int, pool, nav) -> None:
        self.map = SlotMap(scenario, scenario.body.radius, n)
        self.pool = pool
        self.nav = nav                  # its `pose`: each robot's sensed pose
        self.n = n
        # robot j's view: area -> {claimer: (slot, rank)}; claimer -> area
        self.views: list[dict[str, dict[int, tuple]]] = [{} for _ in range(n)]
        self.where: list[dict[int, str]] = [{} for _ in range(n)]
        # robot i's own claim: (area, slot, rank, away_from)
        self.own: dict[int, tuple] = {}
        self.resend: dict[int, float] = {}            # driving robot -> next repeat
        self.answered: dict[int, float] = {}
        self.on_moved = None            # (robot, new target, now): moveto retargets
        self.messages = 0
        self.yields = 0

    # ------------------------------------------------------------ a robot's own claim

    def _holder(self, i: int, area: str) -> np.ndarray:
        """The slots of `area` held by others, by what robot i has heard."""
        holder = np.full(len(self.map.area(area)), -1, dtype=np.int64)
        for robot, (k, _) in self.views[i].get(area, {}).items():
            if robot != i and 0 <= k < len(holder):
                holder[k] = robot
        return holder

    def _broadcast(self, i: int, now: float) -> None:
        own = self.own.get(i)
        payload = ("park", None, -1, 1, now, i) if own is None else \
            ("park", own[0], own[1], *own[2])
        self.pool.send(now, i, None, payload, SIZE)
        self.messages += 1

    def claim(self, area: str, i: int, pos, now: float,
              away_from=None) -> tuple[float, float] | None:
        """Robot i's slot in `area` (its claim is broadcast); None when every
        slot is held by what it has heard."""
        self.own.pop(i, None)
        pts = self.map.area(area)
        k = self.map.choose(area, self._holder(i, area), pos, away_from)
        if k is None:
            self.resend.pop(i, None)
            self._broadcast(i, now)                # it holds nothing now
            return None
        self.own[i] = (area, int(k), (1, now, i), away_from)
        self.resend[i] = now + RESEND_S
        self._broadcast(i, now)
        return float(pts[k, 0]), float(pts[k, 1])

    def release(self, i: int, now: float = 0.0) -> None:
        if self.own.pop(i, None) is not None:
            self.resend.pop(i, None)
            self._broadcast(i, now)

    def arrived(self, i: int, now: float) -> None:
        own = self.own.get(i)
        if own is not None:
            self.own[i] = (own[0], own[1], (0, own[2][1], i), own[3])
            self.resend.pop(i, None)
            self._broadcast(i, now)

    def tick(self, now: float) -> None:
        """Driving robots repeat their claims."""
        for i in [i for i, t in self.resend.items() if t <= now]:
            self.resend[i] = now + RESEND_S
            self._broadcast(i, now)

    # ------------------------------------------------------------ what a robot hears

    def heard_claim(self, j: int, payload, now: float) -> None:
        _, area, k, flag, t, src = payload
        view, where = self.views[j], self.where[j]
        old = where.pop(src, None)
        if old is not None:
            view[old].pop(src, None)
        if area is None:
            return
        rank = (flag, t, src)
        view.setdefault(area, {})[src] = (k, rank)
        where[src] = area
        own = self.own.get(j)
        if own is None or own[0] != area or own[1] != k:
            return
        if own[2] < rank:                      # j's claim ranks first: tell src
            if now >= self.answered.get(j, -1.0):
                self.answered[j] = now + ANSWER_S
                self._broadcast(j, now)
            return
        if own[2][0] == 0:                     # parked there: it stays (src will yield)
            return
        self.yields += 1
        here = (float(self.nav.pose[j, 0]), float(self.nav.pose[j, 1]))
        target = self.claim(area, j, here, now, own[3])
        if self.on_moved is not None:
            self.on_moved(j, target, now)

    def heard(self, j: int, src: int, payload, now: float) -> None:
        self.heard_claim(j, payload, now)

    def counts(self) -> dict:
        return {"parking_messages": self.messages, "parking_yields": self.yields}
