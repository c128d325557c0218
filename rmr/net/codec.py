"""Fact messages on the wire: one datagram of the reliable protocol per
Zenoh sample, struct-packed (little-endian), signed when the fleet is closed.

    magic "RM" | version u8 (2) | kind u8 | flags u8 | inc u64 | dinc u64 | seq u64
    acks only (flags bit 1): ack u64
    fleet str8 | src str8 | dst str8
    data only: predicate str8 | argc u8 | argc x (tag u8, value)
    signed only (flags bit 0): the 64-byte Ed25519 signature of every byte before it

str8 is a u8 length and UTF-8; tag `i` is an int32, `f` a binary64, `b` a
u8 (0/1), `a` (atom, robot or area) and `s` (string literal) a u16 length
and UTF-8. kind 0 is data, 1 an ack. A data datagram may carry an
acknowledgement too (flags bit 1: the sequence number `ack` it
acknowledges on the reverse link), so a fact answered at once costs one
datagram instead of two. `inc` is the sender's incarnation (it
grows when a robot process restarts; a receiver keeps per-incarnation link
state, so a restarted robot's sequence numbers start again at 0 without
being taken for replays) and `dinc` the incarnation of the receiver the
sender knows of (0: none yet). The signature covers exactly the bytes sent
before it, so what is checked is what was received.

Invariant: decode() either returns a Datagram whose every field has its
declared type and bounds, or raises WireError with the reason counted by
receivers; it never raises anything else, whatever the bytes (bounded:
at most MAX_DATAGRAM bytes, MAX_ARGS arguments).

The JSON helpers (canonical, encode_value, decode_value) are the bridge
driver's (drivers.py), whose messages stay JSON for firmware and ROS 2.
"""

from __future__ import annotations

import json
import math
import struct
from typing import NamedTuple

from rmr.vm.values import INT_MAX, INT_MIN, Text

VERSION = 2
MAGIC = b"RM"
MAX_DATAGRAM = 64 * 1024
MAX_ARGS = 64
SIG_LEN = 64
KINDS = ("data", "ack")
SIGNED = 1
ACKS = 2

_HEAD = struct.Struct("<2sBBBQQQ")        # magic, version, kind, flags, inc, dinc, seq
_ACK = struct.Struct("<Q")
_I32 = struct.Struct("<i")
_F64 = struct.Struct("<d")
_U16 = struct.Struct("<H")
NAMES_CACHED = 1024               # decoded (fleet, src, dst) headers kept, by their bytes
_NAMES: dict[bytes, tuple[str, str, str]] = {}


class WireError(ValueError):
    """A datagram that cannot be taken; `reason` is the counted category."""

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(detail or reason)
        self.reason = reason


class Datagram(NamedTuple):          # a tuple: cheap to make, one per datagram
    fleet: str
    src: str
    inc: int
    dst: str
    dinc: int
    kind: str
    seq: int
    fact: tuple[str, tuple] | None = None
    sig: bytes | None = None          # decoded: the signature received
    signed: bytes = b""               # decoded: the bytes the signature covers
    ack: int | None = None            # data only: a piggybacked ack of the reverse link


def _str8(s: str) -> bytes:
    b = s.encode("utf-8")
    if len(b) > 255:
        raise WireError("malformed", "a name longer than 255 bytes")
    return bytes((len(b),)) + b


def _value(v) -> bytes:
    if isinstance(v, bool):
        return b"b\x01" if v else b"b\x00"
    if isinstance(v, int):
        return b"i" + _I32.pack(v)
    if isinstance(v, float):
        return b"f" + _F64.pack(v)
    b = str(v).encode("utf-8")
    return (b"s" if isinstance(v, Text) else b"a") + _U16.pack(len(b)) + b


def header(fleet: str, src: str, dst: str) -> bytes:
    """The names part of a datagram: constant per link, so senders cache it."""
    return _str8(fleet) + _str8(src) + _str8(dst)


def fact_bytes(pred: str, args: tuple) -> bytes:
    return _str8(pred) + bytes((len(args),)) + b"".join(_value(v) for v in args)


def pack(kind: int, flags: int, inc: int, dinc: int, seq: int, names: bytes,
         fact: bytes = b"", ack: int | None = None) -> bytes:
    """A datagram's bytes before any signature (the sender's fast path)."""
    if ack is None:
        return _HEAD.pack(MAGIC, VERSION, kind, flags, inc, dinc, seq) + names + fact
    return _HEAD.pack(MAGIC, VERSION, kind, flags | ACKS, inc, dinc, seq) + _ACK.pack(ack) \
        + names + fact


def encode(d: Datagram, key=None) -> bytes:
    """The bytes of `d`; signed by `key` (an Ed25519 private key) when given."""
    fact = fact_bytes(*d.fact) if d.kind == "data" and d.fact is not None else b""
    body = pack(KINDS.index(d.kind), SIGNED if key is not None else 0, d.inc, d.dinc, d.seq,
                header(d.fleet, d.src, d.dst), fact, d.ack if d.kind == "data" else None)
    return body + key.sign(body) if key is not None else body


