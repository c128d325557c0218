"""The fleet's radio: an unreliable datagram layer and reliable fact delivery.

Datagrams suffer seeded latency (uniform in [latency/2, 3*latency/2] ms),
loss (probability `loss`) and duplication (probability `duplication`).
Facts ride on top of that with a per-link reliable protocol:

- every fact message from robot A to robot B carries the next sequence number
  of the link A->B;
- the receiver acknowledges every data datagram it receives (also duplicates,
  whose first ack may have been lost), delivers each sequence number exactly
  once and in order, and drops duplicates;
- the sender retransmits an unacknowledged message after a timeout that
  doubles on every try (capped), until the ack arrives.

Invariant: with loss < 1, every message sent is delivered exactly once, in
send order per link, provided the run lasts long enough. All randomness comes
from the one `random.Random` handed in, in event order, so a seed fixes the
run.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from typing import Any, Callable

from rmr.fleet.events import EventQueue


@dataclass(frozen=True, slots=True)
class NetworkConfig:
    latency_ms: int = 10
    loss: float = 0.0
    duplication: float = 0.0
    rto_ms: int | None = None          # retransmission timeout; default 3x latency + 5
    max_rto_ms: int = 2000

    def __post_init__(self):
        if not 0.0 <= self.loss < 1.0:
            raise ValueError("loss must be in [0, 1): a radio that loses every datagram "
                             "can deliver nothing")
        if not 0.0 <= self.duplication < 1.0:
            raise ValueError("duplication must be in [0, 1)")
        if self.latency_ms < 0:
            raise ValueError("latency must not be negative")
        # a timeout of 0 would retransmit forever at one virtual instant
        if self.rto_ms is not None and self.rto_ms < 1:
            raise ValueError("the retransmission timeout rto_ms must be at least 1 ms")
        if self.max_rto_ms < 1:
            raise ValueError("max_rto_ms must be at least 1 ms")

    @property
    def initial_rto(self) -> int:
        """Invariant: >= 1 ms, so a retransmission always lies in the future."""
        return self.rto_ms if self.rto_ms is not None else 3 * max(1, self.latency_ms) + 5


@dataclass(slots=True)
class NetworkStats:
    sent: int = 0               # fact messages handed to the network
    delivered: int = 0          # fact messages handed to their receiver (exactly once each)
    datagrams: int = 0          # datagrams put on the air (data and acks)
    lost: int = 0               # datagrams dropped by the radio
    duplicated: int = 0         # datagrams the radio delivered twice
    retransmitted: int = 0      # data datagrams sent again after a timeout
    duplicates_dropped: int = 0  # data datagrams the receiver had already seen
    acks: int = 0

    def as_dict(self) -> dict[str, int]:
        return {k: getattr(self, k) for k in self.__slots__}


@dataclass(slots=True)
class _Outgoing:
    payload: Any
    rto: int
    timer: Any = None
    tries: int = 1


@dataclass(slots=True)
class _Link:
    next_seq: int = 0
    unacked: dict[int, _Outgoing] = field(default_factory=dict)
    expected: int = 0                                    # receiver side
    early: dict[int, Any] = field(default_factory=dict)  # received out of order


Deliver = Callable[[str, str, Any, int], None]
Observe = Callable[..., None]


class Network:
    def __init__(self, queue: EventQueue, rng: random.Random, config: NetworkConfig,
                 deliver: Deliver, observe: Observe | None = None) -> None:
        self.queue = queue
        self.rng = rng
        self.config = config
        self.deliver = deliver
        self.observe = observe or (lambda kind, **fields: None)
        self.stats = NetworkStats()
        self._links: dict[tuple[str, str], _Link] = {}
        self._in_flight = 0                 # sum of len(link.unacked) over the links

    def _link(self, src: str, dst: str) -> _Link:
        key = (src, dst)
        link = self._links.get(key)
        if link is None:
            link = self._links[key] = _Link()
        return link

    # ------------------------------------------------------------ reliable layer

    def send(self, src: str, dst: str, payload: Any) -> int:
        """Send a fact message; returns its sequence number on the link."""
        link = self._link(src, dst)
        seq = link.next_seq
        link.next_seq += 1
        out = _Outgoing(payload, self.config.initial_rto)
        link.unacked[seq] = out
        self._in_flight += 1
        self.stats.sent += 1
        self.observe("send", src=src, dst=dst, seq=seq, payload=payload)
        self._transmit(src, dst, seq, out)
        return seq

    def in_flight(self) -> int:
        """Fact messages sent and not yet acknowledged, over all links."""
        return self._in_flight

    def in_flight_on(self, src: str, dst: str) -> int:
        link = self._links.get((src, dst))
        return len(link.unacked) if link is not None else 0

    def busiest_links(self, k: int = 3) -> list[tuple[str, str, int]]:
        """The k links with the most unacknowledged messages: (src, dst, count)."""
        top = sorted(((len(l.unacked), key) for key, l in self._links.items() if l.unacked),
                     reverse=True)[:k]
        return [(src, dst, n) for n, (src, dst) in top]

    def unacked_payloads(self):
        for link in self._links.values():
            for out in link.unacked.values():
                yield out.payload

    def _transmit(self, src: str, dst: str, seq: int, out: _Outgoing) -> None:
        self._datagram(src, dst, ("data", seq, out.payload))
        out.timer = self.queue.after(out.rto, self._timeout, src, dst, seq)

    def _timeout(self, src: str, dst: str, seq: int) -> None:
        out = self._link(src, dst).unacked.get(seq)
        if out is None:
            return
        out.tries += 1
        out.rto = min(out.rto * 2, max(self.config.max_rto_ms, self.config.initial_rto))
        self.stats.retransmitted += 1
        self.observe("retransmit", src=src, dst=dst, seq=seq, tries=out.tries)
        self._transmit(src, dst, seq, out)

    def _receive(self, src: str, dst: str, packet: tuple) -> None:
        kind, seq = packet[0], packet[1]
        if kind == "ack":
            # An ack travels dst->src; here `src` is the acknowledging receiver.
            link = self._link(dst, src)
            out = link.unacked.pop(seq, None)
            if out is not None:
                self._in_flight -= 1
                if out.timer is not None:
                    self.queue.cancel(out.timer)
            return
        link = self._link(src, dst)
        self.stats.acks += 1
        self._datagram(dst, src, ("ack", seq))
        if seq < link.expected or seq in link.early:
            self.stats.duplicates_dropped += 1
            return
        link.early[seq] = packet[2]
        while link.expected in link.early:
            payload = link.early.pop(link.expected)
            delivered_seq = link.expected
            link.expected += 1
            self.stats.delivered += 1
            self.observe("deliver", src=src, dst=dst, seq=delivered_seq, payload=payload)
            self.deliver(src, dst, payload, delivered_seq)

    # ------------------------------------------------------------ the radio

    def _latency(self) -> int:
        lat = self.config.latency_ms
        if lat == 0:
            return 0
        return self.rng.randint(lat - lat // 2, lat + lat // 2)

    def _datagram(self, src: str, dst: str, packet: tuple) -> None:
        self.stats.datagrams += 1
        if self.config.loss and self.rng.random() < self.config.loss:
            self.stats.lost += 1
            self.observe("lost", src=src, dst=dst, packet=packet[0], seq=packet[1])
            return
        self.queue.after(self._latency(), self._receive, src, dst, packet)
        if self.config.duplication and self.rng.random() < self.config.duplication:
            self.stats.duplicated += 1
            self.queue.after(self._latency(), self._receive, src, dst, packet)
