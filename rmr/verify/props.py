"""Properties over ensemble states: user properties (`--always`,
`--eventually`) in the language's own body syntax, and the deadlock test.

A property is a rule body, parsed by the project's parser: fact patterns
(`p(r1, X)`, `!q(R)`) and guards (`X > 3`, `Y = X + 1`), optionally
prefixed by `not`. Its patterns match the facts of every robot. When the
first pattern's owner is a variable, it means every robot, as in a goal
(`done(R)`: every robot has done); every other variable is existential.
`not BODY` holds when BODY has no match (for every robot, if the owner
is a variable).
"""

from __future__ import annotations

from dataclasses import dataclass

from rmr.codegen import ir
from rmr.parser import ast as A
from rmr.parser import parse
from rmr.verify.model import parse_fact
from rmr.vm.values import COMPARE, ArithmeticFault, Text, arith, negate


class PropertyError(ValueError):
    """A property that does not parse or uses what a property cannot (E506)."""


@dataclass(frozen=True)
class Property:
    kind: str                     # "always" or "eventually"
    text: str
    negated: bool
    items: tuple                  # BodyFact / Guard AST items
    owner_var: str | None         # the universally quantified owner, if any

    @property
    def robots_named(self) -> set[str]:
        out = set()
        for item in self.items:
            if isinstance(item, A.BodyFact):
                for arg in item.atom.args:
                    if isinstance(arg, A.Const):
                        out.add(arg.name)
        return out

    def holds(self, facts: dict, robots) -> bool:
        """`facts`: name -> list of argument tuples over every robot."""
        if self.owner_var is None:
            found = _exists(self.items, facts, {})
            return not found if self.negated else found
        for r in robots:
            found = _exists(self.items, facts, {self.owner_var: r})
            if found == self.negated:
                return False
        return True


def parse_property(kind: str, text: str) -> Property:
    body = text.strip()
    negated = False
    if body.startswith("not ") or body.startswith("not("):
        negated, body = True, body[3:].strip()
        if body.startswith("(") and body.endswith(")"):
            body = body[1:-1]
    program, diags = parse(f"{body} -o verify__property(verify__robot).", f"--{kind}")
    errors = [d for d in diags if d.is_error]
    if errors or len(program.statements) != 1 or not isinstance(program.statements[0], A.Rule):
        detail = errors[0].message if errors else "not a rule body"
        raise PropertyError(f"--{kind} '{text}': {detail}")
    items = program.statements[0].body
    facts = [i for i in items if isinstance(i, A.BodyFact)]
    if not facts:
        raise PropertyError(f"--{kind} '{text}': a property matches at least one fact")
    for item in items:
        if not isinstance(item, (A.BodyFact, A.Guard)):
            raise PropertyError(f"--{kind} '{text}': only facts and guards")
    first = facts[0].atom.args[0] if facts[0].atom.args else None
    owner = first.name if isinstance(first, A.Var) and first.name != "_" else None
    return Property(kind, text, negated, tuple(items), owner)


# ------------------------------------------------------------------ matching

_STOP = object()


def _term(expr, env: dict):
    if isinstance(expr, A.Var):
        return env.get(expr.name, _STOP)
    if isinstance(expr, A.Const):
        return expr.name
    if isinstance(expr, (A.Int, A.Float, A.Bool)):
        return expr.value
    if isinstance(expr, A.Str):
        return Text(expr.value)
    if isinstance(expr, A.UnOp):
        v = _term(expr.operand, env)
        if v is _STOP:
            return _STOP
        return (not v) if expr.op == "not" else negate(v)
    if isinstance(expr, A.BinOp):
        a, b = _term(expr.left, env), _term(expr.right, env)
        if a is _STOP or b is _STOP:
            return _STOP
        if expr.op in COMPARE:
            return COMPARE[expr.op](a, b)
        if expr.op in ("and", "or"):
            return (a and b) if expr.op == "and" else (a or b)
        return arith(expr.op, a, b)
    return _STOP


def _guard(expr, env: dict) -> bool:
    try:
        if (isinstance(expr, A.BinOp) and expr.op == "=" and isinstance(expr.left, A.Var)
                and expr.left.name not in env):
            v = _term(expr.right, env)
            if v is _STOP:
                return False
            env[expr.left.name] = v
            return True
        return _term(expr, env) is True
    except (ArithmeticFault, TypeError):
        return False


