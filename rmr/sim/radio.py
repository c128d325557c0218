"""The radio: thesis §3.5.1's message pool.

A robot pushes a message into the pool with `send`; the pool delivers it
to the robots that can hear it. Modelled:

* bandwidth: each robot's radio sends one message at a time at
  `bandwidth` bytes/s, so a message waits behind the sender's earlier
  ones (queueing delay) and takes size / bandwidth to transmit;
* latency: a fixed delay from the end of transmission to delivery;
* range: a receiver hears a message when it is within `range` of the
  sender at delivery time (positions come from the caller);
* loss: each (message, receiver) is lost independently with probability
  `loss`, from a seeded generator.

Message sizes are passed in by the caller (the encoded size of a fact).
Unicast messages name their receiver; broadcasts (`dst=None`) go to every
robot in range except the sender. Reliability (acks, retransmission) is
the fleet host's business, on top of this.
"""

from __future__ import annotations

import heapq
import math
import random
from dataclasses import dataclass, field
from typing import Any

from rmr.sim.scenario import Radio as RadioSettings


@dataclass(frozen=True, slots=True)
class Message:
    id: int
    src: int
    dst: int | None          # None: broadcast
    payload: Any
    size: int                # bytes
    sent_at: float           # handed to the radio
    tx_start: float          # the radio starts sending it
    deliver_at: float        # tx end + latency


@dataclass(frozen=True, slots=True)
class Delivery:
    message: Message
    receiver: int
    at: float


@dataclass(slots=True)
class RadioStats:
    sent: int = 0
    bytes: int = 0
    delivered: int = 0
    lost: int = 0
    out_of_range: int = 0
    max_queueing: float = 0.0    # s a message waited behind earlier ones
    total_delay: float = 0.0     # s from send to delivery, over deliveries


class MessagePool:
    def __init__(self, settings: RadioSettings, n: int, seed: int = 0):
        self.settings = settings
        self.n = n
        self.rng = random.Random(seed)
        self.busy_until = [0.0] * n
        self._pending: list[tuple[float, int, Message]] = []
        self._next_id = 0
        self.stats = RadioStats()
        self.log: list[Delivery] = []          # every delivery, for replays
        self.keep_log = True
        self.on_lost = None     # (message, receiver, "lost" | "out_of_range") -> None

    def send(self, now: float, src: int, dst: int | None, payload: Any, size: int) -> Message:
        if size <= 0:
            raise ValueError("a message has a positive size in bytes")
        s = self.settings
        start = max(now, self.busy_until[src])
        end = start + size / s.bandwidth
        self.busy_until[src] = end
        m = Message(self._next_id, src, dst, payload, size, now, start, end + s.latency)
        self._next_id += 1
        heapq.heappush(self._pending, (m.deliver_at, m.id, m))
        self.stats.sent += 1
        self.stats.bytes += size
        self.stats.max_queueing = max(self.stats.max_queueing, start - now)
        return m

    def next_delivery(self) -> float:
        """When the earliest pending message is due (inf if none)."""
        return self._pending[0][0] if self._pending else math.inf

    def deliver(self, now: float, positions) -> list[Delivery]:
        """Every delivery due by `now`, in time order; positions[i] = (x, y)."""
        out: list[Delivery] = []
        rng2 = self.settings.range ** 2
        while self._pending and self._pending[0][0] <= now + 1e-12:
            at, _, m = heapq.heappop(self._pending)
            sx, sy = positions[m.src][0], positions[m.src][1]
            receivers = range(self.n) if m.dst is None else (m.dst,)
            for r in receivers:
                if r == m.src:
                    continue
                dx, dy = positions[r][0] - sx, positions[r][1] - sy
                if dx * dx + dy * dy > rng2:
                    self.stats.out_of_range += 1
                    if self.on_lost is not None:
                        self.on_lost(m, r, "out_of_range")
                    continue
                if self.rng.random() < self.settings.loss:
                    self.stats.lost += 1
                    if self.on_lost is not None:
                        self.on_lost(m, r, "lost")
                    continue
                d = Delivery(m, r, at)
                out.append(d)
                self.stats.delivered += 1
                self.stats.total_delay += at - m.sent_at
                if self.keep_log:
                    self.log.append(d)
        return out

    @property
    def pending(self) -> int:
        return len(self._pending)
