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
from rmr.vm.code import compile_code, constant_value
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
    it. Robot r *waits* on a rule that has at least one temporary and one
    received pattern when r's facts match the rule's patterns of predicates
    that are not received, with every guard that reads only what those
    patterns bind true (a guard that reads a received pattern's variables
    could still hold), and that match does not extend to a match of the
    whole body (received patterns and every guard) over r's facts. In a
    terminal state nothing is in flight, so no one can still send the fact
    r waits for: that is a deadlock. A rule that matches only with a false
    guard on what r holds waits for nothing; one whose received fact has
    arrived but fails a guard still waits for a fact that passes it."""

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
            if not (local and remote):
                continue
            # body items as (Match, None) or (None, (closure, registers read, bind))
            items = []
            for b in r.body:
                if isinstance(b, ir.Match):
                    args = tuple((pat, constant_value(p, pat.const)) if isinstance(pat, ir.Lit)
                                 else (pat, None) for pat in b.args)
                    items.append((b, args))
                else:
                    (closure, reads), = compile_code(p, b.code)
                    items.append((None, (closure, reads, b.bind)))
            self.rules.append((r, items, remote))

    def waiting(self, state) -> list[tuple[str, str, str]]:
        """(robot, rule name, the received predicate it waits for)."""
        out = []
        if not self.rules:
            return out
        for rid, vm in state.vms.items():
            if vm.fault is not None:
                continue
            facts: dict[int, list] = {}
            for pred, fact, n in vm.store.items():
                facts.setdefault(pred, []).append((fact, n))
            for rule, items, remote in self.rules:
                frame = [None] * rule.nregs
                if rule.home is not None:
                    frame[rule.home] = rid
                stuck = self._stuck(items, facts, frame)
                if stuck is not None:
                    pred = next((m.pred for m in remote if not any(
                        self._unify(args, f, list(stuck)) for f, _ in facts.get(m.pred, ())
                        for b, args in items if b is m)), remote[0].pred)
                    out.append((rid, self.program.rule_name(rule.id), self.names[pred]))
                    break
        return out

    def _stuck(self, items, facts, frame):
        """A frame of the rule's non-received patterns (and the guards on
        them) that no match of the whole body extends, or None."""
        for local in self._matches(items, 0, facts, frame, {}, local_only=True):
            if next(self._matches(items, 0, facts, list(local), {}, local_only=False),
                    None) is None:
                return local
        return None

    def _matches(self, items, i, facts, frame, used, local_only):
        """Frames matching items[i:] (with `local_only`: skip received
        patterns and guards that read a register nothing bound)."""
        if i == len(items):
            yield frame
            return
        m, extra = items[i]
        if m is None:
            closure, reads, bind = extra
            if any(frame[r] is None for r in reads):
                if local_only:
                    yield from self._matches(items, i + 1, facts, frame, used, local_only)
                return
            try:
                value = closure(frame)
            except (ArithmeticFault, TypeError, ValueError, ZeroDivisionError):
                return
            if bind is None:
                if value is True:
                    yield from self._matches(items, i + 1, facts, frame, used, local_only)
                return
            if frame[bind] is not None:
                if frame[bind] == value:
                    yield from self._matches(items, i + 1, facts, frame, used, local_only)
                return
            f2 = list(frame)
            f2[bind] = value
            yield from self._matches(items, i + 1, facts, f2, used, local_only)
            return
        if local_only and m.pred in self.received:
            yield from self._matches(items, i + 1, facts, frame, used, local_only)
            return
        for fact, n in facts.get(m.pred, ()):
            if m.consume and used.get((m.pred, fact), 0) >= n:
                continue
            f2 = list(frame)
            if not self._unify(extra, fact, f2):
                continue
            u2 = used
            if m.consume:
                u2 = dict(used)
                u2[(m.pred, fact)] = used.get((m.pred, fact), 0) + 1
            yield from self._matches(items, i + 1, facts, f2, u2, local_only)

    @staticmethod
    def _unify(args, fact, frame) -> bool:
        for (pat, lit), value in zip(args, fact):
            if isinstance(pat, (ir.Bind, ir.Eq)):
                if frame[pat.reg] is None:
                    frame[pat.reg] = value
                elif frame[pat.reg] != value:
                    return False
            elif isinstance(pat, ir.Lit) and lit != value:
                return False
        return True
