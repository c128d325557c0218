"""A message network for robot protocols, synchronous or asynchronous.

Not robot code: it holds the links and the clock, delivers what robots send
and counts it. A robot protocol is any object with

    robot: int
    start() -> list[Send]
    receive(message) -> list[Send]

Links are FIFO (a robot's messages to one neighbour arrive in the order
sent), which the round structure of Algorithm 2 relies on. In the
synchronous network every message sent at tick t arrives at tick t + 1; in
the asynchronous one each message takes 1..max_delay ticks, drawn from a
seeded generator, subject to FIFO.
"""

from __future__ import annotations

import heapq
import random
from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Protocol


@dataclass(frozen=True)
class Message:
    sender: int
    kind: str
    payload: Any = None
    round: int = 0
    size: int = 0          # entries carried (hull points, robots, bitmap words)


@dataclass(frozen=True)
class Send:
    message: Message
    to: int | None = None  # None: broadcast to every neighbour


class RobotProtocol(Protocol):
    robot: int

    def start(self) -> list[Send]: ...

    def receive(self, message: Message) -> list[Send]: ...


@dataclass
class Ledger:
    """What crossed the network. A broadcast is one transmission and one
    delivery per neighbour; `entries` adds up message sizes per transmission."""
    transmissions: int = 0
    deliveries: int = 0
    entries: int = 0
    largest: int = 0
    ticks: int = 0
    sent_by: dict[int, int] = field(default_factory=lambda: defaultdict(int))
    kinds: dict[str, int] = field(default_factory=lambda: defaultdict(int))

    def add(self, other: "Ledger") -> "Ledger":
        total = Ledger(self.transmissions + other.transmissions,
                       self.deliveries + other.deliveries,
                       self.entries + other.entries,
                       max(self.largest, other.largest),
                       self.ticks + other.ticks)
        for source in (self, other):
            for r, c in source.sent_by.items():
                total.sent_by[r] += c
            for k, c in source.kinds.items():
                total.kinds[k] += c
        return total

    @property
    def mean_size(self) -> float:
        return self.entries / self.transmissions if self.transmissions else 0.0


class QuiescenceNotReached(RuntimeError):
    pass


def run_protocols(robots: Iterable[RobotProtocol],
                  links: Mapping[int, Iterable[int]], *,
                  asynchronous: bool = False, max_delay: int = 3, seed: int = 0,
                  max_ticks: int = 1_000_000) -> Ledger:
    """Start every robot, deliver until no message is in flight, return the
    ledger. `links` must be symmetric."""
    by_id = {r.robot: r for r in robots}
    neighbours = {i: tuple(sorted(links.get(i, ()))) for i in by_id}
    rng = random.Random(seed)
    ledger = Ledger()
    in_flight: list[tuple[int, int, int, Message]] = []
    link_clear: dict[tuple[int, int], int] = {}
    order = 0

    def post(sender: int, sends: list[Send], now: int) -> None:
        nonlocal order
        for s in sends:
            targets = neighbours[sender] if s.to is None else (s.to,)
            ledger.transmissions += 1
            ledger.entries += s.message.size
            ledger.largest = max(ledger.largest, s.message.size)
            ledger.sent_by[sender] += 1
            ledger.kinds[s.message.kind] += 1
            for t in targets:
                delay = rng.randint(1, max_delay) if asynchronous else 1
                at = max(now + delay, link_clear.get((sender, t), 0))
                link_clear[(sender, t)] = at
                order += 1
                heapq.heappush(in_flight, (at, order, t, s.message))
                ledger.deliveries += 1

    for rid in sorted(by_id):
        post(rid, by_id[rid].start(), 0)
    now = 0
    while in_flight:
        at, _, target, message = heapq.heappop(in_flight)
        if at > max_ticks:
            raise QuiescenceNotReached(f"messages still in flight after {max_ticks} ticks")
        now = at
        post(target, by_id[target].receive(message), now)
    ledger.ticks = now
    return ledger
