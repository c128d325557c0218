"""One robot as its own process: its VM on the wall clock, its facts over
Zenoh under the logical fleet's reliable protocol.

`RobotNode` is a host of the VM like the logical fleet (it subclasses
rmr.fleet.fleet.Fleet and runs exactly one local VM); what differs:

* time is the wall clock (clock.WallClock), in ms since the fleet's epoch;
* datagrams of the reliable protocol (rmr/fleet/network.py, unchanged) go
  out as Zenoh samples to `rmr/<fleet>/<dst>/in` and come in on the
  robot's own key (codec.py); in a closed fleet each is signed and checked;
* membership is Zenoh liveliness: each process declares
  `rmr/<fleet>/alive/<robot>/<incarnation>`; when robot M appears or goes,
  this robot gets `alive(R, M)` / `left(R, M)` (prelude predicates);
* actions go to a driver (drivers.py).

Receivers drop and count, never insert: a datagram that does not decode,
is for another fleet or robot, comes from a robot not in the roster, has a
bad signature, belongs to an earlier incarnation, names a predicate the
program cannot send, or repeats a sequence number already delivered.

Invariant: one thread at a time touches the VM and the protocol state: the
robot's loop and Zenoh's datagram callbacks hold the node's lock; other
callbacks post to the clock (clock.py).
"""

from __future__ import annotations

import json
import random
import signal
import threading
import time
from collections import Counter
from dataclasses import dataclass, replace

from rmr.codegen import ir
from rmr.fleet.fleet import Fleet, FleetConfig, FleetLimitError
from rmr.fleet.network import Network
from rmr.net import codec, keys
from rmr.net.auth import Roster, sign, verifies
from rmr.net.clock import WallClock
from rmr.net.session import config as session_config, open_session

STATUS_EVERY_MS = 250      # a robot's status goes out at least this often
STATUS_MIN_MS = 20         # and, when it changed, at most this often (not per datagram)


def sendable_predicates(program: ir.Program) -> frozenset[int]:
    """Every predicate some head can derive: only those may arrive by radio."""
    found: set[int] = set()

    def walk(items) -> None:
        for item in items:
            if isinstance(item, ir.Emit):
                found.add(item.pred)
            elif isinstance(item, ir.Comprehension):
                walk(item.head)

    for rule in program.rules:
        walk(rule.head)
    for a in program.assertions:
        walk(a.violation)
    return frozenset(found)


@dataclass(frozen=True)
class NodeOptions:
    fleet: str
    me: str
    incarnation: int
    epoch: float
    roster: Roster | None = None          # closed fleet when set
    key: object | None = None             # this robot's private key (closed fleet)
    inject_loss: float = 0.0              # tests: drop this share of datagrams at the sender
    driver: str = "logical"               # or "bridge"


