"""Distributed deadline scheduling, thesis §3.4.3 and Fig. 3.7.

When a time assertion's start fact triggers event E at robot A with a
deadline, A broadcasts a query for E's leader. If a leader answers, A joins
its group (sending its deadline); otherwise A becomes E's leader and waits
`n` seconds for other participants, n chosen from its deadline (the
slack it can afford, capped). The leader keeps the group's scheduling list
ordered by deadline (earliest first; "fcfs" orders by arrival instead, for
comparison) and grants the shared resource (e.g. the corridor) to one
member at a time; a member sends `done` when it has finished.

Failures: the leader broadcasts a heartbeat with the scheduling list every
`heartbeat` seconds. A member that hears none for `leader_timeout` takes
over if it is the first in the last list it heard (after the silent
leader), otherwise it queries again and re-joins whoever leads now; a
member granted the resource but silent for `member_timeout` is dropped.
So no member waits forever for a leader that is gone.

The agents talk only through `radio.MessagePool`; `SchedulerRun` wires N
agents to a pool and a clock, for tests and benchmarks. A host calls
`agent.trigger(event, deadline)`, `agent.receive(message)` and
`agent.tick(now)`, and watches `agent.granted` / calls `agent.finish()`.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field

from rmr.sim.radio import MessagePool

SIZE = {"query": 8, "leader": 8, "join": 12, "grant": 8, "done": 8, "heartbeat": 8}


@dataclass(slots=True)
class Member:
    robot: int
    deadline: float
    arrived: float


@dataclass
class SchedulerAgent:
    robot: int
    pool: MessagePool
    policy: str = "edf"               # or "fcfs"
    query_wait: float = 0.05          # s to wait for a leader's answer
    max_gather: float = 1.0           # s, the most a new leader waits for participants
    gather_share: float = 0.2         # of its slack a new leader spends gathering
    service_estimate: float = 2.0     # s one member is expected to hold the resource
    heartbeat: float = 0.25
    leader_timeout: float = 1.0
    member_timeout: float = 30.0
    alive: bool = True

    event: str | None = None
    deadline: float = math.inf
    role: str = "idle"                # idle, querying, member, leader, done
    leader: int | None = None
    granted: bool = False
    granted_at: float = math.nan
    finished_at: float = math.nan
    _query_until: float = 0.0
    _gather_until: float = 0.0
    _next_heartbeat: float = 0.0
    _last_heard: float = 0.0
    _holder: int | None = None
    _holder_since: float = 0.0
    schedule: list = field(default_factory=list)   # leader: [Member], in grant order
    _last_list: list = field(default_factory=list)  # member: robots of the last heartbeat

    # ------------------------------------------------------------ host API

    def trigger(self, now: float, event: str, deadline: float) -> None:
        """A start fact armed a time assertion for `event`, due at `deadline`."""
        self.event, self.deadline = event, deadline
        self.role = "querying"
        self._query_until = now + self.query_wait
        self._send(now, None, ("query", event))

    def finish(self, now: float) -> None:
        """The member has used the resource (e.g. left the corridor)."""
        self.granted = False
        self.finished_at = now
        self.role = "done" if self.role != "leader" else "leader"
        if self.role == "leader":
            self._done(now, self.robot)
        elif self.leader is not None:
            self._send(now, self.leader, ("done", self.event, self.robot))

    def receive(self, now: float, src: int, payload) -> None:
        if not self.alive:
            return
        kind, event = payload[0], payload[1]
        if event != self.event:
            return
        if kind == "query" and self.role == "leader":
            self._send(now, src, ("leader", event, self.robot))
        elif kind == "leader" and self.role in ("querying", "member") and self.leader != payload[2]:
            self.role, self.leader, self._last_heard = "member", payload[2], now
            self._send(now, self.leader, ("join", event, self.robot, self.deadline))
        elif kind == "join" and self.role == "leader":
            self._add(Member(payload[2], payload[3], now))
        elif kind == "heartbeat":
            leader, order, holder = payload[2], payload[3], payload[4]
            # heartbeats repeat the grant and ask again for a lost `done`
            if holder == self.robot and self.role != "leader":
                if not math.isnan(self.finished_at):
                    self._send(now, leader, ("done", event, self.robot))
                    return
                if not self.granted:
                    self.granted, self.granted_at = True, now
            if self.role == "leader" and leader != self.robot:
                if leader < self.robot:                  # two leaders: the lower id wins
                    self.role, self.leader, self._last_heard = "member", leader, now
                    for m in self.schedule:
                        if m.robot != self.robot:
                            self._send(now, leader, ("join", event, m.robot, m.deadline))
                    self._send(now, leader, ("join", event, self.robot, self.deadline))
                    self.schedule = []
                return
            if self.role in ("member", "querying") and not self.granted and math.isnan(self.finished_at):
                if self.robot not in order:
                    self._send(now, leader, ("join", event, self.robot, self.deadline))
                self.role, self.leader = "member", leader
                self._last_heard = now
                self._last_list = list(order)
            elif self.role == "member":
                self._last_heard = now
        elif kind == "grant" and payload[2] == self.robot and self.role in ("member", "leader"):
            if not self.granted and math.isnan(self.finished_at):
                self.granted, self.granted_at = True, now
        elif kind == "done" and self.role == "leader":
            self._done(now, payload[2])

    def tick(self, now: float) -> None:
        if not self.alive:
            return
        if self.role == "querying" and now >= self._query_until:
            self._become_leader(now, [Member(self.robot, self.deadline, now)])
        elif self.role == "member" and not self.granted and math.isnan(self.finished_at) \
                and now - self._last_heard > self.leader_timeout:
            rest = [r for r in self._last_list if r != self.leader]
            if rest and rest[0] == self.robot:
                self._become_leader(now, [Member(self.robot, self.deadline, now)])
            else:
                self.leader = None
                self.role = "querying"
                self._query_until = now + self.query_wait + 0.1 * (self.robot % 10)
                self._last_heard = now
                self._send(now, None, ("query", self.event))
        if self.role == "leader":
            if now >= self._next_heartbeat:
                self._next_heartbeat = now + self.heartbeat
                self._send(now, None, ("heartbeat", self.event, self.robot,
                                       tuple(m.robot for m in self.schedule), self._holder))
            if self._holder is not None and self._holder != self.robot \
                    and now - self._holder_since > self.member_timeout:
                self._done(now, self._holder)
            if self._holder is None and now >= self._gather_until and self.schedule:
                head = self.schedule[0]
                self._holder, self._holder_since = head.robot, now
                if head.robot == self.robot:
                    if math.isnan(self.finished_at):
                        self.granted, self.granted_at = True, now
                else:
                    self._send(now, head.robot, ("grant", self.event, head.robot))

    # ------------------------------------------------------------ leader

    def _become_leader(self, now: float, members) -> None:
        self.role, self.leader = "leader", self.robot
        self.schedule = []
        for m in members:
            self._add(m)
        slack = self.deadline - now - self.service_estimate
        self._gather_until = now + min(self.max_gather, max(0.0, self.gather_share * slack))
        self._next_heartbeat = now
        self._holder = None

    def _add(self, m: Member) -> None:
        if any(x.robot == m.robot for x in self.schedule):
            return
        self.schedule.append(m)
        start = 1 if self._holder is not None and self.schedule[0].robot == self._holder else 0
        head, rest = self.schedule[:start], self.schedule[start:]
        key = (lambda x: (x.deadline, x.robot)) if self.policy == "edf" else (lambda x: (x.arrived, x.robot))
        self.schedule = head + sorted(rest, key=key)

    def _done(self, now: float, robot: int) -> None:
        self.schedule = [m for m in self.schedule if m.robot != robot]
        if self._holder == robot:
            self._holder = None

    def _send(self, now: float, dst, payload) -> None:
        if self.alive:
            self.pool.send(now, self.robot, dst, payload, SIZE[payload[0]])


class SchedulerRun:
    """N agents on one message pool; each granted robot holds the resource
    for its service time, then finishes. Positions are fixed (all within
    radio range unless given)."""

    def __init__(self, pool: MessagePool, positions, policy: str = "edf", **agent_kw):
        self.pool = pool
        self.positions = positions
        self.agents = [SchedulerAgent(i, pool, policy, **agent_kw) for i in range(len(positions))]
        self.now = 0.0
        self._timers: list[tuple[float, int, str, tuple]] = []
        self._k = 0
        self.service: dict[int, float] = {}
        self.grants: list[tuple[float, int]] = []     # (time, robot) in grant order
        self._granted: set[int] = set()

    def at(self, t: float, what: str, *args) -> None:
        heapq.heappush(self._timers, (t, self._k, what, args))
        self._k += 1

    def run(self, until: float, dt: float = 0.01) -> None:
        while self.now < until - 1e-12:
            self.now += dt
            while self._timers and self._timers[0][0] <= self.now + 1e-12:
                _, _, what, args = heapq.heappop(self._timers)
                if what == "trigger":
                    i, event, deadline, service = args
                    self.service[i] = service
                    self.agents[i].trigger(self.now, event, deadline)
                elif what == "finish" and self.agents[args[0]].alive:
                    self.agents[args[0]].finish(self.now)
                elif what == "fail":
                    self.agents[args[0]].alive = False
            for d in self.pool.deliver(self.now, self.positions):
                self.agents[d.receiver].receive(self.now, d.message.src, d.message.payload)
            for a in self.agents:
                a.tick(self.now)
            for a in self.agents:
                if a.alive and a.granted and a.robot not in self._granted:
                    self._granted.add(a.robot)
                    self.grants.append((a.granted_at, a.robot))
                    self.at(self.now + self.service[a.robot], "finish", a.robot)
