"""Agreement check and exact count: echo waves carrying a digest.

After Algorithm 2 every robot holds the join of what it heard, but no robot
can tell locally that the network has fallen quiet (the thesis leaves this
open; run.py uses a barrier). A robot that believes it is the leader (the
largest identifier in its knowledge, `LeaderKnowledge`), has returned from
Algorithm 2 and has seen no new knowledge for a while starts an echo wave
(as `consensus.EchoCount`) carrying a digest of its knowledge. Each robot
the wave visits compares the digest with its own; the echo returns the
subtree size and whether everyone below agreed. When the wave comes back
complete and unanimous the initiator floods `go(n, digest)`; otherwise it
tries again later with a new wave number.

Why "everyone agreed" is enough: knowledge only grows, by joins of other
robots' knowledge, and every robot's knowledge holds its own contribution.
If every robot, each at the moment the wave visited it, held the same X,
then X contains every robot's contribution and is contained in the join of
all of them: X is the final knowledge, and the circle every robot computes
from it is the same. A wave started by a robot that is not the largest
identifier cannot be unanimous (the largest robot's knowledge names a
larger leader), so only the true leader's wave succeeds.

Waves are independent (keyed by initiator and number), so stale or
concurrent waves never mix. Messages: explore / echo / go, over reliable
FIFO links (link.py), about 3 per robot per wave.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from typing import Any, Callable

WAVE_BYTES = 2 + 1                 # initiator, wave number
EXPLORE_SIZE = 1 + WAVE_BYTES + 2 + 4   # kind, wave, parent, digest
ECHO_SIZE = 1 + WAVE_BYTES + 2 + 1      # kind, wave, subtree size, agreed
GO_SIZE = 1 + WAVE_BYTES + 2 + 4        # kind, wave, n, digest


def digest(knowledge: Any) -> int:
    """CRC-32 of a canonical encoding of a Joint(hull, bitmaps, leader)."""
    hull, bitmaps, leader = knowledge.parts
    data = bytearray()
    for robot, x, y in hull.vertices:
        data += struct.pack("<idd", robot, x, y)
    for w in bitmaps.words:
        data += struct.pack("<Q", w & 0xFFFFFFFFFFFFFFFF)
    data += struct.pack("<i", leader.robot)
    return zlib.crc32(bytes(data))


@dataclass
class _Wave:
    parent: int | None
    waiting: set[int]
    agree: bool
    digest: int
    subtree: int = 1


@dataclass
class AgreementEcho:
    """One robot's part in the echo waves. `send(recipients, body, size)`
    puts a message on the reliable links; `mine()` is the robot's current
    digest."""
    robot: int
    neighbours: frozenset[int]
    send: Callable[[frozenset[int], tuple, int], None]
    waves: dict[tuple[int, int], _Wave] = field(default_factory=dict)
    started: int = 0
    outcome: dict[tuple[int, int], tuple[bool, int]] = field(default_factory=dict)
    go: tuple[int, int] | None = None         # (n, digest) once agreed

    def start_wave(self, my_digest: int) -> tuple[int, int]:
        wave = (self.robot, self.started % 256)
        self.started += 1
        self.waves[wave] = _Wave(None, set(self.neighbours), True, my_digest)
        self.send(self.neighbours, ("explore", wave, -1, my_digest), EXPLORE_SIZE)
        self._maybe_echo(wave)
        return wave

    def receive(self, sender: int, body: tuple, my_digest: int) -> None:
        kind, wave = body[0], body[1]
        if kind == "explore":
            _, _, parent_of_sender, d = body
            w = self.waves.get(wave)
            if w is None:
                self.waves[wave] = _Wave(sender, set(self.neighbours) - {sender}, d == my_digest, d)
                self.send(self.neighbours, ("explore", wave, sender, d), EXPLORE_SIZE)
                self._maybe_echo(wave)
            elif parent_of_sender != self.robot:
                w.waiting.discard(sender)
                self._maybe_echo(wave)
        elif kind == "echo":
            _, _, size, agreed = body
            w = self.waves.get(wave)
            if w is not None and sender in w.waiting:
                w.subtree += size
                w.agree = w.agree and agreed
                w.waiting.discard(sender)
                self._maybe_echo(wave)
        elif kind == "go":
            _, _, n, d = body
            if self.go is None and d == my_digest:
                self.go = (n, d)
                self.send(self.neighbours - {sender}, ("go", wave, n, d), GO_SIZE)

    def _maybe_echo(self, wave) -> None:
        w = self.waves[wave]
        if w.waiting or wave in self.outcome:
            return
        self.outcome[wave] = (w.agree, w.subtree)
        if w.parent is None:
            if w.agree and self.go is None:
                self.go = (w.subtree, w.digest)
                self.send(self.neighbours, ("go", wave, w.subtree, w.digest), GO_SIZE)
        else:
            self.send(frozenset({w.parent}), ("echo", wave, w.subtree, w.agree), ECHO_SIZE)

    def finished(self, wave) -> tuple[bool, int] | None:
        """(unanimous, count) once the wave `wave` this robot started is back."""
        return self.outcome.get(wave)
