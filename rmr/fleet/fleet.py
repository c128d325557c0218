"""The logical fleet: N robots, each with its own VM, on one virtual clock.

Per event (a robot starting, a fact message delivered, an action completed,
an assertion deadline) the robot concerned runs its VM to quiescence, then
the fleet takes its outputs: actions go to the simulated stdlib (`moveto`
completes after the travel time and inserts what the action `ensures`;
an action the host does not implement is recorded, never completes, and is
warned about once per action name with W200), facts for other robots
go to the reliable network.

The run ends when no event is pending (no message in flight, no action
running, no armed timer) or at `until`. Growth the per-robot limits
(capacity, work budget) cannot see is bounded fleet-wide (`FleetLimits`):
messages in flight per link and in total, firings at one virtual instant,
and wall-clock time; each ends the run with its own code and names where
the growth was. Everything random comes from the
seed: the network's `random.Random(seed)` and each robot's PRNG
(`robot_seed(seed, index)`), so a run is reproducible bit for bit.

When rmr/fleet/native.py admits a run (C engine, no trace, a loss-free
radio) its event loop runs in C, with the same result.
"""

from __future__ import annotations

import random
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Callable

from rmr.fleet import native
from rmr.fleet.events import EventQueue
from rmr.fleet.network import Network, NetworkConfig
from rmr.fleet.world import DEFAULT_WORLD, World
from rmr.vm.errors import VMFault
from rmr.vm import engine
from rmr.vm.machine import DEFAULT_CAPACITY, DEFAULT_WORK_BUDGET, VM, LoadedProgram
from rmr.vm.values import robot_seed

TIMER_PHASE = 1


def unimplemented_warning(action: str, host: str) -> str:
    """W200, worded once for every host that records an action it cannot run."""
    return (f"W200: action {action} is not implemented by the {host}; it is recorded and "
            "never completes (nothing it ensures is inserted)")


class FleetError(ValueError):
    """The program cannot run on this fleet or world (code: E2xx)."""

    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code = code
        self.message = message


class FleetLimitError(FleetError):
    """A fleet-wide limit ended the run (E208-E211); the message says where
    the growth was."""


@dataclass(frozen=True)
class FleetLimits:
    """Fleet-wide bounds (docs/runtime.md, Limits). Defaults stay far from any
    program the samples run; a program whose messages or firings multiply
    meets them within seconds."""
    in_flight_per_link: int = 1024       # unacknowledged fact messages on one link
    in_flight: int | None = None         # ... in the whole fleet; None: 16 384 + 64 per robot
    firings_per_instant: int | None = None   # None: 100 000 + 1 000 per robot
    wall_seconds: float = 600.0          # wall-clock time of the whole run

    def in_flight_cap(self, robots: int) -> int:
        return self.in_flight if self.in_flight is not None else 16_384 + 64 * robots

    def firings_cap(self, robots: int) -> int:
        if self.firings_per_instant is not None:
            return self.firings_per_instant
        return 100_000 + 1_000 * robots


WALL_CHECK_EVERY = 256                   # events between two looks at the wall clock


@dataclass(frozen=True)
class FleetConfig:
    robots: tuple[str, ...] = ("r1",)
    seed: int = 0
    until_ms: int | None = None
    network: NetworkConfig = field(default_factory=NetworkConfig)
    world: World = DEFAULT_WORLD
    capacity: int = DEFAULT_CAPACITY
    work_budget: int = DEFAULT_WORK_BUDGET
    limits: FleetLimits = field(default_factory=FleetLimits)


@dataclass
class RobotReport:
    id: str
    facts: list[str]
    actions: list[dict]
    firings: int
    fault: VMFault | None = None
    goals: list[dict] = field(default_factory=list)     # {"goal": text, "reached": bool}