class ZenohNetwork(Network):
    """The reliable protocol with Zenoh as its datagram layer."""

    def __init__(self, node: "RobotNode", *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.node = node

    def _datagram(self, src: str, dst: str, packet: tuple) -> None:
        self.stats.datagrams += 1
        loss = self.node.options.inject_loss
        if loss and self.rng.random() < loss:
            self.stats.lost += 1
            return
        self.node.publish_datagram(dst, packet)

    def reset_peer(self, peer: str) -> None:
        """Peer restarted: both links start again at sequence 0; what it had
        not acknowledged is sent again on the new link."""
        me = self.node.options.me
        self._links.pop((peer, me), None)
        old = self._links.pop((me, peer), None)
        if old is not None:
            for seq in sorted(old.unacked):
                out = old.unacked[seq]
                if out.timer is not None:
                    self.queue.cancel(out.timer)
                self.stats.sent -= 1              # counted again by send()
                self.send(me, peer, out.payload)

    def retransmit_now(self, peer: str) -> None:
        """Peer (re)appeared: resend what it has not acknowledged at once."""
        link = self._links.get((self.node.options.me, peer))
        if link is None:
            return
        for seq, out in sorted(link.unacked.items()):
            if out.timer is not None:
                self.queue.cancel(out.timer)
            out.rto = self.config.initial_rto
            self._transmit(self.node.options.me, peer, seq, out)

    def seen(self, src: str, dst: str, seq: int) -> bool:
        link = self._links.get((src, dst))
        return link is not None and (seq < link.expected or seq in link.early)


class RobotNode(Fleet):
    HOST_NAME = "robot process"

    def __init__(self, program, config: FleetConfig, options: NodeOptions, session,
                 trace=None) -> None:
        self.options = options
        self.session = session
        self.rejected: Counter[str] = Counter()
        self.incarnations: dict[str, int] = {}
        self.alive_peers: set[str] = set()
        self.stopping = threading.Event()
        self.lock = threading.RLock()       # one thread at a time in the VM and protocol
        self._last_status = None
        self._last_status_ms = -STATUS_EVERY_MS
        super().__init__(program, config, trace)
        self.sendable = sendable_predicates(program.ir)
        self._alive_pred = program.pred_by_name.get("alive")
        self._left_pred = program.pred_by_name.get("left")
        if options.driver == "bridge":
            from rmr.net.drivers import BridgeDriver
            self.driver = BridgeDriver(self)
        else:
            self.driver = None

    # ------------------------------------------------------------ Fleet hooks

    def _make_queue(self):
        return WallClock(self.options.epoch)

    def _local_robots(self) -> frozenset[str]:
        return frozenset({self.options.me})

    def _make_network(self) -> Network:
        return ZenohNetwork(self, self.queue,
                            random.Random(f"{self.config.seed}:{self.options.me}:loss"),
                            self.config.network, deliver=self._deliver,
                            observe=self._observe_network if self.trace else None)

    def _start_action(self, rid: str, pred: int, args: tuple) -> None:
        if self.driver is not None:
            text = self.program.fact_text(pred, args)
            self.actions[rid].append({"t": self.queue.now / 1000, "action": text})
            self.driver.start(pred, args)
            return
        super()._start_action(rid, pred, args)

    # ------------------------------------------------------------ the wire

    def publish_datagram(self, dst: str, packet: tuple) -> None:
        o = self.options
        kind, seq = packet[0], packet[1]
        fact = None
        if kind == "data":
            pred, args = packet[2]
            fact = (self.program.names[pred], tuple(args))
        d = codec.Datagram(o.fleet, o.me, o.incarnation, dst, self.incarnations.get(dst, 0),
                           kind, seq, fact)
        if o.key is not None:
            d = replace(d, sig=sign(o.key, d.signed_bytes()))
        self.session.put(keys.inbox(o.fleet, dst), codec.encode(d))

    def on_datagram(self, raw: bytes) -> None:
        o = self.options
        try:
            d = codec.decode(raw)
        except codec.WireError as e:
            return self._reject(e.reason)
        if d.fleet != o.fleet:
            return self._reject("other fleet")
        if d.dst != o.me:
            return self._reject("misaddressed")
        if o.roster is not None:
            pub = o.roster.robot_key(d.src)
            if pub is None:
                return self._reject("not in roster")
            if d.sig is None or not verifies(pub, d.signed_bytes(), d.sig):
                return self._reject("bad signature")
        elif d.src not in self.members:
            return self._reject("not a member")
        if d.dinc not in (0, o.incarnation):
            return self._reject("stale incarnation")
        known = self.incarnations.get(d.src)
        if known is not None and d.inc < known:
            return self._reject("replayed")
        if known is not None and d.inc > known:
            self._new_incarnation(d.src, d.inc)
        self.incarnations[d.src] = d.inc
        if d.kind == "ack":
            self.network._receive(d.src, o.me, ("ack", d.seq))
            return
        name, args = d.fact
        pred = self.program.pred_by_name.get(name)
        if pred is None or self.program.names[pred] != name:
            return self._reject("unknown predicate")
        if not _typed(self.program.types[pred], args):
            return self._reject("malformed")
        if args[0] != o.me:
            return self._reject("misaddressed")
        if pred not in self.sendable:
            return self._reject("not sendable")
        if self.network.seen(d.src, o.me, d.seq):
            self.rejected["replayed"] += 1      # acknowledged again, never inserted twice
        self.network._receive(d.src, o.me, ("data", d.seq, (pred, args)))

    def _emit(self, record: dict) -> None:
        if self.trace:      # the wall clock to the microsecond, beside the VM's ms
            self.trace({"t": self.queue.now / 1000,
                        "wall": round(time.time() - self.options.epoch, 6), **record})

    def _reject(self, reason: str) -> None:
        self.rejected[reason] += 1
        self._emit({"event": "rejected", "robot": self.options.me, "reason": reason})

    def _new_incarnation(self, peer: str, inc: int) -> None:
        self.incarnations[peer] = inc
        self.network.reset_peer(peer)

    # ------------------------------------------------------------ membership

    def on_liveliness(self, key: str, put: bool) -> None:
        parts = str(key).split("/")
        if len(parts) != 5:
            return
        peer, inc_text = parts[3], parts[4]
        if peer == self.options.me or not inc_text.isdigit():
            return
        if self.options.roster is not None and peer not in self.options.roster.robots:
            return
        inc = int(inc_text)
        known = self.incarnations.get(peer)
        if put:
            if known is not None and inc > known:
                self._new_incarnation(peer, inc)
            elif known is None:
                self.incarnations[peer] = inc
            if peer not in self.alive_peers:
                self.alive_peers.add(peer)
                self._membership(self._alive_pred, peer)
            self.network.retransmit_now(peer)
        elif known is None or inc >= known:
            if peer in self.alive_peers:
                self.alive_peers.discard(peer)
                self._membership(self._left_pred, peer)

    def _membership(self, pred: int | None, peer: str) -> None:
        self._emit({"event": "alive" if pred == self._alive_pred else "left",
                    "robot": self.options.me, "peer": peer})
        if pred is not None:
            me = self.options.me
            self._activate(me, lambda vm: vm.insert_fact(pred, (me, peer)))

    # ------------------------------------------------------------ progress and state

    def status(self) -> dict:
        vm = self.vms[self.options.me]
        s = self.network.stats
        return {"robot": self.options.me, "inc": self.options.incarnation,
                "pending": self.queue.pending(), "in_flight": self.network.in_flight(),
                "running": self.driver.running() if self.driver else 0,
                "sent": s.sent, "delivered": s.delivered, "events": self.events,
                "firings": vm.firings, "fault": vm.fault.code if vm.fault else None,
                "started": self._started}

    def publish_status(self, force: bool = False) -> None:
        now = self.queue.wall_ms()
        st = self.status()
        changed = st != self._last_status and now - self._last_status_ms >= STATUS_MIN_MS
        if force or changed or now - self._last_status_ms >= STATUS_EVERY_MS:
            self._last_status, self._last_status_ms = st, now
            self.session.put(keys.status(self.options.fleet, self.options.me), json.dumps(st))

    def state(self) -> dict:
        result = self._result(self.queue.wall_ms())
        doc = result.as_json()
        return {"robot": doc["robots"][0], "assertions": doc["assertions"],
                "network": doc["network"], "warnings": doc["warnings"],
                "time": self.queue.wall_ms() / 1000, "events": self.events,
                "rejected": dict(sorted(self.rejected.items())),
                "incarnation": self.options.incarnation}

    # ------------------------------------------------------------ the loop

    _started = False

    def serve(self) -> None:
        """Start the robot, then run events until stopped."""
        o = self.options
        s = self.session
        clock: WallClock = self.queue
        subs = [
            s.declare_subscriber(keys.inbox(o.fleet, o.me),
                                 lambda sample: self.locked(self.on_datagram,
                                                            sample.payload.to_bytes())),
            s.declare_subscriber(keys.control(o.fleet),
                                 lambda sample: self._control(sample.payload.to_bytes())),
            s.liveliness().declare_subscriber(
                keys.alive(o.fleet, "**"),
                lambda sample: clock.post(self.on_liveliness, str(sample.key_expr),
                                          str(sample.kind).endswith("PUT")),
                history=True),
            s.declare_queryable(keys.state(o.fleet, o.me), self._answer_state),
        ]
        if self.driver is not None:
            subs += self.driver.subscribe(s, clock)
        token = s.liveliness().declare_token(f"{keys.alive(o.fleet, o.me)}/{o.incarnation}")
        clock.post(self._start_robot)
        try:
            while not self.stopping.is_set():
                with self.lock:
                    try:
                        clock.run_once(0.0)
                    except FleetLimitError as e:
                        self._limit_reached(e)
                        break
                    self.publish_status()
                clock.wait(0.05)
        finally:
            self.publish_status(force=True)
            token.undeclare()
            for sub in subs:
                try:
                    sub.undeclare()
                except Exception:  # noqa: BLE001 - closing anyway
                    pass

    def locked(self, action, *args) -> None:
        """From a Zenoh thread: run at once, holding the robot's lock (no
        hand-off to the robot's thread, so a datagram costs no wake-up)."""
        with self.lock:
            self.queue.now = max(self.queue.now, self.queue.wall_ms())
            try:
                action(*args)
            except FleetLimitError as e:
                self._limit_reached(e)
        self.queue._wake.set()          # the loop re-reads the next deadline

    limit_error: FleetLimitError | None = None

    def _limit_reached(self, e: FleetLimitError) -> None:
        """A fleet limit (E208-E210: messages in flight, firings per instant)
        ends this robot process with its code, as it ends a logical run."""
        self.limit_error = e
        self._emit({"event": "error", "robot": self.options.me, "code": e.code,
                    "message": e.message})
        self.stopping.set()
        self.queue._wake.set()

    def _start_robot(self) -> None:
        self._start(self.options.me)
        self._started = True

    def _control(self, payload: bytes) -> None:
        if payload.strip() == b"stop":
            self.stopping.set()
            self.queue._wake.set()

    def _answer_state(self, query) -> None:
        # runs on a Zenoh thread: ask the robot's thread and wait for it
        box: list = []
        done = threading.Event()

        def answer() -> None:
            box.append(json.dumps(self.state()))
            done.set()
        self.queue.post(answer)
        if done.wait(5.0):
            query.reply(keys.state(self.options.fleet, self.options.me), box[0])

    def install_signal_handlers(self) -> None:
        def stop(signum, frame):
            self.stopping.set()
            self.queue._wake.set()
        signal.signal(signal.SIGTERM, stop)
        signal.signal(signal.SIGINT, stop)


def _typed(types: tuple[str, ...], args: tuple) -> bool:
    if len(types) != len(args):
        return False
    for t, v in zip(types, args):
        if t == "int" and not (isinstance(v, int) and not isinstance(v, bool)):
            return False
        if t == "float" and not isinstance(v, float):
            return False
        if t == "bool" and not isinstance(v, bool):
            return False
        if t not in ("int", "float", "bool") and (not isinstance(v, str) or isinstance(v, bool)):
            return False
    return True


def new_incarnation() -> int:
    """Grows across restarts of a robot (wall-clock microseconds)."""
    return time.time_ns() // 1000


def open_robot_session(connect=(), listen=(), multicast=False, mode="peer", tls=None):
    return open_session(session_config(mode, connect=connect, listen=listen,
                                       multicast=multicast, tls=tls))
