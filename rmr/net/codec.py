"""Fact messages on the wire: one datagram of the reliable protocol per
Zenoh sample, as canonical JSON, signed when the fleet is closed.

    {"v": 1, "fleet": F, "src": S, "inc": I, "dst": D, "dinc": J,
     "kind": "data" | "ack", "seq": N, "fact": [PRED, [ARG, ...]], "sig": HEX}

`inc` is the sender's incarnation (it grows when a robot process restarts;
a receiver keeps per-incarnation link state, so a restarted robot's
sequence numbers start again at 0 without being taken for replays) and
`dinc` the incarnation of the receiver the sender knows of (0: none yet).
`fact` is present on data datagrams only: the predicate's name and each
argument as [tag, value] with tag i (int32), f (binary32), b (bool),
a (atom, robot or area) or s (string literal). `sig` is the Ed25519
signature of the canonical JSON of every other field.

Invariant: decode() either returns a Datagram whose every field has its
declared type, or raises WireError with the reason counted by receivers;
it never raises anything else, whatever the bytes.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

from rmr.vm.values import INT_MAX, INT_MIN, Text

VERSION = 1
MAX_DATAGRAM = 64 * 1024
KINDS = ("data", "ack")


class WireError(ValueError):
    """A datagram that cannot be taken; `reason` is the counted category."""

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(detail or reason)
        self.reason = reason


@dataclass(frozen=True, slots=True)
class Datagram:
    fleet: str
    src: str
    inc: int
    dst: str
    dinc: int
    kind: str
    seq: int
    fact: tuple[str, tuple] | None = None
    sig: str | None = None

    def body(self) -> dict:
        d = {"v": VERSION, "fleet": self.fleet, "src": self.src, "inc": self.inc,
             "dst": self.dst, "dinc": self.dinc, "kind": self.kind, "seq": self.seq}
        if self.fact is not None:
            d["fact"] = [self.fact[0], [encode_value(v) for v in self.fact[1]]]
        return d

    def signed_bytes(self) -> bytes:
        return canonical(self.body())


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


def encode(d: Datagram) -> bytes:
    body = d.body()
    if d.sig is not None:
        body["sig"] = d.sig
    return canonical(body)


def decode(raw: bytes) -> Datagram:
    if len(raw) > MAX_DATAGRAM:
        raise WireError("malformed", f"datagram of {len(raw)} bytes (limit {MAX_DATAGRAM})")
    try:
        obj = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise WireError("malformed", "not a JSON datagram") from None
    if not isinstance(obj, dict) or obj.get("v") != VERSION:
        raise WireError("malformed", "not an RMR datagram of this version")
    strs = ("fleet", "src", "dst", "kind")
    ints = ("inc", "dinc", "seq")
    if not all(isinstance(obj.get(k), str) for k in strs) or not all(
            isinstance(obj.get(k), int) and not isinstance(obj.get(k), bool) and obj[k] >= 0
            for k in ints):
        raise WireError("malformed", "a header field is missing or of the wrong type")
    if obj["kind"] not in KINDS:
        raise WireError("malformed", f"unknown datagram kind {obj['kind']!r}")
    fact = None
    if obj["kind"] == "data":
        f = obj.get("fact")
        if not (isinstance(f, list) and len(f) == 2 and isinstance(f[0], str)
                and isinstance(f[1], list) and len(f[1]) <= 64):
            raise WireError("malformed", "a data datagram carries [predicate, [args]]")
        fact = (f[0], tuple(decode_value(a) for a in f[1]))
    sig = obj.get("sig")
    if sig is not None and not isinstance(sig, str):
        raise WireError("malformed", "the signature is not a hex string")
    return Datagram(obj["fleet"], obj["src"], obj["inc"], obj["dst"], obj["dinc"],
                    obj["kind"], obj["seq"], fact, sig)
