"""What the checker hands to the later stages: a `CheckedProgram`.

Invariant: when `diagnostics` has no error, every atom of every statement
names a predicate in `predicates` with the right arity and types, every rule
is range-restricted, and every body is local to its home robot up to link
facts. Later stages (codegen, lsp) may rely on that and never re-check.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

from rmr.diagnostics import Diagnostic
from rmr.parser import ast as A
from rmr.parser.ast import Span

TYPES = ("robot", "int", "float", "bool", "atom", "area", "string")


@dataclass(frozen=True, slots=True)
class PredicateInfo:
    name: str
    is_action: bool
    types: tuple[str, ...]              # one of TYPES per argument
    persistent: bool                    # derived or stated with `!`
    decl: A.TypeDecl | None             # the declaration in force, if any
    ensures: tuple[A.Atom, ...]         # actions: facts inserted on completion
    param_names: tuple[str | None, ...]
    doc: str | None
    from_prelude: bool                  # declared by the stdlib (runtime may insert it)
    first_use: Span | None              # where it first appears

    @property
    def arity(self) -> int:
        return len(self.types)

    @property
    def kind(self) -> str:
        """'action', 'persistent' or 'temporary' (goals are per fact, not per predicate)."""
        return "action" if self.is_action else ("persistent" if self.persistent else "temporary")

    def signature(self) -> str:
        names = self.param_names or (None,) * len(self.types)
        params = ", ".join(t if n is None else f"{t} {n}" for t, n in zip(self.types, names))
        head = ("type action " if self.is_action else "type ") + f"{self.name}({params})"
        if self.ensures:
            head += " ensures " + ", ".join(_atom_text(a) for a in self.ensures)
        return head + "."


def _atom_text(a: A.Atom) -> str:
    from rmr.parser.ast import Const, Var
    parts = [x.name if isinstance(x, (Var, Const)) else "…" for x in a.args]
    return f"{a.name}({', '.join(parts)})"


@dataclass(frozen=True, slots=True)
class Module:
    """One source file of the program: the prelude, an include, or the main file."""
    path: str                            # the path as shown in diagnostics
    program: A.Program
    is_prelude: bool = False


@dataclass(frozen=True, slots=True)
class Reference:
    """One occurrence of a predicate or action name (for the language server)."""
    name: str
    span: Span                           # the name token
    role: str                            # 'decl', 'fact', 'goal', 'body', 'head', 'assert', 'ensures'


@dataclass(frozen=True)
class CheckedProgram:
    main: A.Program | None
    modules: tuple[Module, ...]          # prelude first, includes in order, main last
    predicates: Mapping[str, PredicateInfo]
    facts: tuple[A.Fact, ...]            # initial facts (temporary and persistent), all modules
    goals: tuple[A.Fact, ...]
    rules: tuple[A.Rule, ...]
    assertions: tuple[A.Assertion, ...]
    # statement span -> variable name -> inferred type (for rules and assertions)
    var_types: Mapping[Span, Mapping[str, str]]
    const_types: Mapping[str, str]       # constant -> 'robot' | 'area' | 'atom'
    references: tuple[Reference, ...]
    diagnostics: tuple[Diagnostic, ...] = field(default=())

    @property
    def ok(self) -> bool:
        return not any(d.is_error for d in self.diagnostics)

    def robots(self) -> tuple[str, ...]:
        """Robot constants the program names (e.g. `r3`), sorted."""
        return tuple(sorted(c for c, t in self.const_types.items() if t == "robot"))

    def areas(self) -> tuple[str, ...]:
        return tuple(sorted(c for c, t in self.const_types.items() if t == "area"))
