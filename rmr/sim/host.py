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
* Actions. `moveto(R, A)` is the host's own (moveto.py), driven for the
  whole fleet at once from each robot's sensed pose: A's parking slot (a
  free point inside A, agreed by radio among the robots: parking.py), a
  path (A*, or the straight line when it is free), field-of-view avoidance
  (motion.Navigator). The formation natives come from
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
scheduler agent, its moveto) see only its own sensing, its map and its
messages. The parts, one job each: the world and its referee (world.py),
the robots' view of a sweep (sensing.py), sensing -> facts (facts.py),
moveto (moveto.py, parking.py, motion.py, planning.py, avoidance.py),
the natives (robot_natives.py), deadlines -> the scheduler
(deadlines.py), radio delivery (delivery.py), the result (result.py);
this module is the clock and the loop that runs them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from rmr.fleet.fleet import Fleet, FleetConfig, FleetError
from rmr.fleet.network import Network
from rmr.sim.deadlines import FAR_DEADLINE_S, Deadlines  # noqa: F401  (re-exported)
from rmr.sim.delivery import Delivery, RadioNetwork
from rmr.sim.facts import CELL, SensedFacts  # noqa: F401  (re-exported)
from rmr.sim.motion import Navigator
from rmr.sim.moveto import MoveTo
from rmr.sim.natives import NATIVES, Outcomes, load_natives
from rmr.sim.parking import Parking
from rmr.sim.planning import scenario_grid
from rmr.sim.radio import MessagePool
from rmr.sim.result import PhysicalRunResult
from rmr.sim.robot_natives import NativeRunner
from rmr.sim.scenario import Scenario
from rmr.sim.world import PHYSICS_RATE, World, wrap_angle

DEFAULT_LIMIT_S = 600.0         # a physical run without --until stops here
SETTLE_S = 30.0                 # s parked robots may go on settling after everything else


