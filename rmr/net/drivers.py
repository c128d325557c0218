"""Action drivers of a robot process.

The logical driver is the logical fleet's own (rmr/fleet/fleet.py: `moveto`
takes the world's travel time, any other action is recorded with W200 and
never completes). The bridge hands every action to the robot's own
firmware or a ROS 2 node over Zenoh and waits for its completion:

    rmr/<fleet>/<robot>/action   {"id": N, "action": NAME, "args": [[tag, value], ...]}
    rmr/<fleet>/<robot>/done     {"id": N}                      -> what the action ensures
    rmr/<fleet>/<robot>/sense    {"op": "insert" | "retract", "fact": [NAME, [[tag, value], ...]]}

In a closed fleet `done` and `sense` messages carry "sig", the Ed25519
signature by the robot's own key of the canonical JSON of the other
fields (codec.canonical); one that does not verify is dropped and counted.
"""

from __future__ import annotations

import json

from rmr.net import codec, keys
from rmr.net.auth import sign, verifies


class BridgeDriver:
    def __init__(self, node) -> None:
        self.node = node
        self.pending: dict[int, tuple[int, tuple]] = {}
        self._next = 0

    def running(self) -> int:
        return len(self.pending)

    def start(self, pred: int, args: tuple) -> None:
        o = self.node.options
        self._next += 1
        self.pending[self._next] = (pred, args)
        msg = {"id": self._next, "action": self.node.program.names[pred],
               "args": [codec.encode_value(v) for v in args]}
        if o.key is not None:
            msg["sig"] = sign(o.key, codec.canonical(msg))
        self.node.session.put(keys.action(o.fleet, o.me), json.dumps(msg))

    def subscribe(self, session, clock) -> list:
        o = self.node.options
        return [
            session.declare_subscriber(keys.done(o.fleet, o.me),
                                       lambda s: clock.post(self.on_done, s.payload.to_bytes())),
            session.declare_subscriber(keys.sense(o.fleet, o.me),
                                       lambda s: clock.post(self.on_sense, s.payload.to_bytes())),
        ]

    def _message(self, raw: bytes) -> dict | None:
        try:
            msg = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, ValueError, RecursionError):
            msg = None
        if not isinstance(msg, dict):
            self.node._reject("malformed")
            return None
        roster = self.node.options.roster
        if roster is not None:
            sig = msg.pop("sig", None)
            pub = roster.robot_key(self.node.options.me)
            if not isinstance(sig, str) or pub is None or not verifies(pub, codec.canonical(msg), sig):
                self.node._reject("bad signature")
                return None
        return msg

    def on_done(self, raw: bytes) -> None:
        msg = self._message(raw)
        if msg is None:
            return
        job = self.pending.pop(msg.get("id"), None) if isinstance(msg.get("id"), int) else None
        if job is None:
            self.node._reject("unknown action")
            return
        pred, args = job
        self.node._complete(self.node.options.me, pred, args)

    def on_sense(self, raw: bytes) -> None:
        msg = self._message(raw)
        if msg is None:
            return
        fact = msg.get("fact")
        op = msg.get("op")
        try:
            if op not in ("insert", "retract") or not (isinstance(fact, list) and len(fact) == 2
                                                       and isinstance(fact[1], list)):
                raise codec.WireError("malformed")
            args = tuple(codec.decode_value(a) for a in fact[1])
        except codec.WireError:
            self.node._reject("malformed")
            return
        me = self.node.options.me
        pred = self.node.program.pred_by_name.get(fact[0]) if isinstance(fact[0], str) else None
        if pred is None or not args or args[0] != me or self.node.program.persistent[pred] and op == "retract":
            self.node._reject("malformed")
            return
        if op == "insert":
            self.node._activate(me, lambda vm: vm.insert_fact(pred, args))
        else:
            self.node._activate(me, lambda vm: vm.retract_fact(pred, args))
