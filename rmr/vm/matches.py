"""Incremental matching: every rule's current matches, kept up to date at the
moment a fact enters or leaves the store (docs/runtime.md, "Matching").

The VM's select_one_rule only reads what this module maintains:

    satisfied_rules()
                  (ids of the rules with >= 1 goal-deriving match,
                   ids of the rules with >= 1 match), each in rule-id order
                  with i-th access in O(log n) (`Ordered`)
    of(rule, goal_deriving)
                  that rule's matches (all, or the goal-deriving ones) in
                  canonical order, with i-th access in O(log n)

Canonical order of a rule's matches: lexicographic order of their stamp
tuples (one stamp per body pattern; a distinct fact's stamp is given when its
first copy arrives and never reused) — the order a nested-loop scan over
stamp-ordered tables enumerates them in.

Invariants, after every insert, remove, firing and goal closing:
* a rule's entries are exactly the matches a full enumeration of its body over
  the current store finds, minus the `:-` matches that already fired;
* a rule's goal entries are exactly its entries whose firing derives an open goal
  listed in the rule's `goals`;
* `by_stamp[s]` holds exactly the keys of the rule's entries that use the fact
  stamped s; `rules` / `goal_rules` hold exactly the rules whose entries /
  goal entries are non-empty.

Updates (the same in the C VM, rmr/vm/c):
* first copy of f arrives: for each rule reading pred(f), in rule-id order, for
  each body pattern k of pred(f), left to right, the body is enumerated as the
  plan says with pattern k restricted to f and earlier patterns of pred(f)
  excluding f — so each new match is found once, at the first pattern using f;
* another copy arrives or a copy other than the last leaves: only rules with
  >= 2 consumed patterns of pred(f) can change (copies bound how often one
  fact is consumed); they are rebuilt by a full enumeration;
* the last copy leaves: the matches using it are dropped (reverse index);
* a `:-` match fires: it is recorded and dropped;
* a goal closes: the goal entries of the rules listing it are re-checked
  (goals only close, so a flag only ever goes from true to false).

Work (the E203 budget): candidates examined at every pattern lookup (after
the restriction above) in joins, rebuilds and comprehensions, plus 1 per
firing (`charge`). The VM resets `work` at quiescence.
"""

from __future__ import annotations

from bisect import bisect_left, insort
from typing import Callable

from sortedcontainers import SortedList

from rmr.vm.plan import MATCH, TEST, BodyPlan
from rmr.vm.values import ArithmeticFault


class Ordered:
    """A sorted sequence with insert, delete and i-th access in O(log n): a
    plain list while small (bisect and memmove in C), a SortedList once it
    has more than LARGE items. (Measured on pending jobs: the plain list is
    faster up to about 64,000 matches, its memmove linear beyond.)"""
    __slots__ = ("items",)
    LARGE = 32_768

    def __init__(self) -> None:
        self.items: list | SortedList = []

    def add(self, x) -> None:
        items = self.items
        if type(items) is list:
            insort(items, x)
            if len(items) > self.LARGE:
                self.items = SortedList(items)
        else:
            items.add(x)

    def remove(self, x) -> None:
        """`x` must be present."""
        items = self.items
        if type(items) is list:
            del items[bisect_left(items, x)]
        else:
            items.remove(x)

    def __contains__(self, x) -> bool:
        items = self.items
        if type(items) is list:
            i = bisect_left(items, x)
            return i < len(items) and items[i] == x
        return x in items

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, i: int):
        return self.items[i]

    def __iter__(self):
        return iter(self.items)


class RuleMatches:
    """One rule's maintained matches (made when its first match appears).
    A match is the entry (key, frame, matched facts), the key its stamp tuple
    — or, for a one-pattern body, its one stamp (same order, cheaper to
    compare); entries are ordered by key, which is unique within a rule."""
    __slots__ = ("entries", "order", "goal", "by_stamp")
    # (ordered by key alone: comparing keys is cheaper than comparing entries)

    def __init__(self, goals: bool) -> None:
        self.entries: dict = {}                 # key -> entry
        self.order = Ordered()                  # the entries' keys, canonical order
        # the goal-deriving entries' keys, canonical order (a rule with no goals has none)
        self.goal = Ordered() if goals else ()
        # stamp -> keys of the entries using that fact; None for a one-pattern
        # body, whose only key using the fact stamped s is s
        self.by_stamp: dict[int, set] | None = None