def decode(raw: bytes) -> Datagram:
    if len(raw) > MAX_DATAGRAM:
        raise WireError("malformed", f"datagram of {len(raw)} bytes (limit {MAX_DATAGRAM})")
    try:
        return _decode(raw)
    except WireError:
        raise
    except (struct.error, UnicodeDecodeError, IndexError, ValueError):
        raise WireError("malformed", "a truncated or malformed datagram") from None


def _decode(raw: bytes) -> Datagram:
    magic, version, kind, flags, inc, dinc, seq = _HEAD.unpack_from(raw, 0)
    if magic != MAGIC or version != VERSION:
        raise WireError("malformed", "not an RMR datagram of this version")
    if kind > 1 or flags & ~(SIGNED | ACKS) or (flags & ACKS and kind != 0):
        raise WireError("malformed", "unknown datagram kind or flags")
    end = len(raw)
    sig = None
    if flags & SIGNED:
        end -= SIG_LEN
        if end < _HEAD.size:
            raise WireError("malformed", "a signed datagram shorter than its signature")
        sig = bytes(raw[end:])
    pos = _HEAD.size
    ack = None
    if flags & ACKS:
        ack = _ACK.unpack_from(raw, pos)[0]
        pos += _ACK.size
    n1 = raw[pos]
    n2 = raw[pos + 1 + n1]
    n3 = raw[pos + 2 + n1 + n2]
    after = pos + 3 + n1 + n2 + n3
    names_raw = raw[pos:after]
    names = _NAMES.get(names_raw)
    if names is None:                 # a link not seen yet: decode and remember it
        names = (raw[pos + 1:pos + 1 + n1].decode("utf-8"),
                 raw[pos + 2 + n1:pos + 2 + n1 + n2].decode("utf-8"),
                 raw[pos + 3 + n1 + n2:after].decode("utf-8"))
        if after > end or not all(names):
            raise WireError("malformed", "a header field is missing")
        if len(_NAMES) >= NAMES_CACHED:
            _NAMES.clear()
        _NAMES[bytes(names_raw)] = names
    elif after > end:
        raise WireError("malformed", "a header field is missing")
    pos = after
    fact = None
    if kind == 0:
        n = raw[pos]
        pred = raw[pos + 1:pos + 1 + n].decode("utf-8")
        pos += 1 + n
        argc = raw[pos]
        pos += 1
        if argc > MAX_ARGS or not pred:
            raise WireError("malformed", "a data datagram carries a predicate and its arguments")
        args = []
        for _ in range(argc):
            tag = raw[pos]
            pos += 1
            if tag == 0x69:                                   # i
                args.append(_I32.unpack_from(raw, pos)[0])
                pos += 4
            elif tag == 0x66:                                 # f
                v = _F64.unpack_from(raw, pos)[0]
                if not math.isfinite(v):
                    raise WireError("malformed", "a float argument is not finite")
                args.append(v)
                pos += 8
            elif tag == 0x62:                                 # b
                b = raw[pos]
                if b > 1:
                    raise WireError("malformed", "a bool argument is neither 0 nor 1")
                args.append(b == 1)
                pos += 1
            elif tag in (0x61, 0x73):                         # a, s
                n = _U16.unpack_from(raw, pos)[0]
                text = raw[pos + 2:pos + 2 + n].decode("utf-8")
                if len(text.encode("utf-8")) != n or (tag == 0x61 and not text):
                    raise WireError("malformed", "a truncated or empty name")
                args.append(Text(text) if tag == 0x73 else text)
                pos += 2 + n
            else:
                raise WireError("malformed", f"unknown argument tag {tag}")
        fact = (pred, tuple(args))
    if pos != end:
        raise WireError("malformed", "a datagram's length does not match its fields")
    return Datagram(names[0], names[1], inc, names[2], dinc, KINDS[kind], seq, fact, sig,
                    bytes(raw[:end]) if sig is not None else b"", ack)


# ------------------------------------------------------------------ JSON (bridge driver)

def canonical(obj) -> bytes:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=False,
                      allow_nan=False).encode("utf-8")


def encode_value(v) -> list:
    if isinstance(v, bool):
        return ["b", v]
    if isinstance(v, int):
        return ["i", v]
    if isinstance(v, float):
        return ["f", v]
    if isinstance(v, Text):
        return ["s", str(v)]
    return ["a", str(v)]


def decode_value(item):
    if not (isinstance(item, list) and len(item) == 2 and isinstance(item[0], str)):
        raise WireError("malformed", "an argument is not [tag, value]")
    tag, v = item
    if tag == "b" and isinstance(v, bool):
        return v
    if tag == "i" and isinstance(v, int) and not isinstance(v, bool) and INT_MIN <= v <= INT_MAX:
        return v
    if tag == "f" and isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
        return float(v)
    if tag == "s" and isinstance(v, str):
        return Text(v)
    if tag == "a" and isinstance(v, str) and v:
        return v
    raise WireError("malformed", f"argument {item!r} is not a valid {tag!r} value")
