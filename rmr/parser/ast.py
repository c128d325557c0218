"""The RMR abstract syntax tree.

Every node is an immutable dataclass carrying its source `Span`. The tree is
what the parser hands to the checker; it is never mutated afterwards.
Positions: lines and columns count from 1, columns in code points (as lark
does); `start`/`end` are code-point offsets into the file text.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Union

from rmr.source import Span  # noqa: F401  (re-exported: every node has one)


NO_SPAN = Span("<builtin>", 1, 1, 1, 1)


# ---------------------------------------------------------------- expressions

@dataclass(frozen=True, slots=True)
class Var:
    name: str
    span: Span

    @property
    def anonymous(self) -> bool:
        return self.name == "_"


@dataclass(frozen=True, slots=True)
class Const:
    """A lowercase constant: a robot, an area or a plain atom."""
    name: str
    span: Span


@dataclass(frozen=True, slots=True)
class Int:
    value: int
    span: Span


@dataclass(frozen=True, slots=True)
class Float:
    value: float
    span: Span


@dataclass(frozen=True, slots=True)
class Str:
    value: str
    span: Span


@dataclass(frozen=True, slots=True)
class Bool:
    value: bool
    span: Span


@dataclass(frozen=True, slots=True)
class BinOp:
    """`op` is the source spelling: = != < <= > >= + - * / % and or."""
    op: str
    left: "Expr"
    right: "Expr"
    span: Span
    op_span: Span


@dataclass(frozen=True, slots=True)
class UnOp:
    """`op` is `-` or `not`."""
    op: str
    operand: "Expr"
    span: Span


Expr = Union[Var, Const, Int, Float, Str, Bool, BinOp, UnOp]
Term = Union[Var, Const, Int, Float, Str, Bool]
LITERALS = (Int, Float, Str, Bool)
TERMS = (Var, Const, Int, Float, Str, Bool)


# ---------------------------------------------------------------- atoms

@dataclass(frozen=True, slots=True)
class Atom:
    """`name(args)`: a fact pattern, a derived fact or an action."""
    name: str
    args: tuple[Expr, ...]
    span: Span
    name_span: Span

    @property
    def owner(self) -> Expr | None:
        return self.args[0] if self.args else None


@dataclass(frozen=True, slots=True)
class BodyFact:
    atom: Atom
    persistent: bool           # written `!p(...)`: only read, never consumed
    span: Span


@dataclass(frozen=True, slots=True)
class Guard:
    """A boolean expression in a body; `X = e` binds X when X is unbound."""
    expr: Expr
    span: Span


BodyItem = Union[BodyFact, Guard]


@dataclass(frozen=True, slots=True)
class HeadFact:
    """A derived fact or, when the name is a declared action, an action."""
    atom: Atom
    persistent: bool
    span: Span


@dataclass(frozen=True, slots=True)
class Comprehension:
    """`{Vars | Body | Head}`: derive Head for every match of Body."""
    vars: tuple[Var, ...]
    body: tuple[BodyItem, ...]
    head: tuple["HeadItem", ...]
    span: Span


HeadItem = Union[HeadFact, Comprehension]


# ---------------------------------------------------------------- statements

@dataclass(frozen=True, slots=True)
class Include:
    path: str
    span: Span
    path_span: Span


@dataclass(frozen=True, slots=True)
class Param:
    type_name: str
    var: str | None
    span: Span


@dataclass(frozen=True, slots=True)
class TypeDecl:
    name: str
    params: tuple[Param, ...]
    is_action: bool
    ensures: tuple[Atom, ...]
    span: Span
    name_span: Span
    doc: str | None = None      # the `//` comment block right above it


@dataclass(frozen=True, slots=True)
class Fact:
    """A top-level fact. kind: 'temporary', 'persistent' or 'goal'."""
    atom: Atom
    kind: str
    span: Span


@dataclass(frozen=True, slots=True)
class Rule:
    body: tuple[BodyItem, ...]
    head: tuple[HeadItem, ...]
    linear: bool                # `-o` (consumes) versus `:-`
    span: Span
    arrow_span: Span


@dataclass(frozen=True, slots=True)
class Assertion:
    """assert(Start, Finish, Deadline, Violation). Parsed permissively: the
    checker reports arguments of the wrong form."""
    start: "AssertArg"
    finish: "AssertArg"
    deadline: "AssertArg"
    violation: "AssertArg"
    span: Span


@dataclass(frozen=True, slots=True)
class PersistentAtom:
    atom: Atom
    span: Span


AssertArg = Union[Atom, PersistentAtom, Expr]
Statement = Union[Include, TypeDecl, Fact, Rule, Assertion]


@dataclass(frozen=True, slots=True)
class Comment:
    text: str
    span: Span


@dataclass(frozen=True, slots=True)
class Program:
    """One source file. `text` is kept for diagnostics and the formatter."""
    file: str
    statements: tuple[Statement, ...]
    comments: tuple[Comment, ...] = field(default=())
    text: str = field(default="", repr=False, compare=False)


# ---------------------------------------------------------------- walking

def is_negative_literal(e) -> bool:
    """`-3` and `-0.5` parse as negation of a literal; they are literals."""
    return isinstance(e, UnOp) and e.op == "-" and isinstance(e.operand, (Int, Float))


def expr_vars(expr: Expr):
    """Yield every Var in an expression, left to right."""
    if isinstance(expr, Var):
        yield expr
    elif isinstance(expr, BinOp):
        yield from expr_vars(expr.left)
        yield from expr_vars(expr.right)
    elif isinstance(expr, UnOp):
        yield from expr_vars(expr.operand)


def atom_vars(atom: Atom):
    for arg in atom.args:
        yield from expr_vars(arg)


def body_atoms(items):
    """The atoms of a body, in order (fact patterns only)."""
    for item in items:
        if isinstance(item, BodyFact):
            yield item


def head_atoms(items):
    """Every HeadFact of a head, including those inside comprehensions."""
    for item in items:
        if isinstance(item, HeadFact):
            yield item
        else:
            yield from head_atoms(item.head)


def rule_atoms(rule: Rule):
    """Every atom a rule mentions with its role: 'body', 'head', 'comp_body'."""
    for item in rule.body:
        if isinstance(item, BodyFact):
            yield "body", item.atom
    yield from _head_atoms_with_role(rule.head)


def _head_atoms_with_role(items):
    for item in items:
        if isinstance(item, HeadFact):
            yield "head", item.atom
        else:
            for b in item.body:
                if isinstance(b, BodyFact):
                    yield "comp_body", b.atom
            yield from _head_atoms_with_role(item.head)
