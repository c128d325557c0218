"""The deadline scheduler on a Zenoh fleet: exclusive areas, leader failover.

The physical host's scheduler (rmr/sim/scheduler.py, thesis §3.4.3) grants
a shared resource to one robot at a time, earliest deadline first, through
a leader; this is the same service for robot processes, with the leader
chosen from the fleet's membership instead of its own heartbeats:

* Programs `include "fleet.rmr".` and start `claim_area(R, A)`: R asks for
  area A alone. The claim completes (inserting `holds(R, A)`) when the
  leader grants A to R; `release_area(R, A)` gives it back (completes at once).
* Order: earliest deadline first, the deadline being R's earliest armed
  time assertion when it claims (none: first come, first served after
  every claim with a deadline), then claim time, then fleet order.
* The leader is the first robot of the fleet's list (`--robots`) that is
  alive in this robot's membership view (liveliness; signed beats in a
  closed fleet, beats.py). When it goes, the next one leads.
* Soft state, so a new leader rebuilds everything: every robot publishes
  its claims and holds on `rmr/<fleet>/sched` every SEND_MS and when they
  change; the leader publishes its grant table the same way. A new leader
  (and every robot just started) first listens for GATHER_MS, keeping the
  holds robots report and granting nothing new, so a grant of the old
  leader still on its way is reported before anything else is granted.
* A robot takes grants only from the robot it sees as leader, and only
  for an area it claims; the leader drops the claims and holds of a robot
  that left.

Messages are canonical JSON (codec.canonical), each with its sender, its
incarnation and a counter; in a closed fleet also "sig", the sender's
Ed25519 signature of the other fields (hex), checked against the roster.
A message that does not parse, verify, or is not newer than the last one
taken from its sender is dropped and counted (its reason).

Invariant: a leader grants an area to at most one robot at a time, and
never while it gathers; a robot holds an area only after a grant of the
robot it sees as leader.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Callable

from cryptography.exceptions import InvalidSignature

from rmr.net import codec

SEND_MS = 250
GATHER_MS = 600
NO_DEADLINE = 2 ** 62             # a claim without an armed time assertion


@dataclass
class Want:
    """A robot's claims (area -> (deadline ms, claimed at ms)) and holds."""
    claims: dict[str, tuple[int, int]] = field(default_factory=dict)
    holds: set[str] = field(default_factory=set)


