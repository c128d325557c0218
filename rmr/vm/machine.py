"""One robot's virtual machine.

The main loop is the thesis' (Fig. 3.6):

    compute_predicate():  while (rule, match) := select_one_rule(): fire it
    select_one_rule():    collect the satisfied rules; those whose firing
                          would derive a fact matching an open goal of this
                          robot are high priority; pick uniformly at random
                          among the highest non-empty class, then uniformly
                          among that rule's (goal-deriving) matches.

The satisfied rules and their matches are not searched for at selection:
rmr/vm/matches.py keeps them up to date as facts enter and leave the store,
so a firing costs what it changed, not the size of the store or the number
of rules.

Actions go to the host as NEW_ACTION outputs, facts owned by other robots as
SEND outputs; the host inserts facts (`insert_fact`, action completion,
messages) and retracts sensed ones (`retract_fact`), and drives time
(`fire_timers`, `next_deadline`).

Invariants the tests state as laws:
* persistent facts are never removed;
* a `-o` firing removes exactly its matched consumable facts and adds exactly
  its head; a `:-` rule never fires twice on the same match (the tuple of
  matched facts, by value);
* same program, robot, seed and inputs -> the same sequence of firings.
"""

from __future__ import annotations

import collections
import gc
import heapq
from dataclasses import dataclass
from typing import Callable, Iterable

from rmr.codegen import ir
from rmr.codegen.format import ENSURE_CONST
from rmr.vm.code import constant_value
from rmr.vm.errors import LoadError, VMFault, Where
from rmr.vm.matches import Matching
from rmr.vm.plan import MATCH, BodyPlan, CompPlan, Emit, Plans, plan_body, plan_head
from rmr.vm.store import FactStore
from rmr.vm.values import ArithmeticFault, Prng, format_fact

DEFAULT_CAPACITY = 100_000
DEFAULT_WORK_BUDGET = 500_000
WILD = object()                         # an argument not known before the firing


# ------------------------------------------------------------------ the loaded program

@dataclass(slots=True)
class RulePlan:
    id: int
    linear: bool
    body: BodyPlan
    head: list
    goals: tuple[int, ...]              # the goals its head may derive (the IR's)
    reads: tuple[int, ...]              # predicates of the body's own matches
    nregs: int
    where: Where
    goal_set: frozenset = frozenset()


@dataclass(slots=True)
class AssertionPlan:
    id: int
    start: ir.Match
    finish: ir.Match
    deadline_ms: int
    deadline_reg: int | None
    violation: list
    nregs: int
    where: Where


