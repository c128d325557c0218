"""One robot as its own process: its VM on the wall clock, its facts over
Zenoh under the logical fleet's reliable protocol.

`RobotNode` is a host of the VM like the logical fleet (it subclasses
rmr.fleet.fleet.Fleet and runs exactly one local VM); what differs:

* time is the wall clock (clock.WallClock), in ms since the fleet's epoch;
* datagrams of the reliable protocol (rmr/fleet/network.py) go out as
  Zenoh samples to `rmr/<fleet>/<dst>/in` and come in on the robot's own
  key (codec.py, binary); in a closed fleet each is signed and checked. A
  datagram is handled on Zenoh's thread (no hand-off): decoded, checked,
  delivered, the VM run, and only then acknowledged; retransmission
  timers never wake the loop (the ack cancels them first);
* membership is Zenoh liveliness: each process declares
  `rmr/<fleet>/alive/<robot>/<incarnation>`; when robot M appears or goes,
  this robot gets `alive(R, M)` / `left(R, M)` (fleet.rmr). A closed fleet
  takes signed beats instead (beats.py), since anyone can declare a token;
* `claim_area(R, A)` / `release_area(R, A)` (fleet.rmr) go to the scheduler service
  (scheduler.py), whose leader is the first live robot of the fleet;
* other actions go to a driver (drivers.py).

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
import sys
import threading
import time
from collections import Counter
from dataclasses import dataclass

from cryptography.exceptions import InvalidSignature

from rmr.codegen import ir
from rmr.fleet.fleet import Fleet, FleetConfig, FleetLimitError
from rmr.fleet.network import Network
from rmr.net import beats, codec, keys
from rmr.net.auth import Roster, public_key
from rmr.net.clock import WallClock
from rmr.net.scheduler import Scheduler
from rmr.net.session import config as session_config, open_session

STATUS_EVERY_MS = 250      # a robot's status goes out at least this often
TRACE_FLUSH_S = 0.5        # a trace is written this often, when no datagram came
TRACE_QUIET_MS = 100       # for this long
TRACE_HELD = 200_000       # records; more are written at once
CONFIRM_S = 0.5            # a liveliness DELETE is confirmed by a query this long
SWITCH_INTERVAL_S = 0.0005  # the robot's loop yields the GIL to a datagram this soon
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
        self.held_acks: list | None = None     # acks of the datagram being handled

    def _datagram(self, src: str, dst: str, packet: tuple) -> None:
        self.stats.datagrams += 1
        loss = self.node.options.inject_loss
        if loss and self.rng.random() < loss:
            self.stats.lost += 1
            return
        if self.held_acks is not None and packet[0] == "ack":
            self.held_acks.append((dst, packet))
            return
        self.node.publish_datagram(dst, packet)

    def _transmit(self, src: str, dst: str, seq: int, out) -> None:
        # as Network's, but a retransmission timer never wakes the robot's
        # loop early (clock.py: lazy); the ack normally cancels it first
        self._datagram(src, dst, ("data", seq, out.payload))
        out.timer = self.queue.schedule(self.queue.now + out.rto, self._timeout, src, dst, seq,
                                        lazy=True)

    def piggyback(self, peer: str) -> int | None:
        """An ack held for `peer`, to ride on a data datagram going there."""
        held = self.held_acks
        if held:
            for i, (dst, ack) in enumerate(held):
                if dst == peer:
                    del held[i]
                    return ack[1]
        return None

    def receive_data(self, src: str, dst: str, packet: tuple) -> None:
        """A data datagram: delivered (and the VM run) first, acknowledged
        right after, so the ack costs nothing on the fact's way; a fact sent
        back to `src` meanwhile carries the ack (piggyback)."""
        self.held_acks = []
        try:
            self._receive(src, dst, packet)
        finally:
            held, self.held_acks = self.held_acks, None
            for peer, ack in held:
                self.node.publish_datagram(peer, ack)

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
        self._peers: dict[str, tuple] = {}          # dst -> (cached names, publisher)
        self._last_datagram_ms = -TRACE_QUIET_MS
        self._public_keys = ({rid: public_key(k) for rid, k in options.roster.robots.items()}
                             if options.roster is not None else {})
        # closed fleet: membership from signed beats, not from liveliness
        self.beats = (beats.Membership(options.fleet, options.me, self._public_keys)
                      if options.roster is not None and options.key is not None else None)
        self._beats_sent = 0
        self._last_beat_ms = -beats.BEAT_MS
        self._beat_pub = None
        super().__init__(program, config, trace)
        if isinstance(trace, TraceBuffer):
            trace.program = program
        self.sendable = sendable_predicates(program.ir)
        self._alive_pred = program.pred_by_name.get("alive")
        self._left_pred = program.pred_by_name.get("left")
        self.scheduler = None
        self._sched_pub = None
        self._sched_actions: tuple[int, ...] = ()
        claim = program.pred_by_name.get("claim_area")
        release = program.pred_by_name.get("release_area")
        if claim is not None and release is not None and program.is_action[claim] \
                and program.is_action[release]:
            # fleet.rmr's exclusive areas: the scheduler service (scheduler.py)
            self.scheduler = Scheduler(
                options.fleet, options.me, config.robots, options.incarnation,
                lambda raw: self._sched_pub.put(raw) if self._sched_pub is not None else None,
                key=options.key if self.beats is not None else None,
                public_keys=self._public_keys if self.beats is not None else None,
                emit=lambda rec: self._emit({"robot": options.me, **rec}))
            self._claim, self._sched_actions = claim, (claim, release)
            self.hosted[claim] = self._claim_action
            self.hosted[release] = self._release_action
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
        if self.driver is not None and pred not in self._sched_actions:
            text = self.program.fact_text(pred, args)
            self.actions[rid].append({"t": self.queue.now / 1000, "action": text})
            self.driver.start(pred, args)
            return
        super()._start_action(rid, pred, args)

    # ------------------------------------------------------------ exclusive areas

    def _claim_action(self, rid: str, pred: int, args: tuple) -> None:
        deadlines = [d for _, _, _, d in self.vms[rid].armed()]
        self._scheduled(self.scheduler.claim, args[1], min(deadlines) if deadlines else None)

    def _release_action(self, rid: str, pred: int, args: tuple) -> None:
        self._scheduled(self.scheduler.release, args[1])
        self.queue.after(0, self._complete, rid, pred, args)

    def _scheduled(self, call, *args) -> None:
        """Call the scheduler; complete the claims it granted (as events, so
        never inside another activation)."""
        call(self.queue.wall_ms(), *args)
        me = self.options.me
        while self.scheduler.granted:
            area = self.scheduler.granted.pop(0)
            self.queue.after(0, self._complete, me, self._claim, (me, area))

    def on_sched(self, raw: bytes) -> None:
        self._scheduled(self.scheduler.on_message, raw)

    # ------------------------------------------------------------ the wire

    def publish_datagram(self, dst: str, packet: tuple) -> None:
        """The sender's fast path: cached names and publisher per peer, one
        struct pack, one signature over exactly the bytes sent."""
        o = self.options
        peer = self._peers.get(dst)
        if peer is None:
            peer = self._peers[dst] = (codec.header(o.fleet, o.me, dst),
                                       self.session.declare_publisher(keys.inbox(o.fleet, dst)))
        names, publisher = peer
        flags = codec.SIGNED if o.key is not None else 0
        if packet[0] == "data":
            pred, args = packet[2]
            raw = codec.pack(0, flags, o.incarnation, self.incarnations.get(dst, 0), packet[1],
                             names, codec.fact_bytes(self.program.names[pred], args),
                             self.network.piggyback(dst))
        else:
            raw = codec.pack(1, flags, o.incarnation, self.incarnations.get(dst, 0), packet[1],
                             names)
        if flags:
            raw += o.key.sign(raw)
        publisher.put(raw)

    def on_datagram(self, raw: bytes) -> None:
        o = self.options
        self._last_datagram_ms = self.queue.now
        try:
            d = codec.decode(raw)
        except codec.WireError as e:
            return self._reject(e.reason)
        if d.fleet != o.fleet:
            return self._reject("other fleet")
        if d.dst != o.me:
            return self._reject("misaddressed")
        if o.roster is not None:
            pub = self._public_keys.get(d.src)
            if pub is None:
                return self._reject("not in roster")
            if d.sig is None or not _verifies(pub, d.signed, d.sig):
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
        if d.ack is not None:
            self.network._receive(d.src, o.me, ("ack", d.ack))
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
        self.network.receive_data(d.src, o.me, ("data", d.seq, (pred, args)))

    def _emit(self, record: dict) -> None:
        if self.trace:      # the wall clock to the microsecond, beside the VM's ms
            self.trace({"t": self.queue.now / 1000,
                        "wall": round(time.time() - self.options.epoch, 6), **record})

    def _observe_network(self, kind: str, **fields) -> None:
        # as Fleet's, but the fact's text is made when the trace is written
        record = {"event": kind, "robot": fields.pop("src"), "to": fields.pop("dst"), **fields}
        if isinstance(self.trace, TraceBuffer):
            self._emit(record)
        else:
            payload = record.pop("payload", None)
            if payload is not None:
                record["fact"] = self.program.fact_text(*payload)
            self._emit(record)

    def _reject(self, reason: str) -> None:
        self.rejected[reason] += 1
        self._emit({"event": "rejected", "robot": self.options.me, "reason": reason})

    def _new_incarnation(self, peer: str, inc: int) -> None:
        self.incarnations[peer] = inc
        self.network.reset_peer(peer)

    # ------------------------------------------------------------ membership

    def on_liveliness(self, key: str, put: bool) -> None:
        """Open fleet: liveliness is the membership. A closed fleet ignores
        it (anyone can declare a token) and takes signed beats instead."""
        if self.beats is not None:
            return
        parts = str(key).split("/")
        if len(parts) != 5:
            return
        peer, inc_text = parts[3], parts[4]
        if peer == self.options.me or not inc_text.isdigit() or peer not in self.members:
            return
        if put:
            self._peer_up(peer, int(inc_text))
        else:
            self._peer_down(peer, int(inc_text))

    def _liveliness_sample(self, sample) -> None:
        key = str(sample.key_expr)
        if str(sample.kind).endswith("PUT"):
            self.queue.post(self.on_liveliness, key, True)
        else:
            threading.Thread(target=self._confirm_gone, args=(key,), daemon=True).start()

    def _confirm_gone(self, key: str) -> None:
        """A token's DELETE is taken only when a liveliness query confirms
        it: Zenoh (1.x, peers behind a router) sometimes drops a route to a
        token that is still declared, and says DELETE for it."""
        try:
            still = any(r.ok is not None
                        for r in self.session.liveliness().get(key, timeout=CONFIRM_S))
        except Exception:  # noqa: BLE001 - a closing session: the token is gone for us
            still = False
        if not still:
            self.queue.post(self.on_liveliness, key, False)

    def on_beat(self, raw: bytes) -> None:
        """Closed fleet: a signed beat (beats.py)."""
        change = self.beats.beat(raw, self.queue.wall_ms())
        if isinstance(change, str):
            if change:
                self._reject(change)
            return
        kind, peer, inc = change
        if peer not in self.members:
            return self._reject("not a member")
        (self._peer_up if kind == "alive" else self._peer_down)(peer, inc)

    def _peer_up(self, peer: str, inc: int) -> None:
        known = self.incarnations.get(peer)
        if known is not None and inc > known:
            self._new_incarnation(peer, inc)
        elif known is None:
            self.incarnations[peer] = inc
        if peer not in self.alive_peers:
            self.alive_peers.add(peer)
            self._membership(self._alive_pred, peer)
        self.network.retransmit_now(peer)
        if self.scheduler is not None:
            self._scheduled(self.scheduler.membership, self.alive_peers)

    def _peer_down(self, peer: str, inc: int) -> None:
        known = self.incarnations.get(peer)
        if (known is None or inc >= known) and peer in self.alive_peers:
            self.alive_peers.discard(peer)
            self._membership(self._left_pred, peer)
            if self.scheduler is not None:
                self._scheduled(self.scheduler.membership, self.alive_peers)

    def _beat(self, leaving: bool = False) -> None:
        """Closed fleet: this robot's signed beat, every BEAT_MS (from the loop)."""
        now = self.queue.wall_ms()
        if not leaving and now - self._last_beat_ms < beats.BEAT_MS:
            return
        self._last_beat_ms = now
        self._beats_sent += 1
        o = self.options
        self._beat_pub.put(beats.encode_beat(o.fleet, o.me, o.incarnation, self._beats_sent,
                                             now, leaving, o.key))
        for _, peer, inc in self.beats.expire(now):
            self._peer_down(peer, inc)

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
                "running": (self.driver.running() if self.driver else 0)
                + (self.scheduler.waiting() if self.scheduler else 0),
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
                "rejected": dict(sorted((self.rejected + Counter(
                    self.scheduler.rejected if self.scheduler else {})).items())),
                "incarnation": self.options.incarnation}

    # ------------------------------------------------------------ the loop

    _started = False

    def serve(self) -> None:
        """Start the robot, then run events until stopped."""
        # a Zenoh thread waiting for the GIL waits at most this (default 5 ms)
        sys.setswitchinterval(SWITCH_INTERVAL_S)
        o = self.options
        s = self.session
        clock: WallClock = self.queue
        subs = [
            s.declare_subscriber(keys.inbox(o.fleet, o.me),
                                 lambda sample: self.locked(self.on_datagram,
                                                            sample.payload.to_bytes())),
            s.declare_subscriber(keys.control(o.fleet),
                                 lambda sample: self._control(sample.payload.to_bytes())),
            s.liveliness().declare_subscriber(keys.alive(o.fleet, "**"), self._liveliness_sample,
                                              history=True),
            s.declare_queryable(keys.state(o.fleet, o.me), self._answer_state),
        ]
        if self.driver is not None:
            subs += self.driver.subscribe(s, clock)
        if self.scheduler is not None:
            self._sched_pub = s.declare_publisher(keys.sched(o.fleet))
            subs.append(s.declare_subscriber(keys.sched(o.fleet),
                                             lambda sample: self.locked(self.on_sched,
                                                                        sample.payload.to_bytes())))
        if self.beats is not None:
            self._beat_pub = s.declare_publisher(keys.beat(o.fleet, o.me))
            subs.append(s.declare_subscriber(keys.beat(o.fleet, "*"),
                                             lambda sample: self.locked(self.on_beat,
                                                                        sample.payload.to_bytes())))
        token = s.liveliness().declare_token(f"{keys.alive(o.fleet, o.me)}/{o.incarnation}")
        clock.post(self._start_robot)
        try:
            while not self.stopping.is_set():
                with self.lock:
                    try:
                        clock.run_once()
                    except FleetLimitError as e:
                        self._limit_reached(e)
                        break
                    self.publish_status()
                    if self.beats is not None:
                        self._beat()
                    if self.scheduler is not None and self._started:
                        self._scheduled(self.scheduler.tick)
                    records = (self.trace.take(False, busy=clock.wall_ms() - self._last_datagram_ms
                                               < TRACE_QUIET_MS)
                               if isinstance(self.trace, TraceBuffer) else None)
                    wait_s = clock.prepare_wait(0.05)
                if records:
                    self.trace.write(records)
                clock.sleep(wait_s)
        finally:
            self.publish_status(force=True)
            if self.beats is not None:
                with self.lock:
                    self._beat(leaving=True)
            token.undeclare()
            for sub in subs:
                try:
                    sub.undeclare()
                except Exception:  # noqa: BLE001 - closing anyway
                    pass

    def locked(self, action, *args) -> None:
        """From a Zenoh thread: run at once, holding the robot's lock (no
        hand-off to the robot's thread, so a datagram costs no wake-up; an
        event scheduled before the loop's wake-up time wakes it, clock.py)."""
        with self.lock:
            self.queue.now = max(self.queue.now, self.queue.wall_ms())
            try:
                action(*args)
            except FleetLimitError as e:
                self._limit_reached(e)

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


