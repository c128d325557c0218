"""The ensemble model the checker explores: N robot VMs, the messages and
actions in flight, and a discrete clock.

A state is every robot's VM (its fact store, open goals and armed
assertions), the `:-` matches each robot has fired, each robot's current
area, one FIFO channel per ordered pair of robots (the logical fleet's
reliable network delivers in send order per link), the actions in flight
and the clock. The transitions are the logical fleet's events:

    ("fire", r, draws)    robot r fires the rule and match its VM's own
                          `select_one_rule` picks when its PRNG returns
                          `draws` (one entry per draw, i.e. per class or
                          match list with more than one entry)
    ("deliver", s, d)     the oldest message on the link s -> d arrives
    ("complete", r, i)    action i of the in-flight list finishes at r
    ("timer", r)          r's due assertion deadlines fire
    ("tick", t)           the clock advances to t

Invariants (the fleet's, so that what is checked is what runs):
* an event other than a firing reaches a robot only when it is quiescent
  (the fleet runs a robot to quiescence on every event);
* firings, deliveries and completions take no time; the clock advances only
  when no robot can fire and no message is in flight, and never past the
  latest end of an action in flight or a due deadline;
* at one instant, completions may come before or after a deadline's timer
  (the fleet runs timers after every other event of their millisecond).

A successor shares every VM it did not change with its predecessor; a VM
that is shared is never mutated (`select_one_rule` only fills match caches).
"""

from __future__ import annotations

import copy
import io
import pickle
import re
import weakref
from dataclasses import dataclass, field

from rmr.fleet.world import DEFAULT_WORLD, World
from rmr.vm.errors import VMFault
from rmr.vm.machine import VM, LoadedProgram
from rmr.vm.values import Text, format_value
from rmr.verify.snapshot import snapshot, supported as snapshot_supported

# The checker replaces the work budget by cycle detection: a robot that
# never reaches quiescence is a cycle of the state graph, reported as such.
UNBOUNDED_WORK = 1 << 62


class ChoiceMismatch(Exception):
    """A scripted draw does not fit the VM (a choice file for another program)."""


class ChoiceScript:
    """Stands in for a robot's PRNG: `below(n)` returns the scripted index
    and records n. The VM calls it only when n > 1, so its draws are
    exactly the choice points of `select_one_rule`. `strict`: running out
    of draws is an error (replay); otherwise it returns 0 (enumeration)."""

    __slots__ = ("draws", "pos", "sizes", "strict")

    def __init__(self, draws: tuple[int, ...] = (), strict: bool = True) -> None:
        self.draws = draws
        self.pos = 0
        self.sizes: list[int] = []
        self.strict = strict

    def below(self, n: int) -> int:
        i = self.pos
        self.pos += 1
        self.sizes.append(n)
        if i < len(self.draws):
            v = self.draws[i]
            if not 0 <= v < n:
                raise ChoiceMismatch(f"draw {i + 1} is {v}, but the VM chose among {n}")
            return v
        if self.strict:
            raise ChoiceMismatch(f"the VM drew a choice among {n} that the script does not hold")
        return 0

    def taken(self) -> tuple[int, ...]:
        return tuple(self.draws[i] if i < len(self.draws) else 0 for i in range(self.pos))


# ------------------------------------------------------------------ facts as values

_TOKEN = re.compile(r'"(?:[^"\\]|\\.)*"|[^,\s()]+')
_UNESCAPE = {"\\\\": "\\", '\\"': '"', "\\n": "\n", "\\t": "\t"}
_parsed: dict[str, tuple] = {}


def _value(tok: str):
    if tok.startswith('"'):
        return Text(re.sub(r'\\[\\"nt]', lambda m: _UNESCAPE[m.group(0)], tok[1:-1]))
    if tok == "true":
        return True
    if tok == "false":
        return False
    try:
        return int(tok)
    except ValueError:
        pass
    try:
        return float(tok)
    except ValueError:
        return tok


def parse_fact(text: str) -> tuple[bool, str, tuple]:
    """`!name(a, b)` as `VM.facts` prints it -> (persistent, name, args)."""
    got = _parsed.get(text)
    if got is None:
        persistent = text.startswith("!")
        body = text[1:] if persistent else text
        name, _, rest = body.partition("(")
        got = (persistent, name, tuple(_value(t) for t in _TOKEN.findall(rest[:-1])))
        if len(_parsed) < 1_000_000:
            _parsed[text] = got
    return got


def fact_text(name: str, args: tuple, persistent: bool = False) -> str:
    return ("!" if persistent else "") + f"{name}({', '.join(format_value(a) for a in args)})"


# ------------------------------------------------------------------ the state

@dataclass(frozen=True, slots=True)
class InFlight:
    """An action running at `robot`, to end within [earliest, latest] (ms)."""
    robot: str
    pred: int
    args: tuple
    earliest: int
    latest: int


