"""Reliable FIFO links over a lossy broadcast radio, for one robot.

Algorithm 2's rounds and the echo waves of agreement.py assume that what a
robot sends a neighbour arrives, once, in order (rounds.py models exactly
that). The radio of a robot (rmr/sim/radio.py) loses messages and has no
acknowledgements, so a native keeps one `ReliableLinks` object:

* every message names its recipients (a subset of the neighbours) and gets,
  per recipient, the next sequence number of that directed link;
* one radio frame carries it to all its recipients at once (a broadcast
  when there are several, a unicast when one), with the per-recipient
  sequence numbers in the header;
* a recipient delivers a link's messages in sequence order, exactly once
  (later ones wait in a buffer, duplicates are dropped) and answers with a
  cumulative acknowledgement;
* the sender retransmits a message to the recipients that have not
  acknowledged it after `timeout` seconds, to those only.

Frames are plain tuples with a byte size that counts what a firmware would
send (identifiers 2 bytes, sequence numbers 2 bytes, kind 1 byte).
Not robot-specific: the same object serves any protocol (`body` is opaque).
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from typing import Any

DATA, ACK = "D", "A"
FRAME_HEADER = 1 + 2 + 2 + 1      # kind, protocol tag, sender, recipient count
PER_RECIPIENT = 2 + 2             # recipient, its link sequence number
ACK_SIZE = 1 + 2 + 2 + 2 + 2      # kind, tag, sender, recipient, cumulative seq


@dataclass
class _Outgoing:
    body: Any
    size: int                                   # body bytes
    seqs: dict[int, int]                        # recipient -> link seq
    sent_at: float = -1.0
    tries: int = 0


@dataclass
class LinkStats:
    frames: int = 0               # data frames put on the radio (first sends and retries)
    retransmissions: int = 0
    acks: int = 0
    bytes: int = 0
    delivered: int = 0
    duplicates: int = 0


@dataclass
class ReliableLinks:
    me: int
    tag: int
    timeout: float = 0.2
    seed: int = 0
    next_out: dict[int, int] = field(default_factory=dict)     # recipient -> next seq
    acked: dict[int, int] = field(default_factory=dict)        # recipient -> highest acked seq
    next_in: dict[int, int] = field(default_factory=dict)      # sender -> next expected seq
    early: dict[int, dict[int, Any]] = field(default_factory=dict)   # sender -> seq -> body
    outgoing: list[_Outgoing] = field(default_factory=list)
    owe_ack: set[int] = field(default_factory=set)
    stats: LinkStats = field(default_factory=LinkStats)

    def __post_init__(self):
        self._rng = random.Random(self.seed * 7919 + self.me)

    def send(self, recipients, body: Any, size: int) -> None:
        """Queue `body` (of `size` bytes) for every robot in `recipients`."""
        seqs = {}
        for r in sorted(set(recipients)):
            if r == self.me:
                continue
            seqs[r] = self.next_out.get(r, 0)
            self.next_out[r] = seqs[r] + 1
        if seqs:
            self.outgoing.append(_Outgoing(body, size, seqs))

    def pending(self) -> int:
        """Messages some recipient has not acknowledged yet."""
        return len(self.outgoing)

    def poll(self, now: float) -> list[tuple[int | None, tuple, int]]:
        """Frames to put on the radio now: (recipient or None for broadcast,
        frame, bytes). New messages, due retransmissions, owed acks."""
        out = []
        keep = []
        for m in self.outgoing:
            waiting = {r: s for r, s in m.seqs.items() if self.acked.get(r, -1) < s}
            if not waiting:
                continue
            keep.append(m)
            if m.sent_at >= 0 and now - m.sent_at < self.timeout * min(4, 1 + m.tries // 3):
                continue
            if m.tries:
                self.stats.retransmissions += 1
            m.sent_at = now + self._rng.uniform(0.0, 0.25 * self.timeout)
            m.tries += 1
            to = tuple(sorted(waiting.items()))
            size = FRAME_HEADER + PER_RECIPIENT * len(to) + m.size
            frame = (DATA, self.tag, self.me, to, m.body)
            out.append((to[0][0] if len(to) == 1 else None, frame, size))
            self.stats.frames += 1
            self.stats.bytes += size
        self.outgoing = keep
        for r in sorted(self.owe_ack):
            out.append((r, (ACK, self.tag, self.me, r, self.next_in.get(r, 0) - 1), ACK_SIZE))
            self.stats.acks += 1
            self.stats.bytes += ACK_SIZE
        self.owe_ack.clear()
        return out

    def receive(self, frame: tuple) -> list[tuple[int, Any]]:
        """Handle a frame heard on the radio; the (sender, body) pairs now
        deliverable in order. Frames of other tags or for others are ignored."""
        if not isinstance(frame, tuple) or len(frame) != 5 or frame[1] != self.tag:
            return []
        kind, _, src, a, b = frame
        if kind == ACK:
            if a == self.me and b > self.acked.get(src, -1):
                self.acked[src] = b
            return []
        if kind != DATA:
            return []
        mine = [s for r, s in a if r == self.me]
        if not mine:
            return []
        seq = mine[0]
        self.owe_ack.add(src)
        expected = self.next_in.get(src, 0)
        if seq < expected or seq in self.early.get(src, {}):
            self.stats.duplicates += 1
            return []
        self.early.setdefault(src, {})[seq] = b
        out = []
        buffer = self.early[src]
        while expected in buffer:
            out.append((src, buffer.pop(expected)))
            expected += 1
        self.next_in[src] = expected
        self.stats.delivered += len(out)
        return out