class LoadedProgram:
    """A verified IR program prepared for execution; shared by a fleet's VMs."""

    def __init__(self, program: ir.Program) -> None:
        # plans hold no reference cycles: pause the cyclic GC while they are
        # built (with a large program's AST and IR alive, its collections made
        # loading 20,000 rules super-linear)
        paused = gc.isenabled()
        gc.disable()
        try:
            self._load(program)
        finally:
            if paused:
                gc.enable()

    def _load(self, program: ir.Program) -> None:
        self.ir = program
        npred = len(program.predicates)
        self.names = [program.predicate_name(p) for p in range(npred)]
        self.types = [p.types for p in program.predicates]
        self.persistent = [p.persistent for p in program.predicates]
        self.is_action = [p.is_action for p in program.predicates]
        self.generated = [p.generated for p in program.predicates]
        self.pred_by_name = {}
        for p in program.predicates:
            self.pred_by_name.setdefault(self.names[p.id], p.id)
            if p.interface is not None:
                self.pred_by_name.setdefault(program.strings[p.interface], p.id)
        # action -> [(fact, per argument: (True, parameter index) or (False, value))]
        self.ensures: dict[int, list[tuple[int, tuple[tuple[bool, object], ...]]]] = {
            a.pred: [(e.pred, tuple((False, constant_value(program, k & ~ENSURE_CONST))
                                    if k & ENSURE_CONST else (True, k) for k in e.params))
                     for e in a.ensures]
            for a in program.actions}
        plans = Plans(access=[set() for _ in range(npred)])
        self.rules: list[RulePlan] = []
        for rule in program.rules:
            body = plan_body(program, rule.body, frozenset(), plans)
            head = plan_head(program, rule.head, body.bound, plans)
            reads = tuple(dict.fromkeys(s[1] for s in body.steps if s[0] == MATCH))
            if not reads:
                raise LoadError(f"{program.rule_name(rule.id)} matches no fact")
            self.rules.append(RulePlan(rule.id, rule.linear, body, head, rule.goals, reads,
                                       rule.nregs, self._where(rule.id), frozenset(rule.goals)))
        # pred -> [(rule, the numbers of its body patterns of pred)], rule-id order
        self.readers: list[list[tuple[RulePlan, tuple[int, ...]]]] = [[] for _ in range(npred)]
        # pred -> the rules with >= 2 consumed patterns of pred (copies matter to them)
        self.copy_counting: list[list[RulePlan]] = [[] for _ in range(npred)]
        self.rules_by_goal: dict[int, list[RulePlan]] = {}
        for r in self.rules:
            patterns = r.body.patterns
            for pred in r.reads:
                self.readers[pred].append(
                    (r, tuple(k for k, p in enumerate(patterns) if p == pred)))
                if sum(c for p, c in zip(patterns, r.body.consumes) if p == pred) >= 2:
                    self.copy_counting[pred].append(r)
            for g in r.goal_set:
                self.rules_by_goal.setdefault(g, []).append(r)
        self.assertions = [
            AssertionPlan(a.id, a.start, a.finish, a.deadline_ms, a.deadline_reg,
                          plan_head(program, a.violation, frozenset(range(a.nregs)), plans),
                          a.nregs, self._assertion_where(a.id))
            for a in program.assertions]
        self.access = plans.access
        self.by_start: dict[int, list[AssertionPlan]] = {}
        self.by_finish: dict[int, list[AssertionPlan]] = {}
        for a in self.assertions:
            self.by_start.setdefault(a.start.pred, []).append(a)
            self.by_finish.setdefault(a.finish.pred, []).append(a)
        self.facts = [(f.pred, None if f.owner is None else constant_value(program, f.owner),
                       tuple(constant_value(program, k) for k in f.args)) for f in program.facts]
        self.goals = [(g.id, g.pred, None if g.owner is None else constant_value(program, g.owner),
                       tuple(constant_value(program, k) for k in g.args)) for g in program.goals]
        self.robots = tuple(dict.fromkeys(
            program.strings[c.word] for c in program.constants if c.type == "robot"))
        self.areas = tuple(dict.fromkeys(
            program.strings[c.word] for c in program.constants if c.type == "area"))

    def _where(self, rule: int) -> Where:
        d = self.ir.debug
        if d is None or rule >= len(d.rules):
            return Where(f"rule {rule}")
        r = d.rules[rule]
        return Where(r.name, d.files[r.span.file], r.span.line, r.span.col,
                     r.span.end_line, r.span.end_col, r.text)

    def _assertion_where(self, a: int) -> Where:
        d = self.ir.debug
        if d is None or a >= len(d.assertions):
            return Where(f"assertion {a}")
        r = d.assertions[a]
        return Where(r.name, d.files[r.span.file], r.span.line, r.span.col,
                     r.span.end_line, r.span.end_col, r.text)

    def fact_text(self, pred: int, fact: tuple) -> str:
        return format_fact(self.names[pred], fact)


# ------------------------------------------------------------------ outputs to the host

@dataclass(frozen=True, slots=True)
class Output:
    """NEW_ACTION (`kind` "action"), or a fact/action for another robot ("send")."""
    kind: str
    pred: int
    args: tuple
    to: str | None = None


@dataclass(slots=True)
class _Armed:
    frame: list
    deadline: int
    generation: int


