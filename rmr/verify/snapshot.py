"""Copying a reference VM (rmr.vm.machine.VM) by a structural snapshot of
its mutable state, instead of a pickle round trip.

A robot's step in the explorer copies the robot's VM and changes the copy.
`snapshot(vm)` builds that copy container by container: the fact store
(per relation its fact and stamp tables and its indexes), the matching
state (per rule its entries, canonical orders and reverse index; the fired
`:-` matches; the satisfied-rule orders), open goals, assertion counters,
armed instances, timers, outbox and PRNG. Everything else is shared with
the original: the LoadedProgram, and the immutable values inside the
containers (facts and keys are tuples; a match entry's frame is a list no
one writes after the matcher made it, since firing reads it and
comprehensions copy it).

Invariant: after `c = snapshot(vm)`, no call on `c` changes `vm` and no call
on `vm` changes `c`, and `c` behaves exactly as `pickle.loads(pickle.dumps(vm))`
(the same facts, stamps, matches in the same canonical order, draws, goals,
assertion state). tests/verify/test_snapshot.py holds it to the pickle copy,
step for step, and the checker's verdicts and state counts to the pickle
copier's.

It knows the VM's attribute names. `supported(vm)` is true only when every
object it copies has exactly the attributes listed here; otherwise (a VM
that gained a field, the C VM) the caller copies by pickle.
"""

from __future__ import annotations

from rmr.vm.machine import VM, AssertionCounts, _Armed
from rmr.vm.matches import Matching, Ordered, RuleMatches
from rmr.vm.store import FactStore, Relation
from rmr.vm.values import Prng

_VM_FIELDS = frozenset((
    "program", "robot", "prng", "capacity", "work_budget", "observe", "store", "matching",
    "now", "firings", "outbox", "fault", "open_goals", "_goals_by_pred",
    "assertion_counts", "_armed", "_timers", "_timer_seq"))
_MATCHING_FIELDS = frozenset((
    "program", "relations", "budget", "work", "derives_goal", "arith_fault", "budget_fault",
    "sets", "fired", "rules", "goal_rules"))
_STORE_FIELDS = frozenset(("relations", "size", "stamp"))

_new = object.__new__


def supported(vm) -> bool:
    """`snapshot` copies this VM faithfully: it is the reference VM, without
    an observer, and every object it copies has exactly the known fields."""
    return (type(vm) is VM and vm.observe is None
            and vm.__dict__.keys() == _VM_FIELDS
            and type(vm.matching) is Matching and vm.matching.__dict__.keys() == _MATCHING_FIELDS
            and type(vm.store) is FactStore and vm.store.__dict__.keys() == _STORE_FIELDS
            and Relation.__slots__ == ("persistent", "facts", "stamps", "indexes")
            and RuleMatches.__slots__ == ("entries", "order", "goal", "by_stamp")
            and Ordered.__slots__ == ("items",)
            and type(vm.prng) is Prng
            and vm.matching.relations is vm.store.relations)


def _ordered(o: Ordered) -> Ordered:
    c = _new(Ordered)
    c.items = o.items.copy()          # a list, or a SortedList (its copy is a SortedList)
    return c


def _relation(r: Relation) -> Relation:
    c = _new(Relation)
    c.persistent = r.persistent
    if r.facts:
        c.facts = r.facts.copy()
        c.stamps = r.stamps.copy()
        c.indexes = {pos: {k: b.copy() for k, b in index.items()}
                     for pos, index in r.indexes.items()}
    else:                             # empty: so are its stamps and indexes
        c.facts, c.stamps = {}, {}
        c.indexes = {pos: {} for pos in r.indexes}
    return c


def _rule_matches(ms: RuleMatches | None) -> RuleMatches | None:
    if ms is None:
        return None
    c = _new(RuleMatches)
    c.entries = ms.entries.copy()
    c.order = _ordered(ms.order)
    c.goal = _ordered(ms.goal) if isinstance(ms.goal, Ordered) else ms.goal
    c.by_stamp = None if ms.by_stamp is None else {s: ks.copy() for s, ks in ms.by_stamp.items()}
    return c


def snapshot(vm: VM) -> VM:
    """An independent copy of `vm` (see the module docstring; `supported(vm)`
    must hold)."""
    c = _new(VM)
    d = c.__dict__
    d.update(vm.__dict__)
    store = _new(FactStore)
    store.relations = [_relation(r) for r in vm.store.relations]
    store.size, store.stamp = vm.store.size, vm.store.stamp
    c.store = store
    m = vm.matching
    cm = _new(Matching)
    cm.__dict__.update(m.__dict__)
    cm.relations = store.relations
    cm.derives_goal = c._goal_deriving       # bound to the copy: reads its open goals
    cm.arith_fault = c._arith_fault
    cm.budget_fault = c._budget_fault
    cm.sets = [_rule_matches(ms) for ms in m.sets]
    cm.fired = {rid: s.copy() for rid, s in m.fired.items()}
    cm.rules = _ordered(m.rules)
    cm.goal_rules = _ordered(m.goal_rules)
    c.matching = cm
    prng = _new(Prng)
    prng.state = vm.prng.state
    c.prng = prng
    c.outbox = vm.outbox.copy()
    c.open_goals = vm.open_goals.copy()
    c._goals_by_pred = {p: {f: g.copy() for f, g in by.items()}
                        for p, by in vm._goals_by_pred.items()}
    c.assertion_counts = [AssertionCounts(a.met, a.violated, a.armed)
                          for a in vm.assertion_counts]
    c._armed = [{k: _Armed(list(a.frame), a.deadline, a.generation) for k, a in armed.items()}
                for armed in vm._armed]
    c._timers = vm._timers.copy()
    return c
