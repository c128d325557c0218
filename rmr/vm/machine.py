"""One robot's virtual machine.

The main loop is the thesis' (Fig. 3.6):

    compute_predicate():  while (rule, match) := select_one_rule(): fire it
    select_one_rule():    collect the satisfied rules; those whose firing
                          would derive a fact matching an open goal of this
                          robot are high priority; pick uniformly at random
                          among the highest non-empty class, then uniformly
                          among that rule's (goal-deriving) matches.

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

import bisect
import heapq
import itertools
from dataclasses import dataclass, field
from typing import Callable, Iterable

from rmr.codegen import ir
from rmr.codegen.format import ENSURE_CONST
from rmr.vm.code import constant_value
from rmr.vm.errors import LoadError, VMFault, Where
from rmr.vm.plan import MATCH, STORE, TEST, BodyPlan, CompPlan, Emit, Plans, plan_body, plan_head
from rmr.vm.store import FactStore
from rmr.vm.values import ArithmeticFault, Prng, format_fact

DEFAULT_CAPACITY = 100_000
DEFAULT_WORK_BUDGET = 5_000_000
WILD = object()                         # an argument not known before the firing


def _stamps(entry) -> tuple:
    return entry[0]


# ------------------------------------------------------------------ the loaded program

@dataclass(slots=True)
class RulePlan:
    id: int
    linear: bool
    body: BodyPlan
    head: list
    goals: tuple[int, ...]
    reads: tuple[int, ...]              # predicates of the body's own matches
    nregs: int
    where: Where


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
                                       rule.nregs, self._where(rule.id)))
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
        self.now = 0
        self.firings = 0
        self.outbox: list[Output] = []
        self.fault: VMFault | None = None
        self._work = 0
        self._fired: list[set] = [set() for _ in program.rules]      # `:-` matches fired
        self._cache: list[tuple | None] = [None] * len(program.rules)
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
        for pred, owner, args in self.program.facts:
            if owner is None or owner == self.robot:
                self._insert(pred, (self.robot, *args), None)

    # ---------------------------------------------------------------- the thesis' loop

    def compute_predicate(self) -> int:
        """Fire rules until none is satisfied (quiescence); returns the firings."""
        if self.fault:
            return 0
        self._work = 0
        fired = 0
        try:
            while True:
                choice = self.select_one_rule()
                if choice is None:
                    return fired
                rule, frame, matched = choice
                self.fire(rule, frame, matched)
                fired += 1
        except VMFault as fault:
            self.fault = fault
            raise

    run = compute_predicate

    def select_one_rule(self):
        high, low = [], []
        for rule in self.program.rules:
            matches = self.matches(rule)
            if not matches:
                continue
            goal_matches = self._goal_matches(rule, matches) if rule.goals else None
            if goal_matches:
                high.append((rule, goal_matches))
            else:
                low.append((rule, matches))
        cls = high or low
        if not cls:
            return None
        rule, matches = cls[self._choose(len(cls))]
        _, frame, matched = matches[self._choose(len(matches))]
        return rule, frame, matched

    def _choose(self, n: int) -> int:
        return self.prng.below(n) if n > 1 else 0

    # ---------------------------------------------------------------- matching

    def matches(self, rule: RulePlan) -> list:
        """All current matches of a rule body, as (stamps, frame, matched facts)
        in nested-loop (= stamp-tuple) order; `:-` matches already fired are
        left out.

        Cached per rule. When the only changes to the relations the body reads
        are new distinct facts, only the matches that use a new fact are
        enumerated (semi-naive: for the first pattern k holding a new fact,
        patterns before k take old facts, pattern k new ones) and merged in
        by their stamps; any other change rebuilds the list."""
        relations = self.store.relations
        churn = tuple(relations[p].churn for p in rule.reads)
        newest = self.store.stamp
        cache = self._cache[rule.id]
        if cache is not None and cache[0] == churn:
            since, entries = cache[1], cache[2]
            if since == newest:
                return entries
            fresh = [self._newest(relations[p]) > since for p in rule.body.patterns]
            if any(fresh):
                found: list = []
                n = len(fresh)
                for k in range(n):
                    if fresh[k]:
                        modes = (1,) * k + (2,) + (0,) * (n - k - 1)
                        self._enumerate(rule, rule.body, [None] * rule.nregs, found, modes, since)
                if not rule.linear:
                    fired = self._fired[rule.id]
                    found = [m for m in found if m[2] not in fired]
                for entry in found:
                    bisect.insort(entries, entry, key=_stamps)
            self._cache[rule.id] = (churn, newest, entries)
            return entries
        found = []
        self._enumerate(rule, rule.body, [None] * rule.nregs, found)
        if not rule.linear:
            fired = self._fired[rule.id]
            found = [m for m in found if m[2] not in fired]
        self._cache[rule.id] = (churn, newest, found)
        return found

    @staticmethod
    def _newest(rel) -> int:
        if not rel.facts:
            return 0
        return rel.stamps[next(reversed(rel.facts))]

    def _forget_fired(self, rule: RulePlan, matched: tuple) -> None:
        """Drop a fired `:-` match from the rule's cache (keeps it incremental)."""
        cache = self._cache[rule.id]
        if cache is None:
            return
        entries = cache[2]
        relations = self.store.relations
        key = tuple(relations[p].stamps.get(f, -1) for p, f in matched)
        i = bisect.bisect_left(entries, key, key=_stamps)
        if i < len(entries) and entries[i][2] == matched:
            del entries[i]
        else:
            self._cache[rule.id] = None

    def _enumerate(self, where, plan: BodyPlan, frame: list, out: list,
                   modes: tuple | None = None, since: int = 0) -> None:
        """Append every match of `plan` to `out`. `modes`, one per pattern:
        0 any fact, 1 only facts stamped <= since, 2 only facts stamped after."""
        steps = plan.steps
        pattern_of = plan.pattern_of
        relations = self.store.relations
        n = len(steps)
        matched: list = []
        used: dict = {}
        budget = self.work_budget

        def walk(i: int) -> None:
            while i < n:
                step = steps[i]
                kind = step[0]
                if kind == MATCH:
                    break
                try:
                    if kind == TEST:
                        if not step[1](frame):
                            return
                    else:
                        frame[step[2]] = step[1](frame)
                except ArithmeticFault as e:
                    raise self._arith_fault(e, where) from None
                i += 1
            if i == n:
                stamps = tuple(relations[p].stamps[f] for p, f in matched)
                out.append((stamps, frame.copy(), tuple(matched)))
                return
            _, pred, positions, key_parts, binds, checks, consume = steps[i]
            rel = relations[pred]
            key = tuple(frame[x] if is_reg else x for is_reg, x in key_parts)
            candidates = rel.lookup(positions, key)
            if not candidates:
                return
            if modes is not None and modes[pattern_of[i]]:
                stamped = rel.stamps
                if modes[pattern_of[i]] == 1:
                    candidates = list(itertools.takewhile(
                        lambda f: stamped[f] <= since, candidates))
                else:
                    candidates = list(itertools.takewhile(
                        lambda f: stamped[f] > since, reversed(candidates)))
                    candidates.reverse()
                if not candidates:
                    return
            self._work += len(candidates)
            if self._work > budget:
                raise self._budget_fault(where)
            for fact in candidates:
                for pos, reg in binds:
                    frame[reg] = fact[pos]
                ok = True
                for pos, reg in checks:
                    if fact[pos] != frame[reg]:
                        ok = False
                        break
                if not ok:
                    continue
                ident = (pred, fact)
                if consume:
                    taken = used.get(ident, 0)
                    if taken >= rel.facts[fact]:
                        continue
                    used[ident] = taken + 1
                matched.append(ident)
                walk(i + 1)
                matched.pop()
                if consume:
                    used[ident] = taken
            for _, reg in binds:
                frame[reg] = None

        walk(0)

    # ---------------------------------------------------------------- goals

    def _goal_matches(self, rule: RulePlan, matches: list) -> list:
        if not any(g in self.open_goals for g in rule.goals):
            return []
        return [m for m in matches if self._derives_open_goal(rule.head, m[1])]

    def _derives_open_goal(self, head: list, frame: list) -> bool:
        for item in head:
            if isinstance(item, CompPlan):
                if self._derives_open_goal(item.head, frame):
                    return True
                continue
            args = tuple(self._dry(c, regs, frame) for c, regs in item.args)
            if args[0] is not WILD and args[0] != self.robot:
                continue
            if self.program.is_action[item.pred]:
                for fact_pred, sources in self.program.ensures.get(item.pred, ()):
                    if self._open_goal_like(fact_pred, _ensured(sources, args)):
                        return True
            elif self._open_goal_like(item.pred, args):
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

    def _open_goal_like(self, pred: int, args: tuple) -> bool:
        goals = self._goals_by_pred.get(pred)
        if not goals:
            return False
        if WILD not in args:
            return args in goals
        return any(all(a is WILD or a == g for a, g in zip(args, goal)) for goal in goals)

    # ---------------------------------------------------------------- firing

    def fire(self, rule: RulePlan, frame: list, matched: tuple) -> None:
        self.firings += 1
        self._work += 1
        if self._work > self.work_budget:
            raise self._budget_fault(rule)
        if self.observe:
            self.observe("fire", rule=rule.where.name, line=rule.where.line,
                         match=[self.program.fact_text(p, f) for p, f in matched])
        for (pred, fact), consume in zip(matched, rule.body.consumes):
            if consume:
                self._remove(pred, fact)
        if not rule.linear:
            self._fired[rule.id].add(matched)
            self._forget_fired(rule, matched)
        derived: list = []
        self._derive(rule, rule.head, frame, derived)
        for kind, pred, args in derived:
            self._emit(kind, pred, args, rule.where)

    def _derive(self, where, head: list, frame: list, out: list) -> None:
        for item in head:
            if isinstance(item, Emit):
                try:
                    args = tuple(c(frame) for c, _ in item.args)
                except ArithmeticFault as e:
                    raise self._arith_fault(e, where) from None
                out.append((item.kind, item.pred, args))
                continue
            found: list = []
            self._enumerate(where, item.body, frame.copy(), found)
            for _, inner, matched in found:
                if any(consume and self.store.count(p, f) == 0
                       for (p, f), consume in zip(matched, item.body.consumes)):
                    continue        # an earlier match of this comprehension consumed it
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
        if not self.store.add(pred, fact):
            return                           # a persistent fact already known
        if self.observe:
            self.observe("insert", fact=self.program.fact_text(pred, fact))
        goals = self._goals_by_pred.get(pred)
        if goals and fact in goals:
            for gid in goals.pop(fact):
                del self.open_goals[gid]
            if self.observe:
                self.observe("goal_reached", fact=self.program.fact_text(pred, fact))
        if pred in self.program.by_finish:
            self._finish_assertions(pred, fact)
        if pred in self.program.by_start:
            self._start_assertions(pred, fact)

    def _remove(self, pred: int, fact: tuple) -> None:
        assert not self.program.persistent[pred], "persistent facts are never removed"
        self.store.remove(pred, fact)
        if self.observe:
            self.observe("remove", fact=self.program.fact_text(pred, fact))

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
        if self.store.count(pred, fact):
            self._remove(pred, fact)
            return True
        return False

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