@dataclass(frozen=True)
class PhysicalConfig(FleetConfig):
    scenario: Scenario | None = None
    limit_s: float = DEFAULT_LIMIT_S        # used when until_ms is None
    policy: str = "edf"                     # the scheduler's order ("fcfs" to compare)
    pose_trace_s: float = 0.0               # > 0: trace every robot's pose this often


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
        self.outcomes = Outcomes()
        self.deadlines = Deadlines(n, self.pool, config.policy,
                                   lambda i: self.vms[self.names[i]].armed())
        self.parking = Parking(sc, n, self.pool, self.navigator)
        self.moveto = MoveTo(sc, self.grid, self.navigator, self.parking, self.deadlines,
                             self.pool, self.outcomes)
        self.parking.on_moved = self.moveto.retarget
        try:
            natives = load_natives()
        except Exception as e:       # a broken native module must not stop every run
            natives = NATIVES
            self.warnings.append(f"the shipped native actions could not be loaded "
                                 f"({type(e).__name__}: {e}); only moveto runs natively")
        self.natives = NativeRunner(sc, self.names, natives, self.pool, self.navigator,
                                    self.grid, config.seed, self.outcomes)
        self.delivery = Delivery(self.network, self.names, self.deadlines, self.moveto,
                                 self.parking, self.natives, recorder)
        self.pool.on_lost = self.delivery.lost
        self._k: int | None = None          # the next physics tick
        self._settling_since: float | None = None
        self._timer_seq = [0] * n
        self.makespan = 0.0
        self._control_every = max(1, round(PHYSICS_RATE / sc.body.control_rate))
        self._period = self._control_every / PHYSICS_RATE
        self.readings = None
        self._sensed = SensedFacts(program, self.names, self._activate)
        # moveto is driven by the vectorised motion layer; the other shipped
        # actions are natives ticked with a RobotIO
        self.hosted = {}
        for p, name in enumerate(program.names):
            if program.is_action[p] and (name == "moveto" or name in natives):
                self.hosted[p] = self._start_native

    @property
    def running(self) -> dict:
        """The natives in progress: robot -> [robot_natives.Running]."""
        return self.natives.running

    def robot_side(self) -> dict:
        """The parts that decide for the robots (tests/sim/test_robot_side.py
        checks that none of them can reach the world)."""
        return {"navigator": self.navigator, "avoidance": self.navigator.avoidance,
                "moveto": self.moveto, "parking": self.parking, "deadlines": self.deadlines,
                "natives": self.natives, "agent": self.deadlines.agents[0]}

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
        if self.moveto.exclusive and self.program.assertions:
            i = self.index[rid]
            seq = self.vms[rid].arming_seq
            if seq != self._timer_seq[i]:
                self._timer_seq[i] = seq
                self.deadlines.watch(i, self.queue.now / 1000)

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
        if (self.moveto.moves or self.natives.running or self.pool.pending
                or self.deadlines.engaged or self.navigator.active.any()):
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
            self.delivery(d, now)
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
        """One control tick: sense, then every robot-side part decides from
        the sweep; the world only receives the wheel commands."""
        nav = self.navigator
        # parked robots giving way or driving back are controlled too (without
        # them in `need` a robot stepping aside was never brought back)
        need = (nav.active.any() or nav.parked_busy() or self.natives.running
                or self.moveto.moves or self._sensed.used or self.world.wheel.any())
        if not need:
            return
        r = self.readings = self.world.sense()
        nav.observe(r)                     # robots decide from here on what they sensed
        if self._sensed.used:
            self._sensed.update(r)
        self.deadlines.tick(now)
        self.parking.tick(now)
        self.moveto.update(now)
        overrides = self.natives.tick(now, r) if self.natives.running else None
        v, om = nav.control(r, self._period)
        waiting = self.moveto.waiting()
        if waiting:
            rows = np.array([i for i, _ in waiting])
            faces = np.array([f for _, f in waiting])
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
        self.moveto.nav_events(now)
        self.deadlines.prune()
        self._settle_outcomes()

    # ------------------------------------------------------------ actions

    def _estimate(self, i: int) -> None:
        """Before robot i's first control tick it looks once: every robot-side
        decision starts from a sensed pose, never the world's."""
        if self.readings is None:
            self.readings = self.world.sense()
            self.navigator.observe(self.readings)
        self.navigator.now = self.queue.now / 1000

    def _start_native(self, rid: str, pred: int, args: tuple) -> None:
        name = self.program.names[pred]
        i = self.index[rid]
        self._estimate(i)
        if name == "moveto":
            self.moveto.start(i, pred, args, self.queue.now / 1000)
        else:
            self.natives.start(i, pred, args, name)
        self._settle_outcomes()

    def _settle_outcomes(self) -> None:
        """Complete or fail, in the robots' VMs, what moveto and the natives
        finished (completing one may start the next action)."""
        while self.outcomes.items:
            for i, pred, args, reason in self.outcomes.take():
                if reason is None:
                    self.makespan = max(self.makespan, self.queue.now / 1000)
                    self._complete(self.names[i], pred, args)
                else:
                    self._fail(i, pred, args, reason)

    def _fail(self, i: int, pred: int, args: tuple, reason: str) -> None:
        text = self.program.fact_text(pred, args)
        self.actions[self.names[i]].append({"t": self.queue.now / 1000, "action": text,
                                            "failed": reason})
        self._warn_once(f"fail:{text}", f"robot {self.names[i]}: {text} failed: {reason}")
        self._emit({"event": "action_failed", "robot": self.names[i], "action": text,
                    "reason": reason})

    # ------------------------------------------------------------ the result

    def _physical_result(self, end_ms: int, stopped: bool,
                         hit_limit: bool = False) -> PhysicalRunResult:
        base = self._result(end_ms)
        w = self.world
        poses = [tuple(p) for p in w.true_poses().tolist()]
        ps = self.pool.stats
        base.network["lost"] = self.delivery.lost_facts
        radio = {"messages": ps.sent, "bytes": ps.bytes, "frames": ps.frames,
                 "delivered": ps.delivered, "lost": ps.lost + ps.contention,
                 "contention": ps.contention, "noise": ps.lost,
                 "out_of_range": ps.out_of_range}
        radio.update(self.parking.counts())
        return PhysicalRunResult(
            base.seed, base.robots, base.assertions, base.network, base.time_ms, base.warnings,
            base.events, base.faults, base.unimplemented, hit_limit, poses=poses,
            contacts=w.contacts_robot, obstacle_contacts=w.contacts_obstacle,
            makespan=self.makespan, radio=radio,
            corridor_order=list(self.moveto.gate_entries), armed=list(self.deadlines.log),
            physics_steps=w.steps, stopped_at_limit=stopped)


def run_physical(program, config: PhysicalConfig, trace=None, recorder=None,
                 progress=None) -> PhysicalRunResult:
    return PhysicalFleet(program, config, trace, recorder, progress).run()
