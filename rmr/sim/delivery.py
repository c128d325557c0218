"""Radio delivery: what the message pool delivers goes to the part of the
receiving robot it is for.

Fact messages travel over `radio.MessagePool` (range, loss, bandwidth,
latency, a shared channel), sized by their encoding (rmr/fleet/wire.py),
under the logical fleet's reliable delivery (rmr/fleet/network.py:
sequence numbers, acks, retransmission, de-duplication), so loss never
loses a fact. The other kinds are the robots' own protocols: the
scheduler's (scheduler.SIZE), moveto's shared paths and parking claims,
and the natives' messages.
"""

from __future__ import annotations

import random

from rmr.fleet.network import Network
from rmr.fleet.wire import ACK_SIZE, message_size
from rmr.sim.scheduler import SIZE as SCHED_SIZE


class RadioNetwork(Network):
    """network.Network's reliable fact delivery over the simulated radio:
    datagrams go into the message pool, sized by their encoding; the pool
    decides loss, range, queueing and latency."""

    def __init__(self, host) -> None:
        super().__init__(host.queue, random.Random(host.config.seed), host.config.network,
                         deliver=host._deliver,
                         observe=host._observe_network if host.trace else None)
        self.host = host

    def _datagram(self, src: str, dst: str, packet: tuple) -> None:
        self.stats.datagrams += 1
        h = self.host
        size = message_size(h.program, *packet[2]) if packet[0] == "data" else ACK_SIZE
        h.pool.send(self.queue.now / 1000, h.index[src], h.index[dst], ("net", packet), size)

    def datagram_arrived(self, src: str, dst: str, packet: tuple) -> None:
        self._receive(src, dst, packet)


class Delivery:
    """Dispatch of the pool's deliveries by payload kind."""

    def __init__(self, network: RadioNetwork, names, deadlines, moveto, parking, natives,
                 recorder=None) -> None:
        self.network = network
        self.names = names
        self.deadlines = deadlines
        self.moveto = moveto
        self.parking = parking
        self.natives = natives
        self.recorder = recorder
        self.lost_facts = 0                  # fact datagrams the radio lost (retransmitted)

    def lost(self, message, receiver, why) -> None:
        if isinstance(message.payload, tuple) and message.payload[0] == "net":
            self.lost_facts += 1

    def __call__(self, d, now: float) -> None:
        m = d.message
        payload = m.payload
        kind = payload[0]
        if self.recorder is not None:
            self.recorder.message(m.sent_at, d.at, m.src, d.receiver)
        if kind == "net":
            self.network.datagram_arrived(self.names[m.src], self.names[d.receiver], payload[1])
        elif kind in SCHED_SIZE:
            self.deadlines.receive(d.receiver, now, m.src, payload)
        elif kind == "path":
            self.moveto.path_heard(d.receiver, payload[1], payload[2])
        elif kind == "park":
            self.parking.heard(d.receiver, m.src, payload, now)
        elif kind == "native":
            self.natives.heard(d.receiver, m.src, payload[1], payload[2])