@dataclass(slots=True)
class AssertionCounts:
    met: int = 0
    violated: int = 0
    armed: int = 0


Observer = Callable[..., None]


# ------------------------------------------------------------------ the VM

class VM:
    def __init__(self, program: LoadedProgram, robot: str, seed: int, *,
                 capacity: int = DEFAULT_CAPACITY, work_budget: int = DEFAULT_WORK_BUDGET,
                 observe: Observer | None = None) -> None:
        self.program = program
        self.robot = robot
        self.prng = Prng(seed)
        self.capacity = capacity
        self.work_budget = work_budget
        self.observe = observe
        self.store = FactStore(program.persistent, program.access)
        self.matching = Matching(program, self.store, work_budget, self._goal_deriving,
                                 self._arith_fault, self._budget_fault)
        self.now = 0
        self.firings = 0
        self.outbox: list[Output] = []
        self.fault: VMFault | None = None
        self.open_goals: dict[int, tuple] = {}                   # goal id -> its fact
        self._goals_by_pred: dict[int, dict[tuple, list[int]]] = {}
        self.assertion_counts = [AssertionCounts() for _ in program.assertions]
        self._armed: list[dict[tuple, _Armed]] = [{} for _ in program.assertions]
        self._timers: list[tuple[int, int, int, tuple, int]] = []
        self._timer_seq = 0

    # ---------------------------------------------------------------- start

    def start(self, now: int = 0) -> None:
        """VM.startVM: open this robot's goals, insert its initial facts."""
        self.now = now
        for gid, pred, owner, args in self.program.goals:
            if owner is None or owner == self.robot:
                fact = (self.robot, *args)
                self.open_goals[gid] = fact
                self._goals_by_pred.setdefault(pred, {}).setdefault(fact, []).append(gid)
        try:
            for pred, owner, args in self.program.facts:
                if owner is None or owner == self.robot:
                    self._insert(pred, (self.robot, *args), None)
        except VMFault as fault:
            self.fault = fault
            raise

    # ---------------------------------------------------------------- the thesis' loop

    def compute_predicate(self) -> int:
        """Fire rules until none is satisfied (quiescence); returns the firings.
        The work of an event (its inserts and these firings) ends here."""
        if self.fault:
            return 0
        fired = 0
        try:
            while True:
                choice = self.select_one_rule()
                if choice is None:
                    self.matching.work = 0
                    return fired
                rule, frame, matched = choice
                self.fire(rule, frame, matched)
                fired += 1
        except VMFault as fault:
            self.fault = fault
            raise

    run = compute_predicate

    def select_one_rule(self):
        """The rules with a goal-deriving match are the high class; if there are
        none, every satisfied rule is (low). A rule of the class, uniformly in
        rule-id order, then one of its (goal-deriving) matches, uniformly in
        canonical order (rmr/vm/matches.py keeps both lists)."""
        high, satisfied = self.matching.satisfied_rules()
        cls = high or satisfied
        if not cls:
            return None
        rule = self.program.rules[cls[self._choose(len(cls))]]
        matches = self.matching.of(rule, goal_deriving=bool(high))
        _, frame, matched = matches[self._choose(len(matches))]
        return rule, frame, matched

    def _choose(self, n: int) -> int:
        return self.prng.below(n) if n > 1 else 0

    def matches(self, rule: RulePlan) -> list[tuple[tuple, list, tuple]]:
        """A rule's current matches, (key, frame, matched facts) in canonical order."""
        return list(self.matching.of(rule, goal_deriving=False))

    # ---------------------------------------------------------------- goals

    def _goal_deriving(self, rule: RulePlan, frame: list) -> bool:
        """Firing this match would insert, here, a fact equal to an open goal
        among the rule's `goals`."""
        if not any(g in self.open_goals for g in rule.goals):
            return False
        return self._derives_open_goal(rule.head, frame, rule.goal_set)

    def _derives_open_goal(self, head: list, frame: list, goals: frozenset) -> bool:
        for item in head:
            if isinstance(item, CompPlan):
                if self._derives_open_goal(item.head, frame, goals):
                    return True
                continue
            args = tuple(self._dry(c, regs, frame) for c, regs in item.args)
            if args[0] is not WILD and args[0] != self.robot:
                continue
            if self.program.is_action[item.pred]:
                for fact_pred, sources in self.program.ensures.get(item.pred, ()):
                    if self._open_goal_like(fact_pred, _ensured(sources, args), goals):
                        return True
            elif self._open_goal_like(item.pred, args, goals):
                return True
        return False

    @staticmethod
    def _dry(closure, regs, frame):
        if any(frame[r] is None for r in regs):
            return WILD
        try:
            return closure(frame)
        except ArithmeticFault:
            return WILD

    def _open_goal_like(self, pred: int, args: tuple, goals: frozenset) -> bool:
        open_here = self._goals_by_pred.get(pred)
        if not open_here:
            return False
        if WILD not in args:
            return any(g in goals for g in open_here.get(args, ()))
        return any(all(a is WILD or a == v for a, v in zip(args, goal))
                   and any(g in goals for g in gids) for goal, gids in open_here.items())

    # ---------------------------------------------------------------- firing

    def fire(self, rule: RulePlan, frame: list, matched: tuple) -> None:
        self.firings += 1
        self.matching.charge(rule)                 # work += 1
        if self.observe:
            self.observe("fire", rule=rule.where.name, line=rule.where.line,
                         match=[self.program.fact_text(p, f) for p, f in matched])
        for (pred, fact), consume in zip(matched, rule.body.consumes):
            if consume:
                self._remove(pred, fact)
        if not rule.linear:
            self.matching.fired_once(rule, matched)
        derived: list = []
        self._derive(rule, rule.head, frame, derived)
        for kind, pred, args in derived:
            self._emit(kind, pred, args, rule.where)

    def _derive(self, where, head: list, frame: list, out: list) -> None:
        for item in head:
            if isinstance(item, Emit):
                try:
                    args = tuple([c(frame) for c, _ in item.args])
                except ArithmeticFault as e:
                    raise self._arith_fault(e, where) from None
                out.append((item.kind, item.pred, args))
                continue
            found: list = []
            self.matching.enumerate(where, item.body, frame.copy(), found)
            for _, inner, matched in found:
                uses = collections.Counter(
                    m for m, consume in zip(matched, item.body.consumes) if consume)
                if any(self.store.count(p, f) < n for (p, f), n in uses.items()):
                    continue        # an earlier match of this comprehension consumed a copy it needs
                for (p, f), consume in zip(matched, item.body.consumes):
                    if consume:
                        self._remove(p, f)
                self._derive(where, item.head, inner, out)

    def _emit(self, kind: str, pred: int, args: tuple, where: Where | None) -> None:
        owner = args[0]
        if kind == "ACTION" or self.program.is_action[pred]:
            if owner == self.robot:
                self.outbox.append(Output("action", pred, args))
                if self.observe:
                    self.observe("action", action=self.program.fact_text(pred, args))
            else:
                self._send(pred, args, owner)
        elif owner == self.robot:
            self._insert(pred, args, where)
        else:
            self._send(pred, args, owner)

    def _send(self, pred: int, args: tuple, to) -> None:
        self.outbox.append(Output("send", pred, args, to))

    # ---------------------------------------------------------------- the store

    def _insert(self, pred: int, fact: tuple, where: Where | None) -> None:
        if self.store.size >= self.capacity and not (
                self.program.persistent[pred] and self.store.count(pred, fact)):
            raise VMFault("E202", f"fact store full: inserting "
                          f"{self.program.fact_text(pred, fact)} would exceed the capacity "
                          f"of {self.capacity} facts", self.robot,
                          where or Where("a fact from the host"), self.now)
        copies = self.store.add(pred, fact)
        if not copies:
            return                           # a persistent fact already known
        if self.observe:
            self.observe("insert", fact=self.program.fact_text(pred, fact))
        goals = self._goals_by_pred.get(pred)
        if goals and fact in goals:
            closed = goals.pop(fact)
            for gid in closed:
                del self.open_goals[gid]
            if self.observe:
                self.observe("goal_reached", fact=self.program.fact_text(pred, fact))
            for gid in closed:
                self.matching.goal_closed(gid)
        self.matching.inserted(pred, fact, copies == 1)
        if pred in self.program.by_finish:
            self._finish_assertions(pred, fact)
        if pred in self.program.by_start:
            self._start_assertions(pred, fact)

    def _remove(self, pred: int, fact: tuple) -> None:
        assert not self.program.persistent[pred], "persistent facts are never removed"
        stamp = self.store.relations[pred].stamps[fact]
        left = self.store.remove(pred, fact)
        if self.observe:
            self.observe("remove", fact=self.program.fact_text(pred, fact))
        self.matching.removed(pred, stamp, left == 0)

    # ---------------------------------------------------------------- host API

    def insert_fact(self, pred: int | str, args: Iterable) -> None:
        """VM.insert_fact (thesis Fig. 3.5): sensing, action completion, messages."""
        pred = self._pred(pred)
        try:
            self._insert(pred, tuple(args), None)
        except VMFault as fault:
            self.fault = fault
            raise

    def retract_fact(self, pred: int | str, args: Iterable) -> bool:
        """Sensing: one copy of a temporary fact is no longer true."""
        pred = self._pred(pred)
        if self.program.persistent[pred]:
            raise VMFault("E205", f"the host tried to retract the persistent fact "
                          f"{self.program.fact_text(pred, tuple(args))}", self.robot,
                          None, self.now)
        fact = tuple(args)
        if not self.store.count(pred, fact):
            return False
        try:
            self._remove(pred, fact)
        except VMFault as fault:
            self.fault = fault
            raise
        return True

    def complete_action(self, pred: int, args: tuple) -> None:
        """An action finished: insert what its declaration `ensures`."""
        for fact_pred, sources in self.program.ensures.get(pred, ()):
            self.insert_fact(fact_pred, _ensured(sources, args))

    def take_outputs(self) -> list[Output]:
        out, self.outbox = self.outbox, []
        return out

    def _pred(self, pred: int | str) -> int:
        if isinstance(pred, str):
            found = self.program.pred_by_name.get(pred)
            if found is None:
                raise KeyError(f"the program has no predicate {pred}")
            return found
        return pred

    def facts(self, generated: bool = False) -> list[str]:
        """Every stored fact in RMR syntax, one entry per copy, predicates in id
        order; facts of predicates the compiler generated (relays) only on request."""
        out = []
        for pred, fact, n in self.store.items():
            if self.program.generated[pred] and not generated:
                continue
            text = ("!" if self.program.persistent[pred] else "") + self.program.fact_text(pred, fact)
            out.extend([text] * n)
        return out

    def has_fact(self, name: str, *args) -> bool:
        pred = self.program.pred_by_name.get(name)
        return pred is not None and self.store.count(pred, (self.robot, *args)) > 0

    # ---------------------------------------------------------------- time assertions

    def _start_assertions(self, pred: int, fact: tuple) -> None:
        for a in self.program.by_start[pred]:
            frame = [None] * a.nregs
            if not _unify(self.program.ir, a.start, fact, frame):
                continue
            if a.deadline_reg is None:
                deadline = self.now + a.deadline_ms
            else:
                deadline = self.now + max(0, round(frame[a.deadline_reg] * 1000))
            key = tuple(frame)
            counts = self.assertion_counts[a.id]
            previous = self._armed[a.id].get(key)
            generation = (previous.generation + 1) if previous else 0
            if not previous:
                counts.armed += 1
            self._armed[a.id][key] = _Armed(frame, deadline, generation)
            self._timer_seq += 1
            heapq.heappush(self._timers, (deadline, self._timer_seq, a.id, key, generation))
            if self.observe:
                self.observe("timer", assertion=a.where.name, line=a.where.line,
                             start=self.program.fact_text(pred, fact), deadline=deadline / 1000)

    def _finish_assertions(self, pred: int, fact: tuple) -> None:
        for a in self.program.by_finish[pred]:
            armed = self._armed[a.id]
            for key, inst in list(armed.items()):
                if inst.deadline < self.now:
                    continue             # overdue: its violation is about to fire
                if _unify(self.program.ir, a.finish, fact, inst.frame.copy()):
                    del armed[key]
                    counts = self.assertion_counts[a.id]
                    counts.met += 1
                    counts.armed -= 1
                    if self.observe:
                        self.observe("assert_met", assertion=a.where.name, line=a.where.line,
                                     finish=self.program.fact_text(pred, fact))

    @property
    def arming_seq(self) -> int:
        """Grows each time an assertion arms (or re-arms); a host compares it
        with the last value it saw to learn cheaply that `armed()` changed."""
        return self._timer_seq

    def armed(self) -> list[tuple[int, tuple, int, int]]:
        """The armed time assertions: (assertion id, start-fact match,
        generation, deadline ms). The generation tells a re-arming apart."""
        return [(aid, key, inst.generation, inst.deadline)
                for aid, armed in enumerate(self._armed) for key, inst in armed.items()]

    def next_deadline(self) -> int | None:
        while self._timers:
            deadline, _, aid, key, gen = self._timers[0]
            inst = self._armed[aid].get(key)
            if inst is not None and inst.generation == gen:
                return deadline
            heapq.heappop(self._timers)
        return None

    def fire_timers(self, now: int) -> None:
        """Derive the violation of every assertion whose deadline is <= now."""
        self.now = now
        try:
            while (deadline := self.next_deadline()) is not None and deadline <= now:
                _, _, aid, key, _ = heapq.heappop(self._timers)
                inst = self._armed[aid].pop(key)
                a = self.program.assertions[aid]
                counts = self.assertion_counts[aid]
                counts.violated += 1
                counts.armed -= 1
                if self.observe:
                    self.observe("assert_violated", assertion=a.where.name, line=a.where.line,
                                 deadline=deadline / 1000)
                derived: list = []
                self._derive(a.where, a.violation, inst.frame, derived)
                for kind, pred, args in derived:
                    self._emit(kind, pred, args, a.where)
        except VMFault as fault:
            self.fault = fault
            raise

    # ---------------------------------------------------------------- faults

    def _arith_fault(self, e: ArithmeticFault, where) -> VMFault:
        w = where.where if isinstance(where, RulePlan) else where
        return VMFault("E200", str(e), self.robot, w, self.now)

    def _budget_fault(self, where) -> VMFault:
        w = where.where if isinstance(where, RulePlan) else where
        return VMFault("E203", f"work budget of {self.work_budget} steps per event exceeded "
                       "(the rules keep firing or matching without reaching quiescence)",
                       self.robot, w, self.now)


def _unify(program: ir.Program, match: ir.Match, fact: tuple, frame: list) -> bool:
    """Match one fact against an assertion's start or finish, extending frame."""
    for pat, value in zip(match.args, fact):
        if isinstance(pat, ir.Bind):
            if frame[pat.reg] is None:
                frame[pat.reg] = value
            elif frame[pat.reg] != value:
                return False
        elif isinstance(pat, ir.Eq):
            if frame[pat.reg] != value:
                return False
        elif isinstance(pat, ir.Lit):
            if constant_value(program, pat.const) != value:
                return False
    return True


def _ensured(sources: tuple[tuple[bool, object], ...], args: tuple) -> tuple:
    """The arguments of an ensured fact from the action's arguments."""
    return tuple(args[v] if is_param else v for is_param, v in sources)