class Matches:
    """A rule's matches (or goal-deriving ones) in canonical order: `len`, and
    the i-th entry (key, frame, matched facts) in O(log n)."""
    __slots__ = ("entries", "keys")

    def __init__(self, entries: dict, keys) -> None:
        self.entries = entries
        self.keys = keys

    def __len__(self) -> int:
        return len(self.keys)

    def __getitem__(self, i: int) -> tuple:
        return self.entries[self.keys[i]]

    def __iter__(self):
        return (self.entries[k] for k in self.keys)


class Matching:
    def __init__(self, program, store, budget: int,
                 derives_goal: Callable[[object, list], bool],
                 arith_fault: Callable, budget_fault: Callable) -> None:
        self.program = program
        self.relations = store.relations
        self.budget = budget
        self.work = 0
        self.derives_goal = derives_goal        # (rule, frame) -> goal-deriving?
        self.arith_fault = arith_fault          # (ArithmeticFault, where) -> VMFault
        self.budget_fault = budget_fault        # (where) -> VMFault
        self.sets: list[RuleMatches | None] = [None] * len(program.rules)
        self.fired: dict[int, set] = {}         # rule id -> its `:-` matches that fired
        self.rules = Ordered()                  # ids of the rules with a match
        self.goal_rules = Ordered()             # ids of the rules with a goal-deriving match

    # ---------------------------------------------------------------- selection's view

    def satisfied_rules(self) -> tuple[list | SortedList, list | SortedList]:
        """(the rules with a goal-deriving match, the rules with a match), ids."""
        return self.goal_rules.items, self.rules.items

    def of(self, rule, goal_deriving: bool) -> Matches | list:
        """The rule's matches, or its goal-deriving ones, in canonical order:
        entries (key, frame, matched facts)."""
        ms = self.sets[rule.id]
        if ms is None:
            return []
        ordered = ms.goal if goal_deriving else ms.order
        return Matches(ms.entries, ordered.items) if ordered else []

    # ---------------------------------------------------------------- store events

    def inserted(self, pred: int, fact: tuple, first_copy: bool) -> None:
        """A copy of `fact` was added to the store (`fact`: the stored object)."""
        if first_copy:
            for rule, patterns in self.program.readers[pred]:
                for k in patterns:
                    found: list = []
                    self.enumerate(rule, rule.body, [None] * rule.nregs, found, (k, pred, fact))
                    for entry in found:
                        self._add(rule, entry)
        else:
            for rule in self.program.copy_counting[pred]:
                self.rebuild(rule)

    def removed(self, pred: int, stamp: int, last_copy: bool) -> None:
        """A copy of the fact stamped `stamp` left the store."""
        if last_copy:
            for rule, _ in self.program.readers[pred]:
                ms = self.sets[rule.id]
                if ms is None or not ms.entries:
                    continue
                if ms.by_stamp is None:
                    if stamp in ms.entries:
                        self._drop(rule.id, ms, stamp)
                    continue
                keys = ms.by_stamp.pop(stamp, None)
                if keys:
                    for key in keys:
                        self._drop(rule.id, ms, key)
        else:
            for rule in self.program.copy_counting[pred]:
                self.rebuild(rule)

    def fired_once(self, rule, matched: tuple) -> None:
        """A `:-` match fired: it never fires again."""
        self.fired.setdefault(rule.id, set()).add(matched)
        key = tuple(self.relations[p].stamps[f] for p, f in matched)
        if len(key) == 1:
            key = key[0]
        ms = self.sets[rule.id]
        if ms is not None and key in ms.entries:
            self._drop(rule.id, ms, key)

    def goal_closed(self, gid: int) -> None:
        for rule in self.program.rules_by_goal.get(gid, ()):
            ms = self.sets[rule.id]
            if ms is None or not ms.goal:
                continue
            for key in [k for k in ms.goal if not self.derives_goal(rule, ms.entries[k][1])]:
                ms.goal.remove(key)
            if not ms.goal:
                self.goal_rules.remove(rule.id)

    def rebuild(self, rule) -> None:
        ms = self.sets[rule.id]
        if ms is not None:
            if ms.entries:
                self.rules.remove(rule.id)
            if ms.goal:
                self.goal_rules.remove(rule.id)
            self.sets[rule.id] = None
        found: list = []
        self.enumerate(rule, rule.body, [None] * rule.nregs, found)
        for entry in found:
            self._add(rule, entry)

    def _add(self, rule, entry: tuple) -> None:
        key, frame, matched = entry
        if not rule.linear and matched in self.fired.get(rule.id, ()):
            return
        ms = self.sets[rule.id]
        if ms is None:
            ms = self.sets[rule.id] = RuleMatches(bool(rule.goals))
            if type(key) is tuple:
                ms.by_stamp = {}
        if not ms.entries:
            self.rules.add(rule.id)
        ms.entries[key] = entry
        ms.order.add(key)
        by_stamp = ms.by_stamp
        if by_stamp is not None:
            for s in key:
                keys = by_stamp.get(s)
                if keys is None:
                    by_stamp[s] = {key}
                else:
                    keys.add(key)
        if rule.goals and self.derives_goal(rule, frame):
            if not ms.goal:
                self.goal_rules.add(rule.id)
            ms.goal.add(key)

    def _drop(self, rid: int, ms: RuleMatches, key) -> None:
        del ms.entries[key]
        ms.order.remove(key)
        if ms.by_stamp is not None:
            for s in key:
                keys = ms.by_stamp.get(s)
                if keys is not None:
                    keys.discard(key)
                    if not keys:
                        del ms.by_stamp[s]
        if ms.goal and key in ms.goal:
            ms.goal.remove(key)
            if not ms.goal:
                self.goal_rules.remove(rid)
        if not ms.entries:
            self.rules.remove(rid)

    # ---------------------------------------------------------------- work

    def charge(self, where) -> None:
        """One firing."""
        self.work += 1
        if self.work > self.budget:
            raise self.budget_fault(where)

    # ---------------------------------------------------------------- the plan, run

    def enumerate(self, where, plan: BodyPlan, frame: list, out: list,
                  only: tuple | None = None) -> None:
        """Append every match of `plan` to `out` as (key, frame, matched facts)
        in canonical order (key: the stamp tuple, or the one stamp).
        `only` = (k, pred, f): pattern k takes only
        f, earlier patterns of pred never f (the join of a newly arrived f)."""
        steps = plan.steps
        pattern_of = plan.pattern_of
        relations = self.relations
        n = len(steps)
        matched: list = []
        used: dict = {}
        budget = self.budget
        if only is not None:
            only_k, only_pred, only_fact = only
        else:
            only_k = only_pred = only_fact = None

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
                    raise self.arith_fault(e, where) from None
                i += 1
            if i == n:
                if len(matched) == 1:
                    p, f = matched[0]
                    key = relations[p].stamps[f]
                else:
                    key = tuple([relations[p].stamps[f] for p, f in matched])
                out.append((key, frame.copy(), tuple(matched)))
                return
            _, pred, positions, key_parts, binds, checks, counted = steps[i]
            rel = relations[pred]
            if positions:
                candidates = rel.indexes[positions].get(
                    tuple([frame[x] if is_reg else x for is_reg, x in key_parts]), ())
            else:
                candidates = rel.facts
            if pred == only_pred:
                k = pattern_of[i]
                if k == only_k:
                    candidates = (only_fact,) if only_fact in candidates else ()
                elif k < only_k and only_fact in candidates:
                    candidates = [c for c in candidates if c != only_fact]
            if not candidates:
                return
            self.work += len(candidates)
            if self.work > budget:
                raise self.budget_fault(where)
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
                if counted:
                    taken = used.get(ident, 0)
                    if taken >= rel.facts[fact]:
                        continue
                    used[ident] = taken + 1
                matched.append(ident)
                walk(i + 1)
                matched.pop()
                if counted:
                    used[ident] = taken
            for _, reg in binds:
                frame[reg] = None

        walk(0)
