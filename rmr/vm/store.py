"""The fact database of one robot.

Per predicate: temporary facts are a multiset (fact -> copies), persistent
facts a set (copies is always 1). Facts are argument tuples.

Indexes are chosen at load time from the rules' access patterns: for every
body pattern, the argument positions that are bound when the matcher reaches
it (constants, or variables bound by earlier items). An index maps the values
at those positions to the facts that have them.

Every distinct fact gets a stamp from one store-wide counter when its first
copy arrives; stamps are never reused (a fact whose last copy goes and comes
back gets a new one).

Invariant: a predicate's table and every index bucket list their facts in
stamp order. So matching through an index enumerates exactly what a scan in
table order, filtered, would (the simple reference interpreter in
tests/vm/oracle.py relies on that), and the nested-loop order of a body's
matches is the lexicographic order of their stamp tuples — the canonical
order of rmr/vm/matches.py.
"""

from __future__ import annotations

from typing import Iterable


class Relation:
    __slots__ = ("persistent", "facts", "stamps", "indexes")

    def __init__(self, persistent: bool, access: Iterable[tuple[int, ...]]) -> None:
        self.persistent = persistent
        self.facts: dict[tuple, int] = {}
        self.stamps: dict[tuple, int] = {}
        # positions -> key -> ordered set of facts (dict with None values)
        self.indexes: dict[tuple[int, ...], dict[tuple, dict[tuple, None]]] = {
            positions: {} for positions in access if positions}

    def count(self, fact: tuple) -> int:
        return self.facts.get(fact, 0)

    def add(self, fact: tuple, stamp: int) -> int:
        """Add one copy; returns the copies now held, 0 when a persistent fact
        was already there. `stamp` is used when this is the fact's first copy."""
        n = self.facts.get(fact, 0)
        if n and self.persistent:
            return 0
        self.facts[fact] = n + 1
        if not n:
            self.stamps[fact] = stamp
            for positions, index in self.indexes.items():
                key = tuple([fact[i] for i in positions])
                bucket = index.get(key)
                if bucket is None:
                    index[key] = {fact: None}
                else:
                    bucket[fact] = None
        return n + 1

    def remove(self, fact: tuple) -> int:
        """Remove one copy of a temporary fact; returns the copies left, -1
        when there was none."""
        n = self.facts.get(fact, 0)
        if not n:
            return -1
        if n > 1:
            self.facts[fact] = n - 1
        else:
            del self.facts[fact]
            del self.stamps[fact]
            for positions, index in self.indexes.items():
                key = tuple([fact[i] for i in positions])
                bucket = index[key]
                del bucket[fact]
                if not bucket:
                    del index[key]
        return n - 1

    def lookup(self, positions: tuple[int, ...], key: tuple):
        """The facts whose values at `positions` are `key`, in stamp order."""
        if not positions:
            return self.facts
        return self.indexes[positions].get(key, ())

    def __len__(self) -> int:
        return sum(self.facts.values())


class FactStore:
    def __init__(self, persistent: list[bool], access: list[set[tuple[int, ...]]]) -> None:
        self.relations = [Relation(p, sorted(a)) for p, a in zip(persistent, access)]
        self.size = 0                      # copies of facts held, all predicates
        self.stamp = 0                     # the newest stamp given

    def add(self, pred: int, fact: tuple) -> int:
        """Add one copy; the copies now held (0: a persistent fact already there)."""
        copies = self.relations[pred].add(fact, self.stamp + 1)
        if copies:
            self.size += 1
            if copies == 1:
                self.stamp += 1
        return copies

    def remove(self, pred: int, fact: tuple) -> int:
        """Remove one copy; the copies left (-1: there was none)."""
        left = self.relations[pred].remove(fact)
        if left >= 0:
            self.size -= 1
        return left

    def count(self, pred: int, fact: tuple) -> int:
        return self.relations[pred].count(fact)

    def items(self):
        """(pred, fact, copies) for every stored fact, predicates in id order."""
        for pred, rel in enumerate(self.relations):
            for fact, n in rel.facts.items():
                yield pred, fact, n
