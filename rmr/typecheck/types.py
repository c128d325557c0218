"""Type inference by unification over all uses of a program.

Every predicate argument position, rule variable and constant is a node of
a union-find structure. A class carries a type, which may be partial:
`sym` (some constant: robot, area or atom) or `num` (int or float), and the
span that fixed it, so that a mismatch can point at both uses.
"""

from __future__ import annotations

from dataclasses import dataclass

from rmr.parser.ast import Span

CONCRETE = ("robot", "int", "float", "bool", "atom", "area", "string")
PARTIAL = {"sym": ("robot", "area", "atom"), "num": ("int", "float")}
DEFAULT = {"sym": "atom", "num": "int", None: "atom"}


def meet(a: str | None, b: str | None) -> str | None | bool:
    """The type both a and b can be, None if unconstrained, False if none."""
    if a is None:
        return b
    if b is None or a == b:
        return a
    if a in PARTIAL and b in PARTIAL:
        return False
    if a in PARTIAL:
        return b if b in PARTIAL[a] else False
    if b in PARTIAL:
        return a if a in PARTIAL[b] else False
    return False


def describe(t: str | None) -> str:
    """The type with its article, for messages: `an area`, `a number`."""
    return {"sym": "a constant", "num": "a number", None: "of unknown type", "int": "an int",
            "atom": "an atom", "area": "an area"}.get(t, f"a {t}")


@dataclass(slots=True)
class Mismatch:
    expected: str | None
    found: str | None
    expected_origin: Span | None      # where the expected side got its type
    found_origin: Span | None


class Unifier:
    def __init__(self):
        self.parent: list[int] = []
        self.type: list[str | None] = []
        self.origin: list[Span | None] = []

    def node(self, t: str | None = None, origin: Span | None = None) -> int:
        self.parent.append(len(self.parent))
        self.type.append(t)
        self.origin.append(origin if t is not None else None)
        return len(self.parent) - 1

    def find(self, n: int) -> int:
        parent = self.parent
        root = n
        while parent[root] != root:
            root = parent[root]
        while parent[n] != root:
            parent[n], n = root, parent[n]
        return root

    def type_of(self, n: int) -> str | None:
        return self.type[self.find(n)]

    def resolved(self, n: int) -> str:
        t = self.type_of(n)
        return DEFAULT.get(t, t) if t in PARTIAL or t is None else t

    def unify(self, a: int, b: int, span: Span | None = None) -> Mismatch | None:
        """Merge a (the expected side) and b. On conflict nothing changes."""
        ra, rb = self.find(a), self.find(b)
        if ra == rb:
            return None
        ta, tb = self.type[ra], self.type[rb]
        t = meet(ta, tb)
        if t is False:
            return Mismatch(ta, tb, self.origin[ra], self.origin[rb])
        self.parent[rb] = ra
        if t != ta:
            self.type[ra] = t
            # a type refined from partial to concrete takes the new evidence
            self.origin[ra] = self.origin[rb] if t == tb and self.origin[rb] else (span or self.origin[ra])
        elif self.origin[ra] is None:
            self.origin[ra] = self.origin[rb] or span
        return None

    def constrain(self, n: int, t: str, span: Span) -> Mismatch | None:
        return self.unify(self.node(t, span), n, span)
