"""A deliberately simple reference interpreter of the checked AST, for one
robot, used as a differential oracle against the VM.

No indexes, no caches, no bytecode: every rule is matched by scanning whole
tables in insertion order, guards are evaluated as soon as their variables
are bound, and selection follows the design brief word for word. It shares
only the PRNG (a specified SplitMix64) and the choice policy with the VM:
draw `below(n)` to pick among n > 1 candidates (first the rule among the
highest non-empty class, then one of its matches), draw nothing when n == 1.
"""

from __future__ import annotations

import math
import struct

from rmr.parser import ast as A
from rmr.vm.values import Prng

WILD = object()


class OracleError(Exception):
    pass


def _f32(x: float) -> float:
    try:
        r = struct.unpack("<f", struct.pack("<f", x))[0]
    except OverflowError:
        raise OracleError("float overflow") from None
    if math.isinf(r) or math.isnan(r):
        raise OracleError("float overflow")
    return r


def _i32(x: int) -> int:
    if not -(2**31) <= x < 2**31:
        raise OracleError("integer overflow")
    return x


def _arith(op, a, b):
    if isinstance(a, float):
        if op in "/%" and b == 0.0:
            raise OracleError("division by zero")
        return _f32({"+": a + b, "-": a - b, "*": a * b}[op] if op in "+-*"
                    else (a / b if op == "/" else math.fmod(a, b)))
    if op in "/%":
        if b == 0:
            raise OracleError("division by zero")
        q = abs(a) // abs(b) * (1 if (a < 0) == (b < 0) else -1)
        if op == "/":
            return _i32(q)
        return a - b * q
    return _i32({"+": a + b, "-": a - b, "*": a * b}[op])