@dataclass
class RunResult:
    seed: int
    robots: list[RobotReport]
    assertions: list[dict]
    network: dict
    time_ms: int
    warnings: list[str]
    events: int
    faults: list[VMFault]
    unimplemented: list[str] = field(default_factory=list)   # action names warned W200
    hit_limit: bool = False          # stopped at the time limit with events still pending

    def robot(self, rid: str) -> RobotReport:
        return next(r for r in self.robots if r.id == rid)

    def as_json(self) -> dict:
        return {
            "seed": self.seed,
            "time": self.time_ms / 1000,
            "robots": [{"id": r.id, "facts": r.facts, "actions": r.actions,
                        "firings": r.firings, "goals": r.goals,
                        **({"error": _fault_json(r.fault)} if r.fault else {})}
                       for r in self.robots],
            "assertions": self.assertions,
            "network": self.network,
            "warnings": self.warnings,
            "unimplemented_actions": self.unimplemented,
            "hit_limit": self.hit_limit,
        }


def _fault_json(f: VMFault) -> dict:
    w = f.where
    return {"code": f.code, "message": f.message, "robot": f.robot, "t": f.time_ms / 1000,
            "rule": w.name if w else None, "file": w.file if w else None,
            "line": w.line if w else None}


Trace = Callable[[dict], None]