def _exists(items, facts: dict, env: dict) -> bool:
    if not items:
        return True
    item, rest = items[0], items[1:]
    if isinstance(item, A.Guard):
        env2 = dict(env)
        return _guard(item.expr, env2) and _exists(rest, facts, env2)
    for args in facts.get(item.atom.name, ()):
        if len(args) != len(item.atom.args):
            continue
        env2 = dict(env)
        if all(_unify(p, v, env2) for p, v in zip(item.atom.args, args)):
            if _exists(rest, facts, env2):
                return True
    return False


def _unify(pattern, value, env: dict) -> bool:
    if isinstance(pattern, A.Var):
        if pattern.name == "_":
            return True
        if pattern.name in env:
            return env[pattern.name] == value
        env[pattern.name] = value
        return True
    v = _term(pattern, env)
    return v is not _STOP and v == value


def fact_index(vm) -> dict:
    """name -> [args] of one VM's facts."""
    out: dict = {}
    for text in vm.facts(generated=True):
        _, name, args = parse_fact(text)
        out.setdefault(name, []).append(args)
    return out


def state_facts(state) -> dict:
    """name -> [args] over every robot of the state."""
    out: dict = {}
    for vm in state.vms.values():
        for name, rows in fact_index(vm).items():
            out.setdefault(name, []).extend(rows)
    return out


# ------------------------------------------------------------------ deadlock

class Waiting:
    """Which robot waits for a message in a terminal state.

    A predicate is *received* when a fact of it reaches a robot from outside:
    some head sends it to another robot, or an action's completion inserts
    it. Robot r *waits* when some rule it runs has a body whose patterns of
    temporary, not received predicates (at least one) all match facts r
    holds, while a pattern of a received predicate matches nothing (guards
    are not evaluated). In a terminal state nothing is in flight, so no one
    can still send the fact r waits for: that is a deadlock."""

    def __init__(self, program) -> None:
        p = program.ir
        self.names = program.names
        received: set[int] = set()

        def heads(items):
            for h in items:
                if isinstance(h, ir.Comprehension):
                    heads(h.head)
                elif h.kind == "SEND":
                    received.add(h.pred)

        for r in p.rules:
            heads(r.head)
        for a in p.assertions:
            heads(a.violation)
        for action in p.actions:
            for e in action.ensures:
                received.add(e.pred)
        self.received = received
        self.program = p
        self.rules = []
        for r in p.rules:
            matches = [b for b in r.body if isinstance(b, ir.Match)]
            local = [m for m in matches if m.pred not in received
                     and not p.predicates[m.pred].persistent]
            remote = [m for m in matches if m.pred in received]
            if local and remote:
                self.rules.append((r, matches, remote))

    def waiting(self, state) -> list[tuple[str, str, str]]:
        """(robot, rule name, the received predicate it waits for)."""
        out = []
        if not self.rules:
            return out
        for rid, vm in state.vms.items():
            if vm.fault is not None:
                continue
            facts: dict[int, list] = {}
            by_name = {}
            for text in vm.facts(generated=True):
                _, name, args = parse_fact(text)
                by_name.setdefault(name, []).append(args)
            for rule, matches, remote in self.rules:
                present = [m for m in matches if m.pred not in self.received]
                regs: dict = {}
                if rule.home is not None:
                    regs[rule.home] = rid
                if not self._match(present, by_name, regs):
                    continue
                for m in remote:
                    if not by_name.get(self.names[m.pred]):
                        out.append((rid, self.program.rule_name(rule.id), self.names[m.pred]))
                        break
                else:
                    continue
                break
        return out

    def _match(self, matches, facts, regs) -> bool:
        if not matches:
            return True
        m, rest = matches[0], matches[1:]
        for args in facts.get(self.names[m.pred], ()):
            r2 = dict(regs)
            ok = True
            for pat, v in zip(m.args, args):
                if isinstance(pat, (ir.Bind, ir.Eq)):
                    if pat.reg in r2 and r2[pat.reg] != v:
                        ok = False
                        break
                    r2[pat.reg] = v
                elif isinstance(pat, ir.Lit):
                    if self.program.constant_value(pat.const) != v:
                        ok = False
                        break
            if ok and self._match(rest, facts, r2):
                return True
        return False