@dataclass(slots=True)
class State:
    vms: dict[str, VM]
    fired: dict[str, frozenset]                  # robot -> {(rule id, matched)} of `:-` rules
    area: dict[str, str | None]
    channels: dict[tuple[str, str], tuple]       # (src, dst) -> ((pred, args), ...) oldest first
    actions: tuple[InFlight, ...]
    now: int = 0
    choices: dict | None = field(default=None)   # robot -> [(draws, rule, frame, matched)] | VMFault

    def faulted(self) -> list[VMFault]:
        return [vm.fault for vm in self.vms.values() if vm.fault is not None]


@dataclass(frozen=True)
class ModelConfig:
    robots: tuple[str, ...]
    world: World = DEFAULT_WORLD
    capacity: int = 100_000
    # action name -> (min ms, max ms); moveto defaults to the world's travel time
    action_time: dict = field(default_factory=dict)


# Copying a VM leaves the shared, immutable LoadedProgram out: the copy's
# pickle refers to it by a token of this process (a per-pickler dispatch
# table, so nothing global changes how LoadedProgram pickles elsewhere).
_PROGRAMS: dict[int, LoadedProgram] = {}


def _program_by_token(token: int) -> LoadedProgram:
    return _PROGRAMS[token]


class _Copier:
    """Copies VMs by pickle, the program left out. A VM that is in a stored
    state is never mutated, so its pickle is kept for its next copy (one
    dump, a load per copy); `pickled` gives it (the explorer keeps it to
    rebuild the VM), `adopt` records a VM's known pickle."""

    def __init__(self, program: LoadedProgram) -> None:
        token = id(program)
        _PROGRAMS[token] = program
        self.table = {LoadedProgram: lambda p: (_program_by_token, (id(p),))}
        self.dumps: "weakref.WeakKeyDictionary[VM, bytes]" = weakref.WeakKeyDictionary()

    def pickled(self, vm: VM) -> bytes:
        data = self.dumps.get(vm)
        if data is None:
            buf = io.BytesIO()
            pickler = pickle.Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL)
            pickler.dispatch_table = self.table
            pickler.dump(vm)
            data = self.dumps[vm] = buf.getvalue()
        return data

    def adopt(self, vm: VM, data: bytes) -> None:
        self.dumps[vm] = data

    def __call__(self, vm: VM) -> VM:
        return pickle.loads(self.pickled(vm))