class Oracle:
    def __init__(self, checked, robot: str, seed: int) -> None:
        self.c = checked
        self.robot = robot
        self.prng = Prng(seed)
        self.tables: dict[str, dict[tuple, int]] = {name: {} for name in checked.predicates}
        self.fired: dict[int, set] = {i: set() for i in range(len(checked.rules))}
        self.goals = []
        self.log: list[tuple[int, tuple]] = []
        for g in checked.goals:
            fact = self._ground(g.atom)
            if fact is not None:
                self.goals.append((g.atom.name, fact))
        for f in checked.facts:
            fact = self._ground(f.atom)
            if fact is not None:
                self._insert(f.atom.name, fact)

    # ------------------------------------------------------------ values

    def _ground(self, atom: A.Atom):
        owner = atom.args[0]
        if isinstance(owner, A.Const) and owner.name != self.robot:
            return None
        return (self.robot, *(self.value(a, {}) for a in atom.args[1:]))

    def value(self, e, env):
        if isinstance(e, A.Var):
            if e.name not in env:
                return WILD
            return env[e.name]
        if isinstance(e, A.Const):
            return e.name
        if isinstance(e, A.Int):
            return e.value
        if isinstance(e, A.Float):
            return _f32(e.value)
        if isinstance(e, (A.Str, A.Bool)):
            return e.value
        if isinstance(e, A.UnOp):
            v = self.value(e.operand, env)
            if v is WILD:
                return WILD
            if e.op == "not":
                return not v
            return _f32(-v) if isinstance(v, float) else _i32(-v)
        a, b = self.value(e.left, env), self.value(e.right, env)   # eager, like the C VM
        if a is WILD or b is WILD:
            return WILD
        op = e.op
        if op == "and":
            return a and b
        if op == "or":
            return a or b
        if op in ("=", "!=", "<", "<=", ">", ">="):
            return {"=": a == b, "!=": a != b, "<": a < b, "<=": a <= b,
                    ">": a > b, ">=": a >= b}[op]
        return _arith(op, a, b)

    # ------------------------------------------------------------ store

    def _insert(self, name, fact):
        table = self.tables[name]
        if self.c.predicates[name].persistent and fact in table:
            return
        table[fact] = table.get(fact, 0) + 1
        self.goals = [g for g in self.goals if g != (name, fact)]

    def _remove(self, name, fact):
        table = self.tables[name]
        if table[fact] == 1:
            del table[fact]
        else:
            table[fact] -= 1

    def facts(self) -> list[tuple[str, tuple, int]]:
        return sorted((n, f, k) for n, t in self.tables.items() for f, k in t.items())

    # ------------------------------------------------------------ matching

    def _consumes(self, item: A.BodyFact, linear: bool) -> bool:
        return linear and not item.persistent and not self.c.predicates[item.atom.name].persistent

    def matches(self, body, linear, env=None):
        """[(env, matched facts, consumed flags)] in scan order."""
        out = []
        items = list(body)

        def walk(i, env, matched, flags, pending):
            pending = list(pending)
            progress = True
            while progress:
                progress = False
                for g in list(pending):
                    e = g.expr
                    if (isinstance(e, A.BinOp) and e.op == "=" and isinstance(e.left, A.Var)
                            and e.left.name not in env and not self._bound_later(items, i, e.left.name)):
                        v = self.value(e.right, env)
                        if v is WILD:
                            continue
                        env = {**env, e.left.name: v}
                    else:
                        v = self.value(e, env)
                        if v is WILD:
                            continue
                        if not v:
                            return
                    pending.remove(g)
                    progress = True
            if i == len(items):
                if pending:
                    raise OracleError("a guard never became evaluable")
                out.append((env, tuple(matched), tuple(flags)))
                return
            item = items[i]
            if isinstance(item, A.Guard):
                walk(i + 1, env, matched, flags, pending + [item])
                return
            name = item.atom.name
            consume = self._consumes(item, linear)
            table = self.tables[name]
            for fact in table:
                new = dict(env)
                ok = True
                for arg, v in zip(item.atom.args, fact):
                    if isinstance(arg, A.Var):
                        if arg.anonymous:
                            continue
                        if arg.name in new:
                            ok = new[arg.name] == v
                        else:
                            new[arg.name] = v
                    else:
                        ok = self.value(arg, {}) == v
                    if not ok:
                        break
                if not ok:
                    continue
                if consume and sum(1 for (n, f), c in zip(matched, flags)
                                   if c and n == name and f == fact) >= table[fact]:
                    continue
                walk(i + 1, new, matched + [(name, fact)], flags + [consume], pending)

        walk(0, dict(env or {}), [], [], [])
        return out

    @staticmethod
    def _bound_later(items, i, name):
        return any(isinstance(it, A.BodyFact) and any(
            isinstance(a, A.Var) and a.name == name for a in it.atom.args) for it in items[i:])

    # ------------------------------------------------------------ goals

    def _derives_goal(self, head, env) -> bool:
        for item in head:
            if isinstance(item, A.Comprehension):
                if self._derives_goal(item.head, env):
                    return True
                continue
            info = self.c.predicates[item.atom.name]
            args = tuple(self._dry(a, env) for a in item.atom.args)
            if args[0] is not WILD and args[0] != self.robot:
                continue
            derived = [(item.atom.name, args)]
            if info.is_action:
                params = {n: k for k, n in enumerate(info.param_names) if n}
                derived = [(e.name, tuple(args[params[a.name]] for a in e.args))
                           for e in info.ensures]
            for name, fact in derived:
                for gname, goal in self.goals:
                    if gname == name and all(a is WILD or a == g for a, g in zip(fact, goal)):
                        return True
        return False

    def _dry(self, e, env):
        try:
            return self.value(e, env)
        except OracleError:
            return WILD

    # ------------------------------------------------------------ selection and firing

    def select_one_rule(self):
        high, low = [], []
        for index, rule in enumerate(self.c.rules):
            ms = [m for m in self.matches(rule.body, rule.linear)
                  if rule.linear or m[1] not in self.fired[index]]
            if not ms:
                continue
            goal_ms = [m for m in ms if self._derives_goal(rule.head, m[0])] if self.goals else []
            (high if goal_ms else low).append((index, goal_ms or ms))
        cls = high or low
        if not cls:
            return None
        index, ms = cls[self.prng.below(len(cls)) if len(cls) > 1 else 0]
        return index, ms[self.prng.below(len(ms)) if len(ms) > 1 else 0]

    def fire(self, index, match) -> list:
        rule = self.c.rules[index]
        env, matched, flags = match
        self.log.append((index, matched))
        for (name, fact), consume in zip(matched, flags):
            if consume:
                self._remove(name, fact)
        if not rule.linear:
            self.fired[index].add(matched)
        derived = []
        self._derive(rule.head, env, rule.linear, derived)
        actions = []
        for name, fact in derived:
            if self.c.predicates[name].is_action:
                actions.append((name, fact))
            elif fact[0] == self.robot:
                self._insert(name, fact)
        return actions

    def _derive(self, head, env, linear, out):
        for item in head:
            if isinstance(item, A.HeadFact):
                out.append((item.atom.name, tuple(self.value(a, env) for a in item.atom.args)))
                continue
            for inner, matched, flags in self.matches(item.body, linear, env):
                needed: dict = {}
                for m, c in zip(matched, flags):
                    if c:
                        needed[m] = needed.get(m, 0) + 1
                if any(self.tables[n].get(f, 0) < k for (n, f), k in needed.items()):
                    continue        # an earlier match consumed a copy this one needs
                for (n, f), c in zip(matched, flags):
                    if c:
                        self._remove(n, f)
                self._derive(item.head, inner, linear, out)

    def run(self, max_firings: int):
        for _ in range(max_firings):
            choice = self.select_one_rule()
            if choice is None:
                return True
            self.fire(*choice)
        return self.select_one_rule() is None
