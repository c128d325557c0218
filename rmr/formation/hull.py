"""Algorithm 2: distributed convex hull, and the all-robots relay baseline.

Each robot keeps a local hull conv_i, starting as its own position, and runs
rounds: it broadcasts conv_i, merges (Graham scan) the round's hull from
every neighbour into conv'_i, and returns when conv'_i = conv_i, i.e. when
two successive rounds agree. Messages that arrive for a later round wait in
msglist (the thesis' Fin / msglist bookkeeping, an alpha synchronizer).

The round machinery, `RoundGossip`, is generic over the knowledge exchanged:
anything with an associative, commutative, idempotent `join`. Hulls join by
Graham scan; the relay baseline (AR) joins sets of known robots by union;
Algorithm 3 adds OR-merged bitmaps (cardinality.py).

Two additions the thesis leaves implicit, without which a robot that returns
leaves its neighbours waiting for its next round forever, or keeps a hull
that is not the global one:
  * a robot that returns says so ("done"); neighbours stop waiting for it;
  * a returned robot that later receives knowledge it lacked joins it and
    rebroadcasts ("update").
So the stop rule is the thesis' local one, and when the network falls quiet
every robot holds the join over its connected component. `first_return`
records what each robot held when it first returned, to measure how often
the bare local rule alone would have been wrong.
"""

from __future__ import annotations

import functools
from collections import deque
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any, Iterable, Mapping, Protocol, Sequence

from rmr.formation.rounds import Ledger, Message, Send, run_protocols

Point = tuple[int, float, float]   # (robot identifier, x, y)


# ---------------------------------------------------------------- geometry

def orientation(a: Sequence[float], b: Sequence[float], c: Sequence[float]) -> int:
    """+1 if a, b, c turn counter-clockwise, -1 clockwise, 0 collinear; exact."""
    ax, ay = a[-2], a[-1]
    bx, by = b[-2], b[-1]
    cx, cy = c[-2], c[-1]
    left = (bx - ax) * (cy - ay)
    right = (by - ay) * (cx - ax)
    det = left - right
    if abs(det) > 1e-12 * (abs(left) + abs(right)):
        return 1 if det > 0 else -1
    exact = ((Fraction(bx) - Fraction(ax)) * (Fraction(cy) - Fraction(ay))
             - (Fraction(by) - Fraction(ay)) * (Fraction(cx) - Fraction(ax)))
    return (exact > 0) - (exact < 0)


def graham_scan(points: Iterable[Point]) -> tuple[Point, ...]:
    """The strictly convex vertices, counter-clockwise from the lowest (then
    leftmost) point. Points on an edge are dropped; of robots at the same
    position the smallest identifier stands for all. Canonical: equal point
    sets give equal tuples."""
    unique: dict[tuple[float, float], Point] = {}
    for p in points:
        key = (p[1], p[2])
        if key not in unique or p[0] < unique[key][0]:
            unique[key] = p
    pts = list(unique.values())
    if len(pts) <= 1:
        return tuple(pts)
    pivot = min(pts, key=lambda p: (p[2], p[1]))
    others = [p for p in pts if p is not pivot]

    def by_angle(a: Point, b: Point) -> int:
        turn = orientation(pivot, a, b)
        if turn:
            return -turn
        da = (a[1] - pivot[1]) ** 2 + (a[2] - pivot[2]) ** 2
        db = (b[1] - pivot[1]) ** 2 + (b[2] - pivot[2]) ** 2
        return (da > db) - (da < db)

    others.sort(key=functools.cmp_to_key(by_angle))
    stack = [pivot]
    for p in others:
        while len(stack) >= 2 and orientation(stack[-2], stack[-1], p) <= 0:
            stack.pop()
        stack.append(p)
    while len(stack) >= 3 and orientation(stack[-2], stack[-1], pivot) <= 0:
        stack.pop()
    return tuple(stack)


def area(hull: Sequence[Point]) -> float:
    if len(hull) < 3:
        return 0.0
    s = 0.0
    for (_, x1, y1), (_, x2, y2) in zip(hull, hull[1:] + hull[:1]):
        s += x1 * y2 - x2 * y1
    return abs(s) / 2.0


def perimeter(hull: Sequence[Point]) -> float:
    if len(hull) < 2:
        return 0.0
    if len(hull) == 2:
        return 2.0 * ((hull[0][1] - hull[1][1]) ** 2 + (hull[0][2] - hull[1][2]) ** 2) ** 0.5
    return sum(((x1 - x2) ** 2 + (y1 - y2) ** 2) ** 0.5
               for (_, x1, y1), (_, x2, y2) in zip(hull, hull[1:] + hull[:1]))


# ---------------------------------------------------------------- knowledge

class Knowledge(Protocol):
    def join(self, other: Any) -> Any: ...

    def entries(self) -> int: ...