class Scheduler:
    """One robot's part: its own claims and holds; the grants when it leads.

    The host calls claim/release (actions), on_message (a sample), tick
    (from its loop), membership (when its view changes) and reads
    `granted` (areas to complete as claims) after each."""

    def __init__(self, fleet: str, me: str, order: tuple[str, ...], incarnation: int,
                 publish: Callable[[bytes], None], key=None, public_keys=None,
                 emit: Callable[[dict], None] | None = None) -> None:
        self.fleet, self.me, self.order, self.inc = fleet, me, order, incarnation
        self.publish_raw = publish
        self.key = key                              # closed fleet: sign with it
        self.public_keys = public_keys              # closed fleet: robot -> public key
        self.emit = emit or (lambda record: None)
        self.mine = Want()
        self.alive: set[str] = {me}
        self.leader: str | None = None
        self.leading_since = 0
        self.started_ms: int | None = None
        self.wants: dict[str, Want] = {}            # leader: the other robots' latest
        self.grants: dict[str, str] = {}            # leader: area -> robot
        self.leader_grants: dict[str, str] = {}     # what the leader last said
        self.granted: list[str] = []                # areas granted to me, to complete
        self.rejected: dict[str, int] = {}
        self._last: dict[str, tuple[int, int]] = {}  # sender -> (inc, n) last taken
        self._n = 0
        self._sent_want = self._sent_grants = -SEND_MS
        self._want_dirty = self._grants_dirty = True

    # ------------------------------------------------------------ the robot's actions

    def claim(self, now: int, area: str, deadline_ms: int | None) -> None:
        if area in self.mine.holds:
            self.granted.append(area)                # already holds it
            return
        self.mine.claims.setdefault(area, (NO_DEADLINE if deadline_ms is None else deadline_ms,
                                           now))
        self._want_dirty = True
        self._decide(now)

    def release(self, now: int, area: str) -> None:
        self.mine.claims.pop(area, None)
        if area in self.mine.holds:
            self.mine.holds.discard(area)
            self.emit({"event": "released", "area": area})
        self._want_dirty = True
        self._decide(now)

    def waiting(self) -> int:
        """Claims not granted yet (the robot is busy while there are some)."""
        return len(self.mine.claims)

    # ------------------------------------------------------------ membership

    def membership(self, now: int, alive: set[str]) -> None:
        self.alive = set(alive) | {self.me}
        for rid in list(self.wants):
            if rid not in self.alive:
                del self.wants[rid]                  # its claims and holds are void
        self._decide(now)

    def _elect(self, now: int) -> None:
        leader = next((r for r in self.order if r in self.alive), self.me)
        if leader != self.leader:
            self.leader = leader
            self.leader_grants = {}
            self.emit({"event": "leader", "leader": leader})
            if leader == self.me:
                self.leading_since = now
                self.grants = {}
                self._grants_dirty = True

    # ------------------------------------------------------------ messages

    def on_message(self, now: int, raw: bytes) -> None:
        msg = self._parse(raw)
        if msg is None:
            return
        sender = msg["robot"]
        if msg["k"] == "want":
            self.wants[sender] = Want(
                {a: (d, t) for a, d, t in msg["claims"]}, set(msg["holds"]))
        elif sender == self.leader:
            self.leader_grants = {a: r for a, r in msg["grants"]}
        self._decide(now)

    def _parse(self, raw: bytes) -> dict | None:
        try:
            msg = json.loads(raw.decode("utf-8")) if len(raw) <= 64 * 1024 else None
        except (UnicodeDecodeError, ValueError, RecursionError):
            msg = None
        if not _well_formed(msg) or msg["fleet"] != self.fleet:
            return self._reject("malformed")
        sender = msg["robot"]
        if sender == self.me:
            return None                              # our own, looped back
        if sender not in self.order:
            return self._reject("not a member")
        if self.public_keys is not None:
            sig = msg.pop("sig", None)
            pub = self.public_keys.get(sender)
            if pub is None:
                return self._reject("not in roster")
            try:
                pub.verify(bytes.fromhex(sig), codec.canonical(msg))
            except (InvalidSignature, ValueError, TypeError):
                return self._reject("bad signature")
        stamp = (msg["inc"], msg["n"])
        if stamp <= self._last.get(sender, (-1, -1)):
            return self._reject("replayed")
        self._last[sender] = stamp
        if sender not in self.alive:
            return None                              # not (yet) a member in our view
        return msg

    def _reject(self, reason: str) -> None:
        self.rejected[reason] = self.rejected.get(reason, 0) + 1
        self.emit({"event": "rejected", "reason": f"scheduler: {reason}"})
        return None

    # ------------------------------------------------------------ deciding

    def tick(self, now: int) -> None:
        if self.started_ms is None:
            self.started_ms = now
        self._decide(now)

    def _decide(self, now: int) -> None:
        if self.started_ms is None:
            self.started_ms = now
        self._elect(now)
        if self.leader == self.me:
            self._lead(now)
            self.leader_grants = dict(self.grants)
        for area, robot in self.leader_grants.items():
            if robot == self.me and area in self.mine.claims:
                del self.mine.claims[area]
                self.mine.holds.add(area)
                self.granted.append(area)
                self._want_dirty = True
                self.emit({"event": "granted", "area": area, "by": self.leader})
        if self._want_dirty or now - self._sent_want >= SEND_MS:
            self._send(now, {"k": "want", "claims": sorted([a, d, t] for a, (d, t)
                                                           in self.mine.claims.items()),
                             "holds": sorted(self.mine.holds)})
            self._sent_want, self._want_dirty = now, False
        if self.leader == self.me and (self._grants_dirty or now - self._sent_grants >= SEND_MS):
            self._send(now, {"k": "grant", "grants": sorted([a, r] for a, r in self.grants.items())})
            self._sent_grants, self._grants_dirty = now, False

    def _lead(self, now: int) -> None:
        wants = {**self.wants, self.me: self.mine}
        gathering = now - max(self.leading_since, self.started_ms) < GATHER_MS
        areas = {a for w in wants.values() for a in (*w.claims, *w.holds)}
        rank = {r: i for i, r in enumerate(self.order)}
        new: dict[str, str] = {}
        for area in sorted(areas):
            holders = [r for r, w in wants.items() if area in w.holds]
            current = self.grants.get(area)
            if holders:
                new[area] = current if current in holders else min(holders, key=rank.get)
            elif current is not None and area in wants.get(current, Want()).claims:
                new[area] = current                  # granted, not yet taken
            elif not gathering:
                claimants = [(d, t, rank[r], r) for r, w in wants.items()
                             for a, (d, t) in w.claims.items() if a == area]
                if claimants:
                    new[area] = min(claimants)[3]
        if new != self.grants:
            self.grants = new
            self._grants_dirty = True

    def _send(self, now: int, body: dict) -> None:
        self._n += 1
        msg = {**body, "fleet": self.fleet, "robot": self.me, "inc": self.inc, "n": self._n}
        if self.key is not None:
            msg["sig"] = self.key.sign(codec.canonical(msg)).hex()
        self.publish_raw(codec.canonical(msg))


def _well_formed(msg) -> bool:
    if not (isinstance(msg, dict) and msg.get("k") in ("want", "grant")
            and isinstance(msg.get("fleet"), str) and isinstance(msg.get("robot"), str)
            and all(isinstance(msg.get(k), int) and not isinstance(msg.get(k), bool)
                    for k in ("inc", "n"))):
        return False
    if msg["k"] == "want":
        claims, holds = msg.get("claims"), msg.get("holds")
        return (isinstance(claims, list) and len(claims) <= 256
                and all(isinstance(c, list) and len(c) == 3 and isinstance(c[0], str)
                        and all(isinstance(x, int) and not isinstance(x, bool) for x in c[1:])
                        for c in claims)
                and isinstance(holds, list) and len(holds) <= 256
                and all(isinstance(h, str) for h in holds))
    grants = msg.get("grants")
    return (isinstance(grants, list) and len(grants) <= 1024
            and all(isinstance(g, list) and len(g) == 2 and all(isinstance(x, str) for x in g)
                    for g in grants))