class Model:
    """The transition system of one program on one fleet."""

    def __init__(self, program: LoadedProgram, config: ModelConfig, observe=None,
                 log=None, clone: str = "snapshot") -> None:
        self.program = program
        self.config = config
        self.robots = config.robots
        self.observe = observe                  # robot -> VM observer (replay only)
        self.log = log                          # fleet-level trace records (replay only)
        self.timed = bool(program.assertions)
        self.moveto = program.pred_by_name.get("moveto")
        self.location = program.pred_by_name.get("location")
        self._memo = {id(program): program}
        self.clone = clone
        self._pickle_copy = _Copier(program)
        self._choices: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    # ---------------------------------------------------------------- start

    def initial(self) -> State:
        vms, area = {}, {}
        for rid in self.robots:
            vm = VM(self.program, rid, 0, capacity=self.config.capacity,
                    work_budget=UNBOUNDED_WORK,
                    observe=self.observe(rid) if self.observe else None)
            try:
                vm.start(0)
                if self.config.world.neighbors == "all":
                    neighbor = self.program.pred_by_name.get("neighbor")
                    if neighbor is not None:
                        for other in self.robots:
                            if other != rid:
                                vm.insert_fact(neighbor, (rid, other))
            except VMFault as fault:
                vm.fault = fault
                self._log_fault(rid, fault)
            vm.take_outputs()
            vms[rid] = vm
            area[rid] = self._location_of(vm, rid)
        return State(vms, {rid: frozenset() for rid in self.robots}, area, {}, ())

    def _location_of(self, vm: VM, rid: str) -> str | None:
        if self.location is None:
            return None
        name = self.program.names[self.location]
        for text in vm.facts(generated=True):
            persistent, n, args = parse_fact(text)
            if n == name and args and args[0] == rid and len(args) > 1:
                return args[1]
        return None

    # ---------------------------------------------------------------- enabledness

    def choices(self, state: State, rid: str):
        """Every choice robot rid's `select_one_rule` could make: a list of
        (draws, rule, frame, matched), [] when it is quiescent, or the VMFault
        its matching raised."""
        if state.choices is None:
            state.choices = {}
        got = state.choices.get(rid)
        if got is None:
            vm = state.vms[rid]
            got = state.choices[rid] = [] if vm.fault is not None else self.vm_choices(vm)
        return got

    def vm_choices(self, vm: VM):
        """`choices` of one VM that has no fault (cached: a stored VM never changes)."""
        cached = self._choices.get(vm)
        if cached is not None:
            return cached
        saved = vm.prng
        out: list = []
        stack: list[tuple[int, ...]] = [()]
        try:
            while stack:
                prefix = stack.pop()
                script = ChoiceScript(prefix, strict=False)
                vm.prng = script
                picked = vm.select_one_rule()
                if picked is None:
                    break
                draws = script.taken()
                for j in range(len(prefix), len(draws)):
                    for alt in range(1, script.sizes[j]):
                        stack.append(draws[:j] + (alt,))
                out.append((draws, *picked))
        except VMFault as fault:
            out = fault
        finally:
            vm.prng = saved
        if isinstance(out, list):
            out.sort(key=lambda c: c[0])
        if self.observe is None:
            self._choices[vm] = out
        return out

    def quiescent(self, state: State, rid: str) -> bool:
        c = self.choices(state, rid)
        return isinstance(c, list) and not c

    def labels(self, state: State) -> list[tuple]:
        """Every enabled transition of `state`, in a fixed order."""
        out: list[tuple] = []
        busy = False
        for rid in self.robots:
            c = self.choices(state, rid)
            if isinstance(c, VMFault):
                out.append(("fire", rid, ()))
                busy = True
            else:
                for draws, *_ in c:
                    out.append(("fire", rid, draws))
                busy = busy or bool(c)
        for (src, dst), queue in sorted(state.channels.items()):
            if queue and self.quiescent(state, dst):
                out.append(("deliver", src, dst))
                busy = True
        for i, a in enumerate(state.actions):
            if (not self.timed or a.earliest <= state.now) and self.quiescent(state, a.robot):
                out.append(("complete", a.robot, i))
        # Timers run after every other event of their millisecond: an action
        # that must end now (latest == now) completes before them.
        if (self.timed and not busy and not any(m for m in state.channels.values())
                and all(a.latest > state.now for a in state.actions)):
            due = False
            for rid in self.robots:
                vm = state.vms[rid]
                d = None if vm.fault else vm.next_deadline()
                if d is not None and d <= state.now:
                    out.append(("timer", rid))
                    due = True
            if not due:
                t = self.next_time(state)
                if t is not None:
                    out.append(("tick", t))
        return out

    def next_time(self, state: State) -> int | None:
        points = [a.earliest for a in state.actions if a.earliest > state.now]
        points += [a.latest for a in state.actions]
        for vm in state.vms.values():
            d = None if vm.fault else vm.next_deadline()
            if d is not None:
                points.append(d)
        later = [p for p in points if p > state.now]
        return min(later) if later else None

    # ---------------------------------------------------------------- steps

    def _next(self, state: State) -> State:
        return State(dict(state.vms), dict(state.fired), dict(state.area),
                     dict(state.channels), state.actions, state.now)

    def step(self, vm: VM, fired: frozenset, area, now: int, rid: str, event: tuple,
             state: State | None = None):
        """One robot's own part of a transition, on a copy of `vm` (`vm` is
        unchanged): (its new VM, fired `:-` matches, area, outputs, ids of the
        assertions the step violated). `event` is ("fire", draws, picked),
        ("insert", pred, args), ("complete", pred, args) or ("timer",).
        `state`: the state the step is part of, for the log only."""
        kind = event[0]
        vm = self.copy_vm(vm)
        before = [c.violated for c in vm.assertion_counts] if kind == "timer" else None
        try:
            if kind == "fire":
                _, draws, picked = event
                if picked is None:
                    saved = vm.prng
                    vm.prng = ChoiceScript(draws, strict=True)
                    try:
                        picked = vm.select_one_rule()
                    finally:
                        vm.prng = saved
                    if picked is None:
                        raise ChoiceMismatch(f"robot {rid} has no rule to fire")
                rule, frame, matched = picked
                vm.fire(rule, frame, matched)
                if not rule.linear:
                    fired = fired | {(rule.id, matched)}
            elif kind == "insert":
                vm.now = now
                vm.insert_fact(event[1], event[2])
            elif kind == "complete":
                pred, args = event[1], event[2]
                if pred == self.moveto:
                    area = args[1]
                vm.now = now
                vm.complete_action(pred, args)
            elif kind == "timer":
                vm.fire_timers(now)
            else:
                raise ValueError(f"unknown robot event {event!r}")
        except VMFault as fault:
            self._fault(now, vm, rid, fault, state)
            return vm, fired, area, [], ()
        violated = () if before is None else tuple(
            a for a, c in enumerate(vm.assertion_counts) if c.violated > before[a])
        return vm, fired, area, vm.take_outputs(), violated

    def copy_vm(self, vm: VM) -> VM:
        if self.observe is None:
            if self.clone == "snapshot" and snapshot_supported(vm):
                return snapshot(vm)
            if self.clone in ("pickle", "snapshot"):
                return self._pickle_copy(vm)
        return copy.deepcopy(vm, dict(self._memo))

    def apply(self, state: State, label: tuple, picked=None) -> State:
        """The successor of `state` by `label` (a new State; `state` unchanged).
        `picked`: the (rule, frame, matched) the draws select, when known."""
        kind = label[0]
        nxt = self._next(state)
        if kind == "fire":
            rid, event = label[1], ("fire", label[2], picked)
        elif kind == "deliver":
            _, src, rid = label
            queue = nxt.channels[(src, rid)]
            (pred, args), rest = queue[0], queue[1:]
            if rest:
                nxt.channels[(src, rid)] = rest
            else:
                del nxt.channels[(src, rid)]
            if self.log:
                self.log({"event": "deliver", "robot": src, "to": rid,
                          "fact": self.program.fact_text(pred, args)}, nxt)
            if self.program.is_action[pred]:
                self._start_action(nxt, rid, pred, args)
                return nxt
            event = ("insert", pred, args)
        elif kind == "complete":
            _, rid, i = label
            a = state.actions[i]
            nxt.actions = state.actions[:i] + state.actions[i + 1:]
            if self.log:
                self.log({"event": "action_done", "robot": rid,
                          "action": self.program.fact_text(a.pred, a.args)}, nxt)
            event = ("complete", a.pred, a.args)
        elif kind == "timer":
            rid, event = label[1], ("timer",)
        elif kind == "tick":
            nxt.now = label[1]
            return nxt
        else:
            raise ValueError(f"unknown transition {label!r}")
        vm, nxt.fired[rid], nxt.area[rid], outputs, _ = self.step(
            state.vms[rid], state.fired[rid], state.area.get(rid), nxt.now, rid, event, nxt)
        nxt.vms[rid] = vm
        self._route(nxt, rid, outputs)
        return nxt

    def successors(self, state: State, labels: list[tuple]) -> list[tuple[tuple, State]]:
        """(label, successor) for each label, firings from the enumerated choices."""
        out = []
        for label in labels:
            picked = None
            if label[0] == "fire":
                c = self.choices(state, label[1])
                if isinstance(c, VMFault):
                    nxt = self._next(state)
                    vm = nxt.vms[label[1]] = self.copy_vm(state.vms[label[1]])
                    self._fault(nxt.now, vm, label[1], c, nxt)
                    out.append((label, nxt))
                    continue
                picked = next(tuple(x[1:]) for x in c if x[0] == label[2])
            out.append((label, self.apply(state, label, picked)))
        return out

    def _fault(self, now: int, vm: VM, rid: str, fault: VMFault, state=None) -> None:
        fault.time_ms = now
        vm.fault = fault
        vm.take_outputs()
        self._log_fault(rid, fault, state)

    def _log_fault(self, rid: str, fault: VMFault, state: State | None = None) -> None:
        if self.log:
            self.log({"event": "error", "robot": rid, "code": fault.code,
                      "message": fault.message,
                      "rule": fault.where.name if fault.where else None,
                      "line": fault.where.line if fault.where else None}, state)

    def _route(self, state: State, rid: str, outputs) -> None:
        for out in outputs:
            if out.kind == "action":
                self._start_action(state, rid, out.pred, out.args)
            elif out.to == rid or out.to in state.vms:
                key = (rid, out.to)
                state.channels[key] = state.channels.get(key, ()) + ((out.pred, out.args),)
                if self.log:
                    self.log({"event": "send", "robot": rid, "to": out.to,
                              "fact": self.program.fact_text(out.pred, out.args)}, state)
            elif self.log:
                self.log({"event": "dropped", "robot": rid, "to": out.to,
                          "fact": self.program.fact_text(out.pred, out.args)}, state)

    def duration(self, area, pred: int, args: tuple) -> tuple[int, int] | None:
        """The action's duration range in ms, or None: the host does not run it
        (the logical fleet records it; it never completes)."""
        name = self.program.names[pred]
        given = self.config.action_time.get(name)
        if given is not None:
            return given
        if pred == self.moveto:
            d = self.config.world.travel_ms(area, args[1])
            return (d, d)
        return None

    def _start_action(self, state: State, rid: str, pred: int, args: tuple) -> None:
        span = self.duration(state.area.get(rid), pred, args)
        if self.log:
            self.log({"event": "action_start", "robot": rid, "hosted": span is not None,
                      "action": self.program.fact_text(pred, args)}, state)
        if span is None:
            return
        lo, hi = span
        state.actions = tuple(sorted(
            state.actions + (InFlight(rid, pred, args, state.now + lo, state.now + hi),),
            key=lambda a: (a.robot, a.pred, repr(a.args), a.earliest, a.latest)))
