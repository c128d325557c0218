"""The physical host: the robot VM on the simulated world (issue 6).

A second host for the same VM. It subclasses the logical fleet
(rmr/fleet/fleet.py), so VM activation and output routing, assertion
timers, action records, W200 warnings and the result schema are shared;
what it adds is the world:

* Time. One simulated clock: the fleet's EventQueue (integer ms) holds VM
  starts, fact deliveries, assertion timers and retransmission timers;
  physics ticks run at 60 Hz in between (tick k at floor(k*1000/60) ms,
  after every event due by then). Control (sensing, natives, navigation,
  the scheduler agents) runs on the ticks of the profile's control rate.
  When nothing moves, no native runs and no message is in the air, ticks
  are skipped up to the next event: a quiet program costs nothing per tick.
* Sensing -> facts. For each of `position(R,X,Y)`, `heading(R,T)`,
  `neighbor(R,N)`, `obstacle(R,X,Y)` (stdlib/prelude.rmr) that the program
  reads (a rule body or an assertion matches it), the runtime inserts and
  retracts facts when the sensed value changes: positions and obstacle
  points on the 5 cm cell (position with 1 cm hysteresis, so sensor noise
  does not flicker), headings on 15° steps (2° hysteresis), in the
  thesis' convention (radians clockwise from +y); neighbours as the set of
  robots within sensing range. Changes are computed as array differences;
  only robots whose facts changed are activated.
* Actions. `moveto(R, A)` is this module's own, driven for the whole
  fleet at once: A's parking slot (a free point inside A, distinct per robot),
  a path (A*, or the straight line when it is free), field-of-view
  avoidance (motion.Navigator). The formation natives come from
  `load_natives()`; they tick at the control rate with a `RobotIO`.
* Radio. Fact messages travel over `radio.MessagePool` (range, loss,
  bandwidth, latency), sized by their encoding (rmr/fleet/wire.py), under
  the logical fleet's reliable delivery (rmr/fleet/network.py: sequence
  numbers, acks, retransmission, de-duplication), so loss never loses a
  fact.
* Deadlines and exclusive areas (thesis §3.4.3, Fig. 3.7). When a time
  assertion arms at a robot (its start fact), that is event E with the
  assertion's deadline: the robot's `SchedulerAgent` asks for E's leader
  over the radio, joins or leads, and the leader grants turns in deadline
  order. The grant gates motion through areas the scenario marks
  `exclusive = true` (the corridor): a `moveto` whose path enters one
  waits where it starts, turned to face the area, until its robot holds
  the grant, and releases it once it is out of the area again. A gated
  `moveto` at a robot with no armed assertion asks for the area itself,
  with a far deadline (first come, first served among such robots).
  The first robot through plans the path; it broadcasts it and the others
  reuse it (§3.4.4): they join it at its nearest visible cell, follow it
  through the area and plan only from its end to their own slot.

The host knows the world; a robot's decisions (its VM, its natives, its
scheduler agent) see only its own sensing and messages. One exception,
documented: parking slots are handed out by the host (a map service), so
that two robots sent to one area get distinct points.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from rmr.fleet.fleet import Fleet, FleetConfig, FleetError, RunResult
from rmr.fleet.network import Network
from rmr.fleet.wire import ACK_SIZE, message_size
from rmr.sim import _kernels
from rmr.sim.motion import Navigator
from rmr.sim.natives import DONE, FAILED, NATIVES, NativeEnv, RobotIO, load_natives, native_fault
from rmr.sim.planning import (Grid, PathPlan, direct_or_plan, plan_path, polyline_length,
                              scenario_grid, segment_free)
from rmr.sim.radio import MessagePool
from rmr.sim.scenario import Scenario
from rmr.sim.scheduler import SIZE as SCHED_SIZE
from rmr.sim.scheduler import SchedulerAgent
from rmr.sim.world import PHYSICS_RATE, World, wrap_angle

CELL = 0.05                     # m, quantum of sensed positions and obstacle points
POS_HYSTERESIS = 0.01           # m
HEADING_STEP = math.radians(15)
HEADING_HYSTERESIS = math.radians(2)
DEFAULT_LIMIT_S = 600.0         # a physical run without --until stops here
FAR_DEADLINE_S = 300.0          # deadline of a gated moveto with no armed assertion
SETTLE_S = 30.0                 # s parked robots may go on settling after everything else


@dataclass(frozen=True)
class PhysicalConfig(FleetConfig):
    scenario: Scenario | None = None
    limit_s: float = DEFAULT_LIMIT_S        # used when until_ms is None
    policy: str = "edf"                     # the scheduler's order ("fcfs" to compare)
    pose_trace_s: float = 0.0               # > 0: trace every robot's pose this often


# ---------------------------------------------------------------- radio


class RadioNetwork(Network):
    """network.Network's reliable fact delivery over the simulated radio:
    datagrams go into the message pool, sized by their encoding; the pool
    decides loss, range, queueing and latency."""

    def __init__(self, host: "PhysicalFleet") -> None:
        super().__init__(host.queue, random.Random(host.config.seed), host.config.network,
                         deliver=host._deliver,
                         observe=host._observe_network if host.trace else None)
        self.host = host

    def _datagram(self, src: str, dst: str, packet: tuple) -> None:
        self.stats.datagrams += 1
        h = self.host
        size = message_size(h.program, *packet[2]) if packet[0] == "data" else ACK_SIZE
        h.pool.send(self.queue.now / 1000, h.index[src], h.index[dst], ("net", packet), size)


# ---------------------------------------------------------------- parking slots


class SlotBook:
    """Parking slots of the areas: points inside an area, 2R + 6 cm apart,
    R + 2 cm clear of walls and obstacles, each held by at most one robot.
    A robot's slot is held from its moveto's start until its next one."""

    def __init__(self, scenario: Scenario, radius: float, want: int = 1):
        self.sc = scenario
        self.R = radius
        self.want = want                 # slots an area should have (the fleet size)
        self.slots: dict[str, np.ndarray] = {}
        self.preferred: dict[str, np.ndarray] = {}
        self.holder: dict[str, np.ndarray] = {}
        self.held: dict[int, tuple[str, int]] = {}
        self.lattice: dict[str, tuple] = {}     # area -> (x0, y0, spacing, {(i, j): slot})
        self.ij: dict[str, np.ndarray] = {}     # area -> each slot's lattice (i, j)

    def _make(self, name: str) -> None:
        sc, R = self.sc, self.R
        a = sc.areas[name]
        x0, y0, x1, y1 = a.bounds()
        best = None
        # roomy slots if the area holds the fleet that way, else tighter ones;
        # the grid anchored at the centroid or at a corner, whichever fits more
        for sp in (2 * R + 0.06, 2 * R + 0.02):
            for ax, ay in (a.anchor(), (x0 + R + 0.02, y0 + R + 0.02)):
                pts, pref, ij = self._grid(a, ax, ay, sp)
                if best is None or len(pts) > len(best[0]):
                    best = (pts, pref, ij, (ax, ay, sp))
            if len(best[0]) >= self.want:
                break
        pts, pref, ij, lattice = best
        if not pts:                              # a tiny area: its anchor
            pts, pref, ij = [a.anchor()], [True], [(0, 0)]
            lattice = (*a.anchor(), 1.0)
        self.slots[name] = np.array(pts)
        self.preferred[name] = np.array(pref)
        self.holder[name] = np.full(len(pts), -1, dtype=np.int64)
        self.lattice[name] = (*lattice, {c: k for k, c in enumerate(ij)})
        self.ij[name] = np.array(ij, dtype=np.int64).reshape(-1, 2)

    def _grid(self, a, cx, cy, sp):
        sc, R = self.sc, self.R
        x0, y0, x1, y1 = a.bounds()
        kx = int((x1 - x0) / sp) + 2
        ky = int((y1 - y0) / sp) + 2
        cand = [(cx + i * sp, cy + j * sp, i, j)
                for i in range(-kx, kx + 1) for j in range(-ky, ky + 1)]
        ax, ay = a.anchor()
        cand.sort(key=lambda p: (math.hypot(p[0] - ax, p[1] - ay), p))
        pts, pref, ij = [], [], []
        obstacles = [o for o in sc.obstacles if _near_box(o, x0 - 3 * R, y0 - 3 * R,
                                                          x1 + 3 * R, y1 + 3 * R)]
        for x, y, i, j in cand:
            if not (x0 <= x <= x1 and y0 <= y <= y1) or not a.contains(x, y):
                continue
            if min(x, y, sc.width - x, sc.height - y) < R + 0.02:
                continue
            ob = min((o.distance(x, y) for o in obstacles), default=math.inf)
            if ob < R + 0.02:
                continue
            pts.append((x, y))
            ij.append((i, j))
            pref.append(ob >= 3 * R + 0.02)     # leaves a passage to a neighbouring obstacle
        return pts, pref, ij

    def _nearest_free(self, name: str, pos, rings: int = 12):
        """The nearest free preferred slot within `rings` lattice steps of
        the slot nearest to pos (ties: the lowest slot number); None: fall
        back to a scan."""
        ax, ay, sp, index = self.lattice[name]
        holder, pref, pts = self.holder[name], self.preferred[name], self.slots[name]
        x0, y0, x1, y1 = self.sc.areas[name].bounds()
        pos = (min(max(pos[0], x0), x1), min(max(pos[1], y0), y1))   # from outside: its edge
        ci, cj = round((pos[0] - ax) / sp), round((pos[1] - ay) / sp)
        k = _kernels.nearest_slot(holder, pref, self.ij[name], pts, ci, cj, rings,
                                  float(pos[0]), float(pos[1]))
        return None if k < 0 else int(k)

    def _reachable(self, pts, holder, order, free, origin, fallback) -> int:
        """The first free slot in `order` whose straight way from `origin`
        passes no held slot closer than 2R + 2 cm: robots coming through a
        bottleneck fill the area from the far side without walling in the
        slots still to be taken."""
        held = pts[holder >= 0]
        clear = 2 * self.R + 0.02
        ox, oy = origin
        for k in order:
            if not free[k]:
                break
            if len(held):
                ex, ey = pts[k, 0] - ox, pts[k, 1] - oy
                l2 = max(ex * ex + ey * ey, 1e-12)
                t = np.clip(((held[:, 0] - ox) * ex + (held[:, 1] - oy) * ey) / l2, 0.0, 1.0)
                d = np.hypot(held[:, 0] - (ox + t * ex), held[:, 1] - (oy + t * ey))
                if (d < clear).any():
                    continue
            return int(k)
        return fallback

    def release(self, robot: int) -> None:
        held = self.held.pop(robot, None)
        if held is not None:
            self.holder[held[0]][held[1]] = -1

    def claim(self, name: str, robot: int, pos, away_from=None) -> tuple[float, float] | None:
        """A free slot of area `name`: the nearest to `pos`, or, when
        `away_from` is given (the robot comes through a bottleneck there),
        the farthest from it, so that later robots can still get past.
        None when every slot is held."""
        self.release(robot)
        if name not in self.slots:
            self._make(name)
        pts, holder = self.slots[name], self.holder[name]
        if away_from is None:
            k = self._nearest_free(name, pos)
            if k is not None:
                holder[k] = robot
                self.held[robot] = (name, k)
                return float(pts[k, 0]), float(pts[k, 1])
        free = holder < 0
        if not free.any():
            return None                                   # full
        if away_from is not None:
            d = np.hypot(pts[:, 0] - away_from[0], pts[:, 1] - away_from[1])
            score = -d
        else:
            score = np.hypot(pts[:, 0] - pos[0], pts[:, 1] - pos[1])
        score = score + np.where(self.preferred[name], 0.0, 1e3) + np.where(free, 0.0, 1e6)
        k = int(np.argmin(score))
        if away_from is not None:
            k = self._reachable(pts, holder, np.argsort(score, kind="stable"), free, away_from, k)
        holder[k] = robot
        self.held[robot] = (name, k)
        return float(pts[k, 0]), float(pts[k, 1])


# ---------------------------------------------------------------- grid helpers


def _near_box(poly, x0, y0, x1, y1) -> bool:
    bx0, by0, bx1, by1 = poly.bounds()
    return bx0 <= x1 and bx1 >= x0 and by0 <= y1 and by1 >= y0


direct_or_astar = direct_or_plan


# ---------------------------------------------------------------- moveto


@dataclass
class _Move:
    pred: int
    args: tuple
    area: str
    target: tuple[float, float]
    gate: str | None                 # the exclusive area its path goes through
    phase: str                       # "waiting" (for the grant) or "driving"
    face: float = 0.0                # heading to turn to while waiting
    inside: bool = False             # has entered the gate area
    anywhere: bool = False           # no free slot: done anywhere inside the area


@dataclass
class _Running:
    """A generic native action in progress at one robot."""
    pred: int
    args: tuple
    name: str
    impl: Any
    inbox: list = field(default_factory=list)


# ---------------------------------------------------------------- the result


@dataclass
class PhysicalRunResult(RunResult):
    poses: list = field(default_factory=list)           # per robot (x, y, theta)
    contacts: int = 0                                   # robot-robot
    obstacle_contacts: int = 0
    makespan: float = 0.0                               # s, last action completion
    radio: dict = field(default_factory=dict)
    corridor_order: list = field(default_factory=list)  # (t, robot, area) gate entries
    armed: list = field(default_factory=list)           # (robot, assertion, deadline s)
    physics_steps: int = 0
    stopped_at_limit: bool = False

    def as_json(self) -> dict:
        out = super().as_json()
        for r, (x, y, th) in zip(out["robots"], self.poses):
            r["pose"] = {"x": round(x, 4), "y": round(y, 4), "theta": round(th, 4)}
        out["contacts"] = self.contacts
        out["obstacle_contacts"] = self.obstacle_contacts
        out["makespan"] = round(self.makespan, 3)
        out["radio"] = self.radio
        return out

    @property
    def deadlines_met(self) -> int:
        return sum(a["met"] for a in self.assertions)

    @property
    def deadlines_missed(self) -> int:
        return sum(a["violated"] for a in self.assertions)


# ---------------------------------------------------------------- the host


class PhysicalFleet(Fleet):
    HOST_NAME = "physical host"

    def __init__(self, program, config: PhysicalConfig, trace=None, recorder=None,
                 progress: Callable[[float, float], None] | None = None) -> None:
        if config.scenario is None:
            raise FleetError("E308", "the physical host needs a scenario")
        sc = config.scenario
        if len(config.robots) != sc.count:
            raise FleetError("E308", f"the scenario places {sc.count} robot(s) but the fleet "
                             f"has {len(config.robots)}")
        self.scenario = sc
        self.index = {rid: i for i, rid in enumerate(config.robots)}
        self.pool = MessagePool(sc.radio, sc.count, seed=config.seed)
        self.pool.keep_log = False
        self.pool.on_lost = self._radio_lost
        super().__init__(program, config, trace)
        self.names = list(config.robots)
        self.n = n = sc.count
        self.world = World(sc, seed=config.seed)
        self.grid = scenario_grid(sc)
        self.navigator = Navigator(self.world, self.grid, seed=config.seed)
        self.recorder = recorder
        if recorder is not None and hasattr(recorder, "rec"):
            recorder.rec.names = list(config.robots)
        self.progress = progress
        self.slots = SlotBook(sc, sc.body.radius, sc.count)
        self.exclusive = [a for a in sc.areas.values() if a.exclusive]
        self.agents = [SchedulerAgent(i, self.pool, config.policy, service_estimate=3.0,
                                      max_gather=4.0, gather_share=0.5) for i in range(n)]
        self._engaged: set[int] = set()
        self.known_paths: list[dict] = [{} for _ in range(n)]   # gate -> shared cells
        self.moves: dict[int, _Move] = {}
        self._special: set[int] = set()     # moves checked every control tick (gated, anywhere)
        self._k: int | None = None          # the next physics tick
        self.running: dict[int, list[_Running]] = {}
        try:
            self.natives = load_natives()
        except Exception as e:       # a broken native module must not stop every run
            self.natives = NATIVES
            self.warnings.append(f"the shipped native actions could not be loaded "
                                 f"({type(e).__name__}: {e}); only moveto runs natively")
        self._nav_seen = 0
        self._settling_since: float | None = None
        self._armed_seen: list[set] = [set() for _ in range(n)]
        self._timer_seq = [0] * n
        self.gate_entries: list[tuple[float, int, str]] = []
        self.armed_log: list[tuple[int, int, float]] = []
        self.makespan = 0.0
        self._control_every = max(1, round(PHYSICS_RATE / sc.body.control_rate))
        self._period = self._control_every / PHYSICS_RATE
        self.readings = None
        self._net_lost = 0
        self._sensed = _Sensing(self)
        # moveto is driven by this host's vectorised motion layer; the other
        # shipped actions are natives ticked with a RobotIO
        self.hosted = {}
        for p, name in enumerate(program.names):
            if program.is_action[p] and (name == "moveto" or name in self.natives):
                self.hosted[p] = self._start_native

    # ------------------------------------------------------------ hooks of the base

    def _make_network(self) -> Network:
        return RadioNetwork(self)

    def _check_world(self) -> None:
        sc = self.config.scenario
        unknown = [a for a in self.program.areas if a not in sc.areas]
        if unknown:
            raise FleetError("E204", f"area(s) {', '.join(unknown)} are not in the scenario "
                             f"{sc.file} (it has {', '.join(sorted(sc.areas)) or 'no areas'})")

    def _activate(self, rid, what) -> None:
        super()._activate(rid, what)
        if self.exclusive and self.program.assertions:
            self._watch_assertions(self.index[rid])

    def _radio_lost(self, message, receiver, why) -> None:
        if isinstance(message.payload, tuple) and message.payload[0] == "net":
            self._net_lost += 1

    # ------------------------------------------------------------ the run

    def run(self) -> PhysicalRunResult:
        until = self.config.until_ms
        limit_ms = until if until is not None else round(self.config.limit_s * 1000)
        self.start()
        stopped = self.advance(limit_ms) and until is None
        end = self.queue.now
        hit_limit = stopped
        if until is not None and (self.queue.next_time() is not None or self._busy()):
            end = until
            hit_limit = True
        if stopped:
            self.warnings.append(f"the run stopped at the time limit of {limit_ms / 1000:g} s "
                                 "with robots still busy (give --until to choose the limit)")
        return self._physical_result(end, stopped, hit_limit)

    def start(self) -> None:
        """Schedule every robot's VM start at t = 0 (once)."""
        if self._k is None:
            self._k = 0
            for rid in self.config.robots:
                self.queue.schedule(0, self._start, rid)

    def advance(self, limit_ms: int) -> bool:
        """Run events and physics ticks up to limit_ms; True when work was
        left at the limit, False when the run ended by itself before it."""
        k = self._k
        q = self.queue
        last_progress = -1.0
        try:
            while True:
                t_phys = (k * 1000) // 60
                nt = q.next_time()
                if nt is not None and nt <= t_phys:
                    if nt > limit_ms:
                        return True
                    q.step()
                    self.events += 1
                    self._check_wall()
                    continue
                if k > 0 and not self._busy():
                    if nt is None:
                        return False
                    k = max(k + 1, -(-nt * 60 // 1000))      # the first tick at or after nt
                    continue
                if t_phys > limit_ms:
                    return True
                q.now = t_phys
                self._tick(k)
                self._check_wall()
                k += 1
                if self.progress is not None and self.world.time - last_progress >= 0.5:
                    last_progress = self.world.time
                    self.progress(self.world.time, limit_ms / 1000)
        finally:
            self._k = k

    def _busy(self) -> bool:
        """Something is left to do: an action, a message, a grant, a robot
        driving; or parked robots still giving way or driving back home, for
        at most SETTLE_S after the last of the rest (then the run ends, with
        a warning), so that the run ends when the robots are done."""
        if (self.moves or self.running or self.pool.pending or self._engaged
                or self.navigator.active.any()):
            self._settling_since = None
            return True
        if not (self.navigator.parked_busy() or self.world.wheel.any()):
            return False
        if self._settling_since is None:
            self._settling_since = self.world.time
        if self.world.time - self._settling_since <= SETTLE_S:
            return True
        self._warn_once("settle", f"parked robots were still giving way or driving back "
                        f"{SETTLE_S:g} s after the last action; the run ended there")
        return False

    def _tick(self, k: int) -> None:
        w = self.world
        now = k / PHYSICS_RATE
        w.time = now
        for d in self.pool.deliver(now, w.pose):
            self._radio_deliver(d)
        if k % self._control_every == 0:
            self._control(now)
        w.time = now
        w.step()
        if self.recorder is not None:
            self.recorder.frame(self)
        pt = self.config.pose_trace_s
        if self.trace and pt > 0 and k % max(1, round(pt * PHYSICS_RATE)) == 0:
            for i, (x, y, th) in enumerate(w.true_poses().tolist()):
                self._emit({"event": "pose", "robot": self.names[i], "x": round(x, 4),
                            "y": round(y, 4), "theta": round(th, 4)})

    def _control(self, now: float) -> None:
        nav = self.navigator
        # parked robots giving way or driving back are controlled too (without
        # them in `need` a robot stepping aside was never brought back)
        need = (nav.active.any() or nav.parked_busy() or self.running or self.moves
                or self._sensed.used or self.world.wheel.any())
        if not need:
            return
        r = self.readings = self.world.sense()
        if self._sensed.used:
            self._sensed.update(r)
        for i in sorted(self._engaged):
            self.agents[i].tick(now)
        self._update_moves(now, r)
        overrides = self._tick_natives(now, r) if self.running else None
        v, om = nav.control(r, self._period)
        waiting = [i for i in sorted(self._special)
                   if i in self.moves and self.moves[i].phase == "waiting"]
        if waiting:
            rows = np.array(waiting)
            faces = np.array([self.moves[i].face for i in waiting])
            v[rows] = 0.0
            om[rows] = np.clip(4.0 * wrap_angle(faces - r.pose[rows, 2]),
                               -self.world.max_turn_rate, self.world.max_turn_rate)
        if overrides:
            rows = np.array(sorted(overrides))
            cmd = np.array([overrides[i] for i in rows.tolist()])
            # the body guard of moveto's avoidance: a native's own command
            # never drives into what the robot senses ahead (or behind)
            av = nav.avoidance
            cmd[(cmd[:, 0] > 0) & av.guard(r, rows), 0] = 0.0
            cmd[(cmd[:, 0] < 0) & av.guard(r, rows, backwards=True), 0] = 0.0
            v[rows], om[rows] = cmd[:, 0], cmd[:, 1]
        self.world.command(v, om)
        self._nav_events()
        for i in sorted(self._engaged):
            if not _agent_busy(self.agents[i]):
                self._engaged.discard(i)

    # ------------------------------------------------------------ radio deliveries

    def _radio_deliver(self, d) -> None:
        m = d.message
        payload = m.payload
        kind = payload[0]
        if self.recorder is not None:
            self.recorder.message(m.sent_at, d.at, m.src, d.receiver)
        if kind == "net":
            self.network._receive(self.names[m.src], self.names[d.receiver], payload[1])
        elif kind in SCHED_SIZE:
            a = self.agents[d.receiver]
            a.receive(self.world.time, m.src, payload)
            if _agent_busy(a):
                self._engaged.add(d.receiver)
        elif kind == "path":
            self.known_paths[d.receiver].setdefault(payload[1], payload[2])
        elif kind == "native":
            for run in self.running.get(d.receiver, ()):
                if run.name == payload[1]:
                    run.inbox.append((self.names[m.src], payload[2]))
                    break

    # ------------------------------------------------------------ assertions -> scheduler

    def _watch_assertions(self, i: int) -> None:
        vm = self.vms[self.names[i]]
        seq = vm.arming_seq
        if seq == self._timer_seq[i]:
            return
        self._timer_seq[i] = seq
        seen = self._armed_seen[i]
        for aid, key, generation, deadline_ms in vm.armed():
            tag = (aid, key, generation)
            if tag in seen:
                continue
            seen.add(tag)
            deadline = deadline_ms / 1000
            self.armed_log.append((i, aid, deadline))
            self._trigger(i, f"assertion{aid}", deadline)

    def _trigger(self, i: int, event: str, deadline: float) -> None:
        a = self.agents[i]
        if a.role == "leader" and a.schedule:
            a.deadline = min(a.deadline, deadline)
            return
        if a.role in ("querying", "member") and not a.granted and math.isnan(a.finished_at):
            return                                   # already asking
        a.granted, a.finished_at = False, math.nan
        a.trigger(self.queue.now / 1000, event, deadline)
        self._engaged.add(i)

    def _earliest_deadline(self, i: int) -> float | None:
        vm = self.vms[self.names[i]]
        ds = [deadline for _, _, _, deadline in vm.armed()]
        return min(ds) / 1000 if ds else None

    # ------------------------------------------------------------ actions

    def _start_native(self, rid: str, pred: int, args: tuple) -> None:
        name = self.program.names[pred]
        i = self.index[rid]
        if name == "moveto":
            self._start_moveto(i, pred, args)
            return
        body = self.scenario.body
        settings = self.scenario.actions.get(name)
        env = NativeEnv(rid, i, body.radius, body.max_speed, body.control_rate,
                        self.scenario.radio.range, self.scenario.sensing.range,
                        (self.config.seed * 1_000_003 + i) & 0x7FFFFFFF,
                        {name: dict(settings)} if settings else {},
                        map_clearance=self.scenario.clearance,
                        map_bounds=(0.0, 0.0, self.scenario.width, self.scenario.height))
        try:
            impl = self.natives[name](args, env)
        except Exception as e:          # a native that cannot start fails its action
            self._fail(i, pred, args, native_fault(name, e))
            return
        self.running.setdefault(i, []).append(_Running(pred, args, name, impl))

    def _fail(self, i: int, pred: int, args: tuple, reason: str) -> None:
        text = self.program.fact_text(pred, args)
        self.actions[self.names[i]].append({"t": self.queue.now / 1000, "action": text,
                                            "failed": reason})
        self._warn_once(f"fail:{text}", f"robot {self.names[i]}: {text} failed: {reason}")
        self._emit({"event": "action_failed", "robot": self.names[i], "action": text,
                    "reason": reason})

    def _tick_natives(self, now: float, r) -> dict:
        overrides = {}
        nav = self.navigator
        for i in sorted(self.running):
            runs = self.running[i]
            x, y, th = (float(v) for v in r.pose[i])
            neighbours = [(self.names[j], float(px), float(py))
                          for j, px, py in r.neighbour_positions(i)]
            c, s = math.cos(th), math.sin(th)
            obstacles = [(x + f * c - l * s, y + f * s + l * c) for f, l in r.obstacles(i)]
            for run in list(runs):
                io = RobotIO(now, (x, y, th), neighbours, obstacles, run.inbox)
                run.inbox = []
                try:
                    status = run.impl.tick(io)
                except Exception as e:
                    status, io.reason = FAILED, native_fault(run.name, e)
                    io.velocity, io.goal = (0.0, 0.0), None
                for dst, payload, size in io.outbox:
                    j = None if dst is None else self.index.get(dst)
                    if dst is not None and j is None:
                        continue
                    self.pool.send(now, i, j, ("native", run.name, payload), max(1, int(size)))
                if io.velocity is not None:
                    nav.stop(i)
                    overrides[i] = (float(io.velocity[0]), float(io.velocity[1]))
                elif io.goal is not None:
                    g = (float(io.goal[0]), float(io.goal[1]))
                    here = (x, y)
                    moved_goal = math.dist(g, tuple(nav.final[i])) > 0.01
                    if (nav.active[i] and moved_goal) or \
                            (not nav.active[i] and (moved_goal or math.dist(g, here) > 0.03)):
                        nav._start(i, direct_or_astar(self.grid, here, g))
                else:
                    nav.stop(i)
                if status in (DONE, FAILED):
                    runs.remove(run)
                    nav.stop(i)
                    if status == DONE:
                        self._done(i, run.pred, run.args)
                    else:
                        self._fail(i, run.pred, run.args, io.reason or "the native failed")
            if not runs:
                self.running.pop(i, None)
        return overrides

    def _done(self, i: int, pred: int, args: tuple) -> None:
        self.makespan = max(self.makespan, self.queue.now / 1000)
        self._complete(self.names[i], pred, args)

    # ------------------------------------------------------------ moveto

    def _area_of(self, x: float, y: float) -> str | None:
        for a in self.scenario.areas.values():
            if not a.exclusive and a.contains(x, y):
                return a.name
        return None

    def _gate_of(self, points, start) -> str | None:
        """The first exclusive area the polyline enters (not one it starts in)."""
        if not self.exclusive:
            return None
        inside0 = {a.name for a in self.exclusive if a.contains(*start)}
        for (ax, ay), (bx, by) in zip(points, points[1:]):
            steps = max(1, int(math.hypot(bx - ax, by - ay) / 0.02))
            for s in range(steps + 1):
                t = s / steps
                x, y = ax + t * (bx - ax), ay + t * (by - ay)
                for a in self.exclusive:
                    if a.name not in inside0 and a.contains(x, y):
                        return a.name
        return None

    def _start_moveto(self, i: int, pred: int, args: tuple) -> None:
        area = args[1]
        sc = self.scenario
        if area not in sc.areas:
            self._fail(i, pred, args, f"area {area} is not in the scenario")
            return
        nav = self.navigator
        nav.keep_in[i] = None
        pos = tuple(float(v) for v in self.world.pose[i, :2])
        a = sc.areas[area]
        gate = None
        if self.exclusive:
            probe = direct_or_astar(self.grid, pos, a.anchor())
            gate = self._gate_of(probe.waypoints, pos) if probe.found else None
        if gate == area:
            gate = None if not a.exclusive else gate
        if gate is None:
            target = self.slots.claim(area, i, pos)
        else:                             # claimed when granted: in the order of passage
            self.slots.release(i)
            target = a.anchor()
        move = _Move(pred, args, area, target or a.anchor(), gate, "driving",
                     anywhere=target is None)
        self.moves[i] = move
        if gate is not None or move.anywhere:
            self._special.add(i)
        if gate is None:
            self._drive(i, move)
            return
        gx, gy = sc.areas[gate].anchor()
        move.phase = "waiting"
        move.face = math.atan2(gy - pos[1], gx - pos[0])
        nav.stop(i)
        agent = self.agents[i]
        if not (agent.granted or _agent_busy(agent)):
            d = self._earliest_deadline(i)
            self._trigger(i, f"area:{gate}", d if d is not None else
                          self.queue.now / 1000 + FAR_DEADLINE_S)

    def _drive(self, i: int, move: _Move) -> None:
        nav = self.navigator
        pos = tuple(float(v) for v in self.world.pose[i, :2])
        if move.gate is not None:
            slot = self.slots.claim(move.area, i, pos,
                                    away_from=self.scenario.areas[move.gate].anchor())
            move.target, move.anywhere = slot or self.scenario.areas[move.area].anchor(), \
                slot is None
        if move.gate is None:
            plan = direct_or_astar(self.grid, pos, move.target)
        else:
            shared = self.known_paths[i].get(move.gate)
            if shared is None:
                plan = plan_path(self.grid, pos, move.target)
                if plan.found:
                    cells = self._shared_cells(plan, move.gate)
                    self.known_paths[i][move.gate] = cells
                    # the leader of the passage shares its path (u16 cells)
                    self.pool.send(self.queue.now / 1000, i, None, ("path", move.gate, cells),
                                   4 + 4 * len(cells))
            else:
                plan = self._join(pos, shared, move.target)
            self.gate_entries.append((self.queue.now / 1000, i, move.gate))
        if not plan.found:
            self.moves.pop(i, None)
            self.slots.release(i)
            if move.gate is not None:
                self.agents[i].finish(self.queue.now / 1000)
            self._fail(i, move.pred, move.args, plan.reason or "no path")
            return
        move.phase = "driving"
        nav._start(i, plan)

    def _shared_cells(self, plan: PathPlan, gate: str) -> tuple:
        """The leader's grid path up to its first cell 2R past the gate."""
        g = self.grid
        area = self.scenario.areas[gate]
        clear = 2 * self.scenario.body.radius + g.cell_w
        inside = False
        for k, c in enumerate(plan.cells):
            x, y = g.center(c)
            if area.contains(x, y):
                inside = True
            elif inside and area.distance(x, y) > clear:
                return plan.cells[:k + 1]
        return plan.cells

    def _join(self, pos, cells, target) -> PathPlan:
        """A follower's path: to the leader's path at its best visible cell,
        along it through the gate, then its own plan to its slot."""
        g = self.grid
        centres = [g.center(c) for c in cells]
        remaining = [0.0] * len(centres)
        for k in range(len(centres) - 2, -1, -1):
            remaining[k] = remaining[k + 1] + math.dist(centres[k], centres[k + 1])
        best, best_cost = None, math.inf
        for k, c in enumerate(centres):
            cost = math.dist(pos, c) + remaining[k]
            if cost < best_cost and segment_free(g, pos, c):
                best, best_cost = k, cost
        if best is None:
            return plan_path(g, pos, target)
        tail = direct_or_astar(g, centres[-1], target)
        if not tail.found:
            return tail
        pts = [pos] + centres[best:] + list(tail.waypoints[1:])
        pts = [p for k, p in enumerate(pts) if k == 0 or math.dist(p, pts[k - 1]) > 1e-9]
        return PathPlan(True, tuple(pts), tuple(cells[best:]) + tail.cells, polyline_length(pts))

    def _update_moves(self, now: float, r) -> None:
        R = self.scenario.body.radius
        for i in sorted(self._special):
            m = self.moves.get(i)
            if m is None or (m.gate is None and not m.anywhere):
                self._special.discard(i)
                continue
            if m.anywhere and m.phase == "driving" and m.gate is None \
                    and self.scenario.areas[m.area].contains(*r.pose[i, :2]):
                del self.moves[i]
                self.navigator.stop(i)
                self._done(i, m.pred, m.args)
                continue
            if m.gate is None:
                continue
            agent = self.agents[i]
            if m.phase == "waiting":
                if agent.granted:
                    self._drive(i, m)
                elif not _agent_busy(agent):          # served another event since: ask again
                    d = self._earliest_deadline(i)
                    self._trigger(i, f"area:{m.gate}", d if d is not None else
                                  now + FAR_DEADLINE_S)
            else:
                area = self.scenario.areas[m.gate]
                x, y = float(r.pose[i, 0]), float(r.pose[i, 1])
                if area.contains(x, y):
                    m.inside = True
                elif m.inside and area.distance(x, y) > R:
                    m.gate = None
                    agent.finish(now)
        # grants nobody needs: release them once no assertion is armed
        for i in sorted(self._engaged):
            a = self.agents[i]
            if a.granted and i not in self.moves and self._earliest_deadline(i) is None:
                a.finish(now)

    def _nav_events(self) -> None:
        nav = self.navigator
        events = nav.events
        while self._nav_seen < len(events):
            _, i, what = events[self._nav_seen]
            self._nav_seen += 1
            m = self.moves.get(i)
            if m is None or m.phase != "driving":
                continue
            if what == "arrived":
                del self.moves[i]
                nav.keep_in[i] = self.scenario.areas[m.area].contains
                if m.gate is not None:
                    self.agents[i].finish(self.world.time)
                self._done(i, m.pred, m.args)
            elif what == "unreachable":
                del self.moves[i]
                self.slots.release(i)
                if m.gate is not None:
                    self.agents[i].finish(self.world.time)
                self._fail(i, m.pred, m.args, "the target cannot be reached")

    # ------------------------------------------------------------ the result

    def _physical_result(self, end_ms: int, stopped: bool,
                         hit_limit: bool = False) -> PhysicalRunResult:
        base = self._result(end_ms)
        w = self.world
        poses = [tuple(p) for p in w.true_poses().tolist()]
        ps = self.pool.stats
        base.network["lost"] = self._net_lost
        return PhysicalRunResult(
            base.seed, base.robots, base.assertions, base.network, base.time_ms, base.warnings,
            base.events, base.faults, base.unimplemented, hit_limit, poses=poses, contacts=w.contacts_robot,
            obstacle_contacts=w.contacts_obstacle, makespan=self.makespan,
            radio={"messages": ps.sent, "bytes": ps.bytes, "frames": ps.frames,
                   "delivered": ps.delivered, "lost": ps.lost + ps.contention,
                   "contention": ps.contention, "noise": ps.lost,
                   "out_of_range": ps.out_of_range},
            corridor_order=list(self.gate_entries), armed=list(self.armed_log),
            physics_steps=w.steps, stopped_at_limit=stopped)


def _agent_busy(a: SchedulerAgent) -> bool:
    if a.role == "leader":
        return bool(a.schedule)
    return a.role in ("querying", "member") and math.isnan(a.finished_at)


# ---------------------------------------------------------------- sensing -> facts


class _Sensing:
    """Turns sensor sweeps into fact insertions and retractions, for the
    sensed predicates the program reads, only when a value changes."""

    def __init__(self, host: PhysicalFleet) -> None:
        self.host = host
        p = host.program
        n = host.n

        def used(name):
            pred = p.pred_by_name.get(name)
            if pred is None:
                return None
            reads = bool(p.access[pred]) or pred in p.by_start or pred in p.by_finish
            return pred if reads else None

        self.pos = used("position")
        self.head = used("heading")
        self.nb = used("neighbor")
        self.ob = used("obstacle")
        self.used = any(x is not None for x in (self.pos, self.head, self.nb, self.ob))
        self.cell = np.full((n, 2), np.iinfo(np.int64).min // 4, dtype=np.int64)
        self.hbin = np.full(n, 10**6, dtype=np.int64)
        self.nb_keys = np.empty(0, dtype=np.int64)
        self.ob_keys = np.empty(0, dtype=np.int64)
        self.G = 1 << 20

    def update(self, r) -> None:
        h = self.host
        n = h.n
        names = h.names
        changes: dict[int, list] = {}

        def add(i, op, pred, args):
            changes.setdefault(int(i), []).append((op, pred, args))

        if self.pos is not None:
            xy = r.pose[:, :2]
            lo = self.cell * CELL - POS_HYSTERESIS
            hi = (self.cell + 1) * CELL + POS_HYSTERESIS
            moved = np.nonzero(((xy < lo) | (xy > hi)).any(axis=1))[0]
            if len(moved):
                new = np.floor(xy[moved] / CELL).astype(np.int64)
                for i, (cx, cy) in zip(moved.tolist(), new.tolist()):
                    ox, oy = self.cell[i]
                    if ox > -10**15:
                        add(i, "-", self.pos, (names[i], _q(ox), _q(oy)))
                    add(i, "+", self.pos, (names[i], _q(cx), _q(cy)))
                self.cell[moved] = new
        if self.head is not None:
            t = wrap_angle(np.pi / 2 - r.pose[:, 2])           # clockwise from +y
            off = np.abs(wrap_angle(t - self.hbin * HEADING_STEP))
            moved = np.nonzero((off > HEADING_STEP / 2 + HEADING_HYSTERESIS) | (self.hbin == 10**6))[0]
            if len(moved):
                new = np.round(t[moved] / HEADING_STEP).astype(np.int64)
                for i, b in zip(moved.tolist(), new.tolist()):
                    old = int(self.hbin[i])
                    if old != 10**6:
                        add(i, "-", self.head, (names[i], round(old * HEADING_STEP, 4)))
                    add(i, "+", self.head, (names[i], round(b * HEADING_STEP, 4)))
                self.hbin[moved] = new
        if self.nb is not None:
            keys = np.unique(r.nb_robot.astype(np.int64) * n + r.nb_other)
            gone = np.setdiff1d(self.nb_keys, keys, assume_unique=True)
            came = np.setdiff1d(keys, self.nb_keys, assume_unique=True)
            for k in gone.tolist():
                add(k // n, "-", self.nb, (names[k // n], names[k % n]))
            for k in came.tolist():
                add(k // n, "+", self.nb, (names[k // n], names[k % n]))
            self.nb_keys = keys
        if self.ob is not None:
            i = r.ob_robot
            x, y, th = r.pose[i, 0], r.pose[i, 1], r.pose[i, 2]
            c, s = np.cos(th), np.sin(th)
            px = x + r.ob_fwd * c - r.ob_left * s
            py = y + r.ob_fwd * s + r.ob_left * c
            G = self.G
            cx = np.floor(px / CELL).astype(np.int64) + G // 2
            cy = np.floor(py / CELL).astype(np.int64) + G // 2
            keys = np.unique((i.astype(np.int64) * G + cx) * G + cy)
            gone = np.setdiff1d(self.ob_keys, keys, assume_unique=True)
            came = np.setdiff1d(keys, self.ob_keys, assume_unique=True)
            for op, ks in (("-", gone), ("+", came)):
                for k in ks.tolist():
                    rb, rest = divmod(k, G * G)
                    kx, ky = divmod(rest, G)
                    add(rb, op, self.ob, (names[rb], _q(kx - G // 2), _q(ky - G // 2)))
            self.ob_keys = keys
        for i in sorted(changes):
            ops = changes[i]

            def apply(vm, ops=ops):
                for op, pred, args in ops:
                    if op == "+":
                        vm.insert_fact(pred, args)
                    else:
                        vm.retract_fact(pred, args)
            h._activate(names[i], apply)


def _q(c: int) -> float:
    return round((c + 0.5) * CELL, 3)


def run_physical(program, config: PhysicalConfig, trace=None, recorder=None,
                 progress=None) -> PhysicalRunResult:
    return PhysicalFleet(program, config, trace, recorder, progress).run()
