"""Membership of a closed fleet: signed heartbeats instead of liveliness.

Zenoh liveliness tokens are not authenticated: anyone who reaches the
network can declare `rmr/<fleet>/alive/r3/…` or make one vanish. So in a
closed fleet (a roster) membership comes from beats that each robot
signs with its own key and publishes on `rmr/<fleet>/<robot>/beat` every
BEAT_MS, and once more, marked leaving, when it exits cleanly:

    magic "RB" | version u8 (1) | flags u8 (bit 0: leaving) | inc u64 | n u64 | t i64
    fleet str8 | robot str8 | the 64-byte Ed25519 signature of every byte before it

`inc` is the robot's incarnation, `n` counts its beats (from 1, per
incarnation) and `t` is its clock (ms since the fleet's epoch) when it
sent the beat. A receiver takes a beat only if it decodes, is for its
fleet, comes from a roster robot other than itself, verifies under that
robot's roster key, is fresh (`t` within FRESH_MS of its own clock: the
fleet shares an epoch, clocks are synchronised) and is newer than every
beat taken from that robot (a higher incarnation, or the same one and a
higher `n`). So a forged, altered or replayed beat changes nothing; it is
counted. A robot is alive from its first beat taken, and left on a signed
leaving beat or when no beat has been taken from it for TIMEOUT_MS.

Invariant: Membership.beat() and expire() return what changed and
nothing else; decode_beat() raises only BeatError, whatever the bytes.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from cryptography.exceptions import InvalidSignature

BEAT_MS = 200
TIMEOUT_MS = 1000          # a kill -9 is seen within TIMEOUT_MS + BEAT_MS
FRESH_MS = 3000
VERSION = 1
LEAVING = 1
SIG_LEN = 64

_HEAD = struct.Struct("<2sBBQQq")


class BeatError(ValueError):
    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


@dataclass(frozen=True, slots=True)
class Beat:
    fleet: str
    robot: str
    inc: int
    n: int
    t: int
    leaving: bool
    signed: bytes
    sig: bytes


def _str8(s: str) -> bytes:
    b = s.encode("utf-8")
    return bytes((len(b),)) + b


def encode_beat(fleet: str, robot: str, inc: int, n: int, t: int, leaving: bool, key) -> bytes:
    body = _HEAD.pack(b"RB", VERSION, LEAVING if leaving else 0, inc, n, t) \
        + _str8(fleet) + _str8(robot)
    return body + key.sign(body)


def decode_beat(raw: bytes) -> Beat:
    if len(raw) > 1024:
        raise BeatError("malformed")
    try:
        magic, version, flags, inc, n, t = _HEAD.unpack_from(raw, 0)
        if magic != b"RB" or version != VERSION or flags & ~LEAVING:
            raise BeatError("malformed")
        pos = _HEAD.size
        names = []
        for _ in range(2):
            k = raw[pos]
            names.append(raw[pos + 1:pos + 1 + k].decode("utf-8"))
            pos += 1 + k
        if pos + SIG_LEN != len(raw) or not all(names):
            raise BeatError("malformed")
    except (struct.error, IndexError, UnicodeDecodeError):
        raise BeatError("malformed") from None
    return Beat(names[0], names[1], inc, n, t, bool(flags & LEAVING), bytes(raw[:pos]),
                bytes(raw[pos:]))


@dataclass(slots=True)
class _Peer:
    inc: int
    n: int
    heard_ms: int            # the receiver's clock when the last beat was taken
    alive: bool = True


class Membership:
    """One robot's view of the closed fleet's membership, from beats."""

    def __init__(self, fleet: str, me: str, public_keys: dict) -> None:
        self.fleet = fleet
        self.me = me
        self.public_keys = public_keys          # robot -> Ed25519PublicKey (the roster)
        self.peers: dict[str, _Peer] = {}

    def beat(self, raw: bytes, now_ms: int) -> tuple[str, str, int] | str:
        """A beat received: ("alive" | "left", robot, inc) when it changes the
        membership, "" when it only refreshes it, else the rejection reason."""
        try:
            b = decode_beat(raw)
        except BeatError as e:
            return e.reason
        if b.fleet != self.fleet:
            return "other fleet"
        if b.robot == self.me:
            return "" if b.inc else "malformed"     # our own beat, looped back
        pub = self.public_keys.get(b.robot)
        if pub is None:
            return "not in roster"
        try:
            pub.verify(b.sig, b.signed)
        except InvalidSignature:
            return "bad signature"
        if abs(b.t - now_ms) > FRESH_MS:
            return "stale beat"
        p = self.peers.get(b.robot)
        if p is not None and (b.inc < p.inc or (b.inc == p.inc and b.n <= p.n)):
            return "replayed"
        if b.leaving:
            self.peers[b.robot] = _Peer(b.inc, b.n, now_ms, alive=False)
            return ("left", b.robot, b.inc) if p is not None and p.alive else ""
        self.peers[b.robot] = _Peer(b.inc, b.n, now_ms)
        if p is None or not p.alive or b.inc != p.inc:
            return ("alive", b.robot, b.inc)
        return ""

    def expire(self, now_ms: int) -> list[tuple[str, str, int]]:
        """Robots silent for TIMEOUT_MS: left."""
        gone = []
        for rid, p in self.peers.items():
            if p.alive and now_ms - p.heard_ms > TIMEOUT_MS:
                p.alive = False
                gone.append(("left", rid, p.inc))
        return gone