@dataclass(frozen=True)
class HullKnowledge:
    """conv_i: Graham-scan merge, one entry per hull vertex."""
    vertices: tuple[Point, ...]

    @staticmethod
    def of(robot: int, x: float, y: float) -> "HullKnowledge":
        return HullKnowledge(((robot, x, y),))

    def join(self, other: "HullKnowledge") -> "HullKnowledge":
        if other.vertices == self.vertices or set(other.vertices) <= set(self.vertices):
            return self
        return HullKnowledge(graham_scan(self.vertices + other.vertices))

    def entries(self) -> int:
        return len(self.vertices)


@dataclass(frozen=True)
class RelayKnowledge:
    """AR: every robot relays every robot it knows of; union, one entry each."""
    robots: frozenset[Point]

    @staticmethod
    def of(robot: int, x: float, y: float) -> "RelayKnowledge":
        return RelayKnowledge(frozenset({(robot, x, y)}))

    def join(self, other: "RelayKnowledge") -> "RelayKnowledge":
        return RelayKnowledge(self.robots | other.robots)

    def entries(self) -> int:
        return len(self.robots)

    def hull(self) -> tuple[Point, ...]:
        return graham_scan(self.robots)


@dataclass(frozen=True)
class Joint:
    """Several kinds of knowledge carried in one message and joined part by part."""
    parts: tuple[Any, ...]

    def join(self, other: "Joint") -> "Joint":
        return Joint(tuple(a.join(b) for a, b in zip(self.parts, other.parts)))

    def entries(self) -> int:
        return sum(p.entries() for p in self.parts)


# ---------------------------------------------------------------- Algorithm 2

@dataclass
class RoundGossip:
    """One robot running Algorithm 2 over some knowledge."""
    robot: int
    neighbours: frozenset[int]
    knowledge: Any                                   # conv_i
    pending: Any = None                              # conv'_i
    round: int = 0
    heard: set[int] = field(default_factory=set)     # Fin
    done_neighbours: set[int] = field(default_factory=set)
    queued: dict[int, deque] = field(default_factory=dict)   # msglist
    returned: bool = False
    first_return: Any = None
    wakeups: int = 0

    def start(self) -> list[Send]:
        self.pending = self.knowledge
        self.queued = {k: deque() for k in self.neighbours}
        return [self._announce()] + self._complete_rounds()

    def receive(self, message: Message) -> list[Send]:
        j = message.sender
        if message.kind == "done":
            self.done_neighbours.add(j)
            return self._complete_rounds()
        if self.returned:
            merged = self.knowledge.join(message.payload)
            if merged == self.knowledge:
                return []
            self.knowledge = self.pending = merged
            self.wakeups += 1
            return [Send(Message(self.robot, "update", merged, self.round, merged.entries()))]
        if message.kind == "update" or message.round < self.round:
            self.pending = self.pending.join(message.payload)
            return self._complete_rounds()
        if message.round == self.round and j not in self.heard:
            self.pending = self.pending.join(message.payload)
            self.heard.add(j)
        else:
            self.queued[j].append(message.payload)
        return self._complete_rounds()

    def _announce(self) -> Send:
        return Send(Message(self.robot, "round", self.knowledge, self.round,
                            self.knowledge.entries()))

    def _complete_rounds(self) -> list[Send]:
        out: list[Send] = []
        while not self.returned and self.neighbours <= (self.heard | self.done_neighbours):
            if self.pending == self.knowledge:
                self.returned = True
                self.first_return = self.knowledge
                out.append(Send(Message(self.robot, "done", None, self.round, 0)))
                break
            self.knowledge = self.pending
            self.round += 1
            self.heard = set()
            out.append(self._announce())
            for k, waiting in self.queued.items():
                if waiting and k not in self.done_neighbours:
                    self.pending = self.pending.join(waiting.popleft())
                    self.heard.add(k)
        return out


@dataclass(frozen=True)
class GossipOutcome:
    knowledge: dict[int, Any]        # what each robot holds at quiescence
    first_return: dict[int, Any]     # what it held when it first returned
    rounds: int                      # largest round any robot reached
    wakeups: int
    ledger: Ledger


def run_gossip(initial: Mapping[int, Any], links: Mapping[int, Iterable[int]], *,
               asynchronous: bool = False, seed: int = 0) -> GossipOutcome:
    """Run RoundGossip on every robot until the network falls quiet. Driver."""
    robots = [RoundGossip(i, frozenset(links.get(i, ())), initial[i]) for i in sorted(initial)]
    ledger = run_protocols(robots, links, asynchronous=asynchronous, seed=seed)
    return GossipOutcome({r.robot: r.knowledge for r in robots},
                         {r.robot: r.first_return for r in robots},
                         max(r.round for r in robots),
                         sum(r.wakeups for r in robots),
                         ledger)


def distributed_hull(positions: Mapping[int, tuple[float, float]],
                     links: Mapping[int, Iterable[int]], *, relay: bool = False,
                     asynchronous: bool = False, seed: int = 0) -> GossipOutcome:
    """Algorithm 2 (CV) or, with relay=True, the all-robots relay (AR)."""
    kind = RelayKnowledge if relay else HullKnowledge
    return run_gossip({i: kind.of(i, *p) for i, p in positions.items()}, links,
                      asynchronous=asynchronous, seed=seed)
