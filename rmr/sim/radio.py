"""The radio: thesis §3.5.1's message pool on an IEEE 802.15.4 channel.

A robot pushes a message into the pool with `send`; the pool delivers it
to the robots that can hear it. Modelled:

* frames: a message larger than one 127-byte IEEE 802.15.4 frame is
  fragmented into frames of FRAME_PAYLOAD bytes (each frame carries
  FRAME_OVERHEAD bytes of MAC header, checksum and fragment header) and
  reassembled at the receiver, which gets the message only when it got
  every frame (each frame is lost on its own);
* a shared channel: robots within `range` of a transmitter hear it and
  defer (carrier sense), so a message waits behind the sender's earlier
  ones and behind every transmission its sender hears (contention among
  senders in range, not only the sender's own bandwidth); its frames take
  (size + overhead) / bandwidth on the air;
* collisions: two transmissions that overlap in time collide at a receiver
  that hears both (senders out of each other's range -- hidden terminals --
  do not defer to each other); the receiver loses both ("contention");
* latency: a fixed delay from the end of transmission to delivery;
* range: a receiver hears a message when it is within `range` of the
  sender at delivery time (positions come from the caller);
* loss: each (frame, receiver) is lost independently with probability
  `loss`, from a seeded generator ("noise").

Message sizes are passed in by the caller (the encoded size of a fact).
Unicast messages name their receiver; broadcasts (`dst=None`) go to every
robot in range except the sender. Reliability (acks, retransmission) is
the fleet host's business, on top of this. The carrier is sensed at the
positions of the last `deliver` call (the host calls it every physics
step); before the first, every robot hears every other.
"""

from __future__ import annotations

import heapq
import math
import random
from dataclasses import dataclass, field
from typing import Any

from rmr.sim.scenario import Radio as RadioSettings

FRAME_BYTES = 127               # the largest IEEE 802.15.4 PHY payload
FRAME_OVERHEAD = 15             # MAC header 9, FCS 2, fragment header 4 (message, index, count)
FRAME_PAYLOAD = FRAME_BYTES - FRAME_OVERHEAD
AIR_MEMORY = 0.5                # s a transmission is kept for collision tests (> any message's air time)


def frames_of(size: int) -> int:
    """Frames a message of `size` bytes is fragmented into."""
    return max(1, -(-int(size) // FRAME_PAYLOAD))


def air_bytes(size: int) -> int:
    """Bytes on the air for a message of `size` bytes, with its frames' overhead."""
    return int(size) + frames_of(size) * FRAME_OVERHEAD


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
    frames: int = 1          # IEEE 802.15.4 frames it was fragmented into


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
    lost: int = 0            # (message, receiver): a frame lost to noise
    contention: int = 0      # (message, receiver): collided with another transmission
    out_of_range: int = 0
    frames: int = 0          # frames put on the air
    max_queueing: float = 0.0    # s a message waited behind earlier ones
    total_delay: float = 0.0     # s from send to delivery, over deliveries


class MessagePool:
    def __init__(self, settings: RadioSettings, n: int, seed: int = 0):
        self.settings = settings
        self.n = n
        self.rng = random.Random(seed)
        self.busy_until = [0.0] * n          # the robot's radio is sending until then
        self.channel_until = [0.0] * n       # the robot hears the channel busy until then
        self._pending: list[tuple[float, int, Message]] = []
        self._air: list[tuple[float, float, int, int]] = []   # (start, end, src, id) on the air
        self._next_id = 0
        self.positions = None                # (n, 2) at the last deliver: carrier sense
        self.stats = RadioStats()
        self.log: list[Delivery] = []          # every delivery, for replays
        self.keep_log = True
        self.on_lost = None     # (message, receiver, "lost" | "contention" | "out_of_range") -> None

    def send(self, now: float, src: int, dst: int | None, payload: Any, size: int) -> Message:
        if size <= 0:
            raise ValueError("a message has a positive size in bytes")
        s = self.settings
        start = max(now, self.busy_until[src], self.channel_until[src])
        k = frames_of(size)
        end = start + air_bytes(size) / s.bandwidth
        self.busy_until[src] = end
        self._defer(src, end)
        m = Message(self._next_id, src, dst, payload, size, now, start, end + s.latency, k)
        self._next_id += 1
        heapq.heappush(self._pending, (m.deliver_at, m.id, m))
        self._air.append((start, end, src, m.id))
        self.stats.sent += 1
        self.stats.bytes += size
        self.stats.frames += k
        self.stats.max_queueing = max(self.stats.max_queueing, start - now)
        return m

    def _defer(self, src: int, end: float) -> None:
        """Every robot that hears src finds the channel busy until end."""
        pos = self.positions
        rng2 = self.settings.range ** 2
        cu = self.channel_until
        sx, sy = (pos[src][0], pos[src][1]) if pos is not None else (0.0, 0.0)
        for j in range(self.n):
            if pos is not None and (pos[j][0] - sx) ** 2 + (pos[j][1] - sy) ** 2 > rng2:
                continue
            if cu[j] < end:
                cu[j] = end

    def next_delivery(self) -> float:
        """When the earliest pending message is due (inf if none)."""
        return self._pending[0][0] if self._pending else math.inf

    def _overlapping(self, m: Message) -> list[int]:
        """Senders of the other transmissions on the air while m was."""
        tx_end = m.deliver_at - self.settings.latency
        return [src for start, end, src, mid in self._air
                if mid != m.id and start < tx_end - 1e-12 and end > m.tx_start + 1e-12]

    def deliver(self, now: float, positions) -> list[Delivery]:
        """Every delivery due by `now`, in time order; positions[i] = (x, y)."""
        out: list[Delivery] = []
        self.positions = positions
        rng2 = self.settings.range ** 2
        # transmissions that ended long before anything still to deliver began
        horizon = (self._pending[0][0] if self._pending else now) - AIR_MEMORY
        if self._air and self._air[0][1] < horizon:
            self._air = [a for a in self._air if a[1] >= horizon]
        while self._pending and self._pending[0][0] <= now + 1e-12:
            at, _, m = heapq.heappop(self._pending)
            sx, sy = positions[m.src][0], positions[m.src][1]
            receivers = range(self.n) if m.dst is None else (m.dst,)
            others = self._overlapping(m)
            for r in receivers:
                if r == m.src:
                    continue
                rx, ry = positions[r][0], positions[r][1]
                dx, dy = rx - sx, ry - sy
                if dx * dx + dy * dy > rng2:
                    self._lose(m, r, "out_of_range")
                    continue
                if any(o != r and (positions[o][0] - rx) ** 2 + (positions[o][1] - ry) ** 2
                       <= rng2 for o in others):
                    self._lose(m, r, "contention")
                    continue
                if any(self.rng.random() < self.settings.loss for _ in range(m.frames)):
                    self._lose(m, r, "lost")
                    continue
                d = Delivery(m, r, at)
                out.append(d)
                self.stats.delivered += 1
                self.stats.total_delay += at - m.sent_at
                if self.keep_log:
                    self.log.append(d)
        return out

    def _lose(self, m: Message, receiver: int, why: str) -> None:
        if why == "out_of_range":
            self.stats.out_of_range += 1
        elif why == "contention":
            self.stats.contention += 1
        else:
            self.stats.lost += 1
        if self.on_lost is not None:
            self.on_lost(m, receiver, why)

    @property
    def pending(self) -> int:
        return len(self._pending)
