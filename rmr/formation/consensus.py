"""Algorithm 4: consensus on the centre and radius; the exact count.

From the hull and bitmaps every robot holds after Algorithms 2-3 (the same
at every robot, so the same circle):

    O      = mean of the hull vertices                        (line 6)
    p-hat  = 1.2897 * 2^(sum y_a / k)                         (line 5)
    q-hat  = gamma * area / (pi R^2)                          (line 8)
    n-hat  = min(p-hat, q-hat)                                (line 9)
    R^CIR  = R / sin(pi / n-hat)                              (line 10)

R is the robot radius, so R / sin(pi / n-hat) is the circumradius of the
regular n-hat-gon with side 2R: n-hat robots on that circle touch. Any
under-estimate of n therefore leaves no room, and two knobs set how much
room is left (thesis values in brackets):

  * `slot_radii` (2): the chord reserved per robot, in robot radii;
    R^CIR = (slot/2) / sin(pi/n-hat).
  * `fm_margin` (0): p-hat is multiplied by 2^(fm_margin * 1.12127 / sqrt k),
    an upper confidence bound on n for that many standard deviations.
  * `area_bound` ("thesis"): q-hat counts discs in the hull of the centres,
    which a dense cluster exceeds (half of every boundary disc lies outside).
    "dilated" counts discs in the hull grown by R, area + perimeter R + pi R^2,
    which no collision-free placement exceeds: with gamma >= 1 it is a true
    upper bound on n and only curbs over-estimates, as the thesis intends.

Uniform transformation (Algorithm 6) needs n exactly; the thesis counts it by
passing a message around the circle. Here it is counted before anyone moves,
on the network of Algorithm 1, which is connected by assumption (the ring on
the circle need not be): the robot with the largest identifier (learnt during
Algorithm 2, `LeaderKnowledge`) starts an echo, the echo returns subtree
sizes to it, and it floods the total. About three messages per robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Mapping, Sequence

from rmr.formation.cardinality import SIGMA_INFINITY, THESIS_SCALE, Bitmaps
from rmr.formation.hull import Point, area, perimeter
from rmr.formation.rounds import Ledger, Message, Send, run_protocols


@dataclass(frozen=True)
class CircleParameters:
    gamma: float = 1.2
    slot_radii: float = 2.0          # chord per robot, in robot radii
    fm_margin: float = 0.0
    area_bound: str = "thesis"       # "thesis" | "dilated"


THESIS_CIRCLE = CircleParameters()


@dataclass(frozen=True)
class CommonCircle:
    centre: tuple[float, float]
    radius: float
    n_estimate: float
    fm_estimate: float
    area_estimate: float
    slot: float


def agree_on_circle(hull: Sequence[Point], bitmaps: Bitmaps, robot_radius: float,
                    parameters: CircleParameters = THESIS_CIRCLE) -> CommonCircle:
    """Algorithm 4 at one robot."""
    k = len(bitmaps.words)
    fm = bitmaps.estimate(THESIS_SCALE) * 2.0 ** (parameters.fm_margin * SIGMA_INFINITY / math.sqrt(k))
    centre = (sum(p[1] for p in hull) / len(hull), sum(p[2] for p in hull) / len(hull))
    disc = math.pi * robot_radius ** 2
    if parameters.area_bound == "dilated":
        room = area(hull) + perimeter(hull) * robot_radius + disc
    elif parameters.area_bound == "thesis":
        room = area(hull)
    else:
        raise ValueError(f"unknown area bound {parameters.area_bound!r}")
    by_area = parameters.gamma * room / disc
    n_hat = max(2.0, min(fm, by_area))
    slot = parameters.slot_radii * robot_radius
    return CommonCircle(centre, (slot / 2.0) / math.sin(math.pi / n_hat), n_hat, fm, by_area, slot)


# ---------------------------------------------------------------- exact count

@dataclass(frozen=True)
class LeaderKnowledge:
    """The largest identifier heard of; joins by max. Rides on Algorithm 2."""
    robot: int

    def join(self, other: "LeaderKnowledge") -> "LeaderKnowledge":
        return self if self.robot >= other.robot else other

    def entries(self) -> int:
        return 1


@dataclass
class EchoCount:
    """Echo algorithm from the leader: explore(parent) floods out, echo(size)
    returns subtree sizes, total(n) floods back."""
    robot: int
    neighbours: frozenset[int]
    leader: int
    parent: int | None = None
    visited: bool = False
    waiting: set[int] = field(default_factory=set)
    subtree: int = 1
    total: int | None = None

    def start(self) -> list[Send]:
        if self.robot != self.leader:
            return []
        self.visited = True
        return self._explore()

    def _explore(self) -> list[Send]:
        self.waiting = set(self.neighbours) - ({self.parent} if self.parent is not None else set())
        out = [Send(Message(self.robot, "explore", self.parent, size=1))]
        return out + self._maybe_echo()

    def _maybe_echo(self) -> list[Send]:
        if self.waiting:
            return []
        if self.parent is None:
            self.total = self.subtree
            return [Send(Message(self.robot, "total", self.total, size=1))]
        return [Send(Message(self.robot, "echo", self.subtree, size=1), to=self.parent)]

    def receive(self, message: Message) -> list[Send]:
        j = message.sender
        if message.kind == "explore":
            if not self.visited:
                self.visited = True
                self.parent = j
                return self._explore()
            if message.payload != self.robot:
                self.waiting.discard(j)
                return self._maybe_echo()
            return []
        if message.kind == "echo":
            self.subtree += message.payload
            self.waiting.discard(j)
            return self._maybe_echo()
        if message.kind == "total" and self.total is None:
            self.total = message.payload
            return [Send(Message(self.robot, "total", self.total, size=1))]
        return []


def count_robots(leaders: Mapping[int, int], links: Mapping[int, Iterable[int]], *,
                 asynchronous: bool = False, seed: int = 0) -> tuple[dict[int, int | None], Ledger]:
    """Run EchoCount on every robot; what each robot learnt n to be. Driver."""
    robots = [EchoCount(i, frozenset(links.get(i, ())), leaders[i]) for i in sorted(leaders)]
    ledger = run_protocols(robots, links, asynchronous=asynchronous, seed=seed)
    return {r.robot: r.total for r in robots}, ledger


# ---------------------------------------------------------------- room on the map

def circle_radius(slot: float, positions: float) -> float:
    """Radius of the circle that holds `positions` slots of chord `slot`."""
    return (slot / 2.0) / math.sin(math.pi / max(2.0, positions))


def fit_circle(circle: CommonCircle, n: int, clearance, need: float,
               bounds: tuple[float, float, float, float] | None = None,
               step: float = 0.05) -> tuple[CommonCircle | None, str]:
    """Move and shrink the agreed circle so that it has room on the map:
    every point within radius + `need` of the centre is clear of walls and
    static obstacles (clearance(x, y) = distance to the nearest one). The
    radius stays between the one that holds exactly n robots and the agreed
    one; the centre is the nearest point to the agreed centre (on a `step`
    lattice around it, within `bounds`) where the agreed radius fits, else
    where a radius >= the n-robot one fits (the nearest such centre). Deterministic in the
    agreed data and the map, so every robot moves the circle alike; at
    most ((x1 - x0) / step + 1) * ((y1 - y0) / step + 1) clearance
    evaluations. (None, why) when no place has room for n robots."""
    if clearance is None:
        return circle, ""
    r_min = circle_radius(circle.slot, n)
    r_want = max(circle.radius, r_min)
    cx, cy = circle.centre

    def fitted(x, y, r):
        positions = math.pi / math.asin(min(1.0, (circle.slot / 2.0) / r))
        return CommonCircle((x, y), r, max(positions, float(n)), circle.fm_estimate,
                            circle.area_estimate, circle.slot)

    room = clearance(cx, cy) - need
    if room >= r_want - 1e-12:
        return circle, ""
    if bounds is None:
        return None, (f"no room for the circle: its centre ({cx:.2f}, {cy:.2f}) is "
                      f"{room + need:.2f} m from a wall or obstacle, a circle of {n} robots "
                      f"needs {r_min + need:.2f} m")
    x0, y0, x1, y1 = bounds
    kx0, kx1 = math.ceil((x0 - cx) / step), math.floor((x1 - cx) / step)
    ky0, ky1 = math.ceil((y0 - cy) / step), math.floor((y1 - cy) / step)
    cands = sorted(((i * i + j * j, i, j) for i in range(kx0, kx1 + 1)
                    for j in range(ky0, ky1 + 1)))
    best_small = None                  # the nearest centre with room for n robots
    for _, i, j in cands:
        x, y = cx + i * step, cy + j * step
        r = clearance(x, y) - need
        if r >= r_want - 1e-12:
            return fitted(x, y, r_want), ""
        if r >= r_min and best_small is None:
            best_small = (x, y, r)
    if best_small is not None:
        x, y, r = best_small
        return fitted(x, y, min(r, r_want)), ""
    return None, (f"no place on the map has room for a circle of {n} robots (radius "
                  f"{r_min:.2f} m plus {need:.2f} m of clearance)")