class Fleet:
    """The logical fleet, and the base of every host of the VM: VM activation
    and output routing, timers, action records, W200 warnings and the result.
    A host subclass overrides the hooks `_make_network`, `_check_world`,
    `_start_action`'s `hosted` table and `run`; rmr/sim/host.py is one."""

    HOST_NAME = "logical fleet"
    native_loop = True       # run in the C loop when rmr/fleet/native.py admits the run

    def __init__(self, program: LoadedProgram, config: FleetConfig,
                 trace: Trace | None = None) -> None:
        self.program = program
        self.config = config
        self.trace = trace
        # the wall-clock budget covers the fleet's construction too
        self._wall_deadline = time.monotonic() + config.limits.wall_seconds
        self._wall_tick = 0
        self.events = 0
        self.queue = self._make_queue()
        self._check_program()
        self.network = self._make_network()
        self.members = frozenset(config.robots)     # every robot of the fleet
        self.vms: dict[str, VM] = {}                # the robots this host runs
        local = self._local_robots()
        for index, rid in enumerate(config.robots):
            if rid not in local:
                continue
            self.vms[rid] = engine.new_vm(engine.engine_of(program), program, rid,
                                          robot_seed(config.seed, index),
                                          capacity=config.capacity,
                                          work_budget=config.work_budget,
                                          observe=self._vm_observer(rid) if trace else None)
            self._check_wall()
        self.actions: dict[str, list[dict]] = {rid: [] for rid in self.vms}
        self.area: dict[str, str | None] = {rid: None for rid in self.vms}
        self.warnings: list[str] = []
        self.unimplemented: list[str] = []
        self._warned: set[str] = set()
        self._timer_events: dict[str, object] = {}
        self.faults: list[VMFault] = []
        self._location = program.pred_by_name.get("location")
        self._moveto = program.pred_by_name.get("moveto")
        self.hosted = {self._moveto: self._moveto_action} if self._moveto is not None else {}
        limits = config.limits
        self._firings_cap = limits.firings_cap(len(config.robots))
        self._in_flight_cap = limits.in_flight_cap(len(config.robots))
        self._instant = -1                          # the virtual ms being counted
        self._instant_firings = 0
        self._instant_by_robot: Counter = Counter()
        self._instant_outputs: Counter = Counter()  # predicate -> outputs at this instant

    def _make_queue(self):
        """Virtual time (a robot process of rmr/net runs on the wall clock)."""
        return EventQueue()

    def _local_robots(self) -> frozenset[str]:
        """The robots whose VMs run in this host (all of them here; one in a
        robot process of rmr/net)."""
        return frozenset(self.config.robots)

    def _make_network(self) -> Network:
        return Network(self.queue, random.Random(self.config.seed), self.config.network,
                       deliver=self._deliver,
                       observe=self._observe_network if self.trace else None)

    def _check_program(self) -> None:
        fleet = set(self.config.robots)
        missing = [r for r in self.program.robots if r not in fleet]
        if missing:
            raise FleetError("E206", f"the program names robot(s) {', '.join(missing)} but the "
                             f"fleet is {', '.join(self.config.robots)}; run with more robots "
                             "or name them in a scenario file")
        if len(fleet) != len(self.config.robots):
            raise FleetError("E206", "a robot is named twice in the fleet")
        self._check_world()

    def _check_world(self) -> None:
        world = self.config.world
        unknown = [a for a in self.program.areas if not world.has_area(a)]
        if unknown:
            raise FleetError("E204", f"area(s) {', '.join(unknown)} are not in the world "
                             f"{world.source} (it has {', '.join(sorted(world.areas))})")

    # ---------------------------------------------------------------- the run

    def run(self) -> RunResult:
        if type(self) is Fleet and native.eligible(self):
            status = native.run(self)
            if status == native.WALL:
                self._wall_limit()
            if status == native.DONE:
                for rid, now, pred, args in self.native_actions:
                    self._record_action(rid, now, pred, args)
                return self._end(self.native_pending)
            self._restart()
        for rid in self.vms:
            self.queue.schedule(0, self._start, rid)
        until = self.config.until_ms
        while True:
            t = self.queue.next_time()
            if t is None or (until is not None and t > until):
                break
            self.queue.step()
            self.events += 1
            self._check_wall()
        return self._end(self.queue.next_time() is not None)

    def _restart(self) -> None:
        """A fresh fleet for the Python loop after the C loop stopped (the
        wall-clock budget still counts from the first start)."""
        deadline = self._wall_deadline
        self.__init__(self.program, self.config, self.trace)
        self._wall_deadline = deadline
        self.native_loop = False

    def _end(self, pending: bool) -> RunResult:
        until = self.config.until_ms
        end = self.queue.now if until is None or not pending else until
        result = self._result(end)
        result.hit_limit = until is not None and pending
        return result

    def _activate(self, rid: str, what: Callable[[VM], None]) -> None:
        """Let robot `rid` react to something, run it to quiescence, route its outputs."""
        vm = self.vms[rid]
        if vm.fault:
            return
        vm.now = self.queue.now
        fired = vm.firings
        try:
            what(vm)
            vm.compute_predicate()
        except VMFault as fault:
            vm.fault = fault
            fault.time_ms = self.queue.now
            self.faults.append(fault)
            self._emit({"event": "error", "robot": rid, "code": fault.code,
                        "message": fault.message,
                        "rule": fault.where.name if fault.where else None,
                        "line": fault.where.line if fault.where else None})
            old = self._timer_events.pop(rid, None)
            if old is not None:
                self.queue.cancel(old)
            vm.take_outputs()
            return
        outputs = vm.take_outputs()
        self._count_instant(rid, vm.firings - fired, outputs)
        for out in outputs:
            if out.kind == "action":
                self._start_action(rid, out.pred, out.args)
            elif out.to == rid:
                self.queue.after(0, self._local, rid, out.pred, out.args)
            elif out.to in self.members:
                self.network.send(rid, out.to, (out.pred, out.args))
                self._check_in_flight(rid, out.to)
            else:
                self._warn_once(f"send:{out.to}", f"robot {rid} sent "
                                f"{self.program.fact_text(out.pred, out.args)} to {out.to}, "
                                "which is not in the fleet; it was dropped")
        self._arm_timer(rid)

    def _start(self, rid: str) -> None:
        def start(vm: VM) -> None:
            vm.start(self.queue.now)
            if self.config.world.neighbors == "all":
                neighbor = self.program.pred_by_name.get("neighbor")
                if neighbor is not None:
                    for other in self.config.robots:
                        if other != rid:
                            vm.insert_fact(neighbor, (rid, other))
            if self._location is not None:
                for pred, fact, _ in vm.store.items():
                    if pred == self._location and fact[0] == rid:
                        self.area[rid] = fact[1]
                        break
        self._activate(rid, start)

    def _local(self, rid: str, pred: int, args: tuple) -> None:
        self._receive(rid, pred, args)

    def _deliver(self, src: str, dst: str, payload, seq: int) -> None:
        pred, args = payload
        self._receive(dst, pred, args)

    def _receive(self, rid: str, pred: int, args: tuple) -> None:
        if self.program.is_action[pred]:
            self._start_action(rid, pred, args)
            self._arm_timer(rid)
        else:
            self._activate(rid, lambda vm: vm.insert_fact(pred, args))

    # ---------------------------------------------------------------- actions

    def _start_action(self, rid: str, pred: int, args: tuple) -> None:
        host = self._record_action(rid, self.queue.now, pred, args)
        if host is not None:
            host(rid, pred, args)

    def _record_action(self, rid: str, now: int, pred: int, args: tuple):
        """An action started at `now`: in the robot's record, W200 once if no
        host runs it; the host that runs it, or None."""
        text = self.program.fact_text(pred, args)
        self.actions[rid].append({"t": now / 1000, "action": text})
        host = self.hosted.get(pred)
        if host is None:
            name = self.program.names[pred]
            if name not in self._warned:
                self.unimplemented.append(name)
            self._warn_once(name, unimplemented_warning(name, self.HOST_NAME))
        return host

    def _moveto_action(self, rid: str, pred: int, args: tuple) -> None:
        goal = args[1]
        duration = self.config.world.travel_ms(self.area[rid], goal)
        self.queue.after(duration, self._complete, rid, pred, args)

    def _complete(self, rid: str, pred: int, args: tuple) -> None:
        if pred == self._moveto:
            self.area[rid] = args[1]
        if self.trace:
            self._emit({"event": "action_done", "robot": rid,
                        "action": self.program.fact_text(pred, args)})
        self._activate(rid, lambda vm: vm.complete_action(pred, args))

    # ---------------------------------------------------------------- timers

    def _arm_timer(self, rid: str) -> None:
        vm = self.vms[rid]
        deadline = None if vm.fault else vm.next_deadline()
        old = self._timer_events.get(rid)
        if old is not None and not old.cancelled and deadline is not None and old.time == deadline:
            return
        if old is not None:
            self.queue.cancel(old)
            del self._timer_events[rid]
        if deadline is not None:
            at = max(deadline, self.queue.now)
            self._timer_events[rid] = self.queue.schedule(at, self._timer, rid, phase=TIMER_PHASE)

    def _timer(self, rid: str) -> None:
        self._timer_events.pop(rid, None)
        now = self.queue.now
        self._activate(rid, lambda vm: vm.fire_timers(now))

    # ---------------------------------------------------------------- fleet-wide limits

    def _count_instant(self, rid: str, firings: int, outputs) -> None:
        """Firings of the fleet at the current virtual instant (E210 beyond the cap)."""
        now = self.queue.now
        if now != self._instant:
            self._instant = now
            self._instant_firings = 0
            self._instant_by_robot.clear()
            self._instant_outputs.clear()
        if not firings:
            return
        self._instant_firings += firings
        self._instant_by_robot[rid] += firings
        for out in outputs:
            self._instant_outputs[out.pred] += 1
        if self._instant_firings > self._firings_cap:
            robots = ", ".join(f"{r} {n}" for r, n in self._instant_by_robot.most_common(3))
            preds = ", ".join(f"{self.program.names[p]} {n}"
                              for p, n in self._instant_outputs.most_common(3)) or "none"
            top = self._instant_by_robot.most_common(1)[0][0]
            raise FleetLimitError(
                "E210", f"more than {self._firings_cap} rule firings at the virtual instant "
                f"t={now / 1000:g}s (--max-firings-per-instant): most firings at {robots}; "
                f"outputs by predicate: {preds}; facts held by {top}: "
                f"{self._store_summary(top)}")

    def _check_in_flight(self, src: str, dst: str) -> None:
        """Messages sent and not yet acknowledged, per link (E208) and in all (E209)."""
        limits = self.config.limits
        net = self.network
        on_link = net.in_flight_on(src, dst)
        if on_link > limits.in_flight_per_link:
            raise FleetLimitError(
                "E208", f"more than {limits.in_flight_per_link} fact messages in flight on the "
                f"link {src}->{dst} at t={self.queue.now / 1000:g}s (--max-in-flight-link): "
                f"{self._flight_summary()}")
        if net.in_flight() > self._in_flight_cap:
            raise FleetLimitError(
                "E209", f"more than {self._in_flight_cap} fact messages in flight in the fleet at "
                f"t={self.queue.now / 1000:g}s (--max-in-flight): {self._flight_summary()}")

    def _check_wall(self) -> None:
        """The wall-clock budget of the run (E211), looked at every few events."""
        self._wall_tick += 1
        if self._wall_tick < WALL_CHECK_EVERY:
            return
        self._wall_tick = 0
        if time.monotonic() > self._wall_deadline:
            self._wall_limit()

    def _wall_limit(self) -> None:
        """E211, naming how far the run got."""
        busiest = sorted(self.vms.items(), key=lambda kv: -kv[1].firings)[:3]
        robots = ", ".join(f"{rid} {vm.firings}" for rid, vm in busiest)
        raise FleetLimitError(
            "E211", f"the run took more than {self.config.limits.wall_seconds:g} s of wall "
            f"time (--wall-limit) and reached virtual time t={self.queue.now / 1000:g}s "
            f"after {self.events} events; most firings: {robots}; "
            f"{self.network.in_flight()} messages in flight")

    def _flight_summary(self) -> str:
        links = ", ".join(f"{s}->{d} {n}" for s, d, n in self.network.busiest_links())
        preds = Counter(p[0] for p in self.network.unacked_payloads())
        kinds = ", ".join(f"{self.program.names[p]} {n}" for p, n in preds.most_common(3))
        return (f"{self.network.in_flight()} in flight; busiest links {links}; "
                f"by predicate: {kinds}")

    def _store_summary(self, rid: str) -> str:
        counts: Counter = Counter()
        for pred, _, copies in self.vms[rid].store.items():
            counts[pred] += copies
        return ", ".join(f"{self.program.names[p]} {n}" for p, n in counts.most_common(3)) or "none"

    # ---------------------------------------------------------------- reporting

    def _warn_once(self, key: str, message: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.warnings.append(message)

    def _emit(self, record: dict) -> None:
        if self.trace:
            self.trace({"t": self.queue.now / 1000, **record})

    def _vm_observer(self, rid: str):
        def observe(kind: str, **fields) -> None:
            self._emit({"event": kind, "robot": rid, **fields})
        return observe

    def _observe_network(self, kind: str, **fields) -> None:
        record = {"event": kind, "robot": fields.pop("src"), "to": fields.pop("dst"), **fields}
        payload = record.pop("payload", None)
        if payload is not None:
            record["fact"] = self.program.fact_text(*payload)
        self._emit(record)

    def _result(self, end_ms: int) -> RunResult:
        robots = [RobotReport(rid, vm.facts(), self.actions[rid], vm.firings, vm.fault,
                              self._goals(vm))
                  for rid, vm in self.vms.items()]
        assertions = []
        for a in self.program.assertions:
            met = sum(vm.assertion_counts[a.id].met for vm in self.vms.values())
            violated = sum(vm.assertion_counts[a.id].violated for vm in self.vms.values())
            pending = sum(vm.assertion_counts[a.id].armed for vm in self.vms.values())
            assertions.append({"assertion": a.where.name, "line": a.where.line,
                               "text": a.where.text, "met": met, "violated": violated,
                               "pending": pending})
        stats = self.network.stats.as_dict()
        return RunResult(self.config.seed, robots, assertions, stats, end_ms,
                         self.warnings, self.events, self.faults, list(self.unimplemented))

    def _goals(self, vm: VM) -> list[dict]:
        return goal_report(self.program, vm.robot, vm.open_goals)


def goal_report(program, robot: str, open_goals) -> list[dict]:
    """A robot's goals in program order: reached once a matching fact was
    derived (`open_goals`: the ids still open)."""
    out = []
    for gid, pred, owner, args in program.goals:
        if owner is None or owner == robot:
            out.append({"goal": program.fact_text(pred, (robot, *args)),
                        "reached": gid not in open_goals})
    return out


def run_fleet(program: LoadedProgram, config: FleetConfig, trace: Trace | None = None) -> RunResult:
    return Fleet(program, config, trace).run()