class TraceBuffer:
    """`rmr robot --trace FILE`: records are kept as they come (no work on
    a datagram's path but an append) and written, one JSON line each, by
    the robot's loop (at most every TRACE_FLUSH_S, and at exit)."""

    def __init__(self, path: str, program=None) -> None:
        self.file = open(path, "w", encoding="utf-8")
        self.records: list[dict] = []
        self.program = program          # set by RobotNode: a payload's fact text
        self._taken = time.monotonic()

    def _line(self, record: dict) -> str:
        payload = record.pop("payload", None)
        if payload is not None:
            record["fact"] = self.program.fact_text(*payload)
        return json.dumps(record, ensure_ascii=False) + "\n"

    def __call__(self, record: dict) -> None:
        self.records.append(record)

    def take(self, force: bool = True, busy: bool = False) -> list[dict]:
        """Holding the robot's lock: the records so far. Unless `force`, only
        every TRACE_FLUSH_S and not while datagrams come in (`busy`), so that
        writing never competes with them for the GIL; at most TRACE_HELD
        records wait."""
        now = time.monotonic()
        if not force and len(self.records) < TRACE_HELD and (
                busy or now - self._taken < TRACE_FLUSH_S):
            return []
        self._taken = now
        records, self.records = self.records, []
        return records

    def write(self, records: list[dict]) -> None:
        """Without the lock: write records taken."""
        if records:
            self.file.write("".join(self._line(r) for r in records))
            self.file.flush()

    def close(self) -> None:
        self.write(self.take())
        self.file.close()


def _verifies(pub, data: bytes, sig: bytes) -> bool:
    try:
        pub.verify(sig, data)
        return True
    except InvalidSignature:
        return False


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
