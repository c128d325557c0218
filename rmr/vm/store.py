"""The fact database of one robot.

Per predicate: temporary facts are a multiset (fact -> copies), persistent
facts a set (copies is always 1). Facts are argument tuples.

Indexes are chosen at load time from the rules' access patterns: for every
body pattern, the argument positions that are bound when the matcher reaches
it (constants, or variables bound by earlier items). An index maps the values
at those positions to the facts that have them.

Invariant: every index bucket lists its facts in the same relative order as
the predicate's own table (insertion order; a fact whose last copy goes and
comes back moves to the end). So matching through an index enumerates
exactly what a scan in table order, filtered, would: the simple reference
interpreter in tests/vm/oracle.py relies on that.

Every distinct fact gets a stamp from one store-wide counter when its first
copy arrives, so table order is stamp order, and the nested-loop order of a
body's matches is the lexicographic order of their stamp tuples. The VM's
incremental match caches use this: facts newer than a stamp are a suffix of
every table and bucket. `churn` counts the other changes (a copy removed, or
a second copy added), after which a cache is rebuilt instead.
"""

from __future__ import annotations

from typing import Iterable


class Relation:
    __slots__ = ("persistent", "facts", "stamps", "indexes", "version", "churn")

    def __init__(self, persistent: bool, access: Iterable[tuple[int, ...]]) -> None:
        self.persistent = persistent
        self.facts: dict[tuple, int] = {}
        self.stamps: dict[tuple, int] = {}
        # positions -> key -> ordered set of facts (dict with None values)
        self.indexes: dict[tuple[int, ...], dict[tuple, dict[tuple, None]]] = {
            positions: {} for positions in access if positions}
        self.version = 0
        self.churn = 0

    def count(self, fact: tuple) -> int:
        return self.facts.get(fact, 0)

    def add(self, fact: tuple, stamp: int) -> bool:
        """Add one copy; False when a persistent fact was already there.
        `stamp` is used when this is the fact's first copy."""
        n = self.facts.get(fact, 0)
        if n and self.persistent:
            return False
        self.facts[fact] = n + 1
        if n:
            self.churn += 1
        else:
            self.stamps[fact] = stamp
            for positions, index in self.indexes.items():
                key = tuple(fact[i] for i in positions)
                bucket = index.get(key)
                if bucket is None:
                    index[key] = {fact: None}
                else:
                    bucket[fact] = None
        self.version += 1
        return True

    def remove(self, fact: tuple) -> bool:
        """Remove one copy of a temporary fact; False when there is none."""
        n = self.facts.get(fact, 0)
        if not n:
            return False
        self.churn += 1
        if n > 1:
            self.facts[fact] = n - 1
        else:
            del self.facts[fact]
            del self.stamps[fact]
            for positions, index in self.indexes.items():
                key = tuple(fact[i] for i in positions)
                bucket = index[key]
                del bucket[fact]
                if not bucket:
                    del index[key]
        self.version += 1
        return True

    def lookup(self, positions: tuple[int, ...], key: tuple):
        """The facts whose values at `positions` are `key`, in table order."""
        if not positions:
            return self.facts
        return self.indexes[positions].get(key, ())

    def __len__(self) -> int:
        return sum(self.facts.values())


class FactStore:
    def __init__(self, persistent: list[bool], access: list[set[tuple[int, ...]]]) -> None:
        self.relations = [Relation(p, sorted(a)) for p, a in zip(persistent, access)]
        self.size = 0                      # copies of facts held, all predicates
        self.stamp = 0                     # the newest fact's stamp

    def add(self, pred: int, fact: tuple) -> bool:
        rel = self.relations[pred]
        fresh = fact not in rel.facts
        if rel.add(fact, self.stamp + 1):
            self.size += 1
            if fresh:
                self.stamp += 1
            return True
        return False

    def remove(self, pred: int, fact: tuple) -> bool:
        if self.relations[pred].remove(fact):
            self.size -= 1
            return True
        return False

    def count(self, pred: int, fact: tuple) -> int:
        return self.relations[pred].count(fact)

    def items(self):
        """(pred, fact, copies) for every stored fact, predicates in id order."""
        for pred, rel in enumerate(self.relations):
            for fact, n in rel.facts.items():
                yield pred, fact, n
