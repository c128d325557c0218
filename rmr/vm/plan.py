"""Load time: the IR's bodies and heads become matching plans.

A body is matched left to right (the IR's order). For each `Match` the plan
records which argument positions are already known when the matcher gets
there (a constant, or a register bound by an earlier item): those positions
are the index the fact store keeps for that predicate, so a lookup returns
only the facts that can match. `access` collects them per predicate.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rmr.codegen import ir
from rmr.vm.code import compile_code, constant_value

MATCH, TEST, STORE = 0, 1, 2


@dataclass(slots=True)
class BodyPlan:
    # (MATCH, pred, positions, key_parts, binds, checks, counted)
    # (TEST, closure) / (STORE, closure, reg)
    # counted: the pattern is consumed and so is another pattern of its
    # predicate in this body, so a fact's copies bound how often it is used
    steps: list
    consumes: tuple[bool, ...]             # per MATCH step, in order
    bound: frozenset                       # registers bound once the body matched
    patterns: tuple[int, ...] = ()         # the predicate of each MATCH step, in order
    pattern_of: tuple[int, ...] = ()       # step index -> its MATCH number (-1: a guard)


@dataclass(slots=True)
class Emit:
    kind: str                              # FACT, SEND, ACTION
    pred: int
    args: list                             # (closure, registers read) per argument


@dataclass(slots=True)
class CompPlan:
    body: BodyPlan
    head: list


@dataclass(slots=True)
class Plans:
    access: list[set] = field(default_factory=list)   # per predicate: index position tuples


def plan_body(program: ir.Program, items, outer: frozenset, plans: Plans) -> BodyPlan:
    bound = set(outer)
    steps = []
    consumes = []
    for item in items:
        if isinstance(item, ir.Match):
            positions, key_parts, binds, checks = [], [], [], []
            here = set()
            for pos, pat in enumerate(item.args):
                if isinstance(pat, ir.Lit):
                    positions.append(pos)
                    key_parts.append((False, constant_value(program, pat.const)))
                elif isinstance(pat, ir.Eq) and pat.reg in bound and pat.reg not in here:
                    positions.append(pos)
                    key_parts.append((True, pat.reg))
                elif isinstance(pat, ir.Eq) or (isinstance(pat, ir.Bind) and pat.reg in here):
                    checks.append((pos, pat.reg))
                elif isinstance(pat, ir.Bind):
                    binds.append((pos, pat.reg))
                    here.add(pat.reg)
            bound |= here
            positions = tuple(positions)
            plans.access[item.pred].add(positions)
            steps.append((MATCH, item.pred, positions, tuple(key_parts), tuple(binds),
                          tuple(checks), item.consume))
            consumes.append(item.consume)
        else:
            (closure, _), = compile_code(program, item.code)
            if item.bind is None:
                steps.append((TEST, closure))
            else:
                steps.append((STORE, closure, item.bind))
                bound.add(item.bind)
    patterns = tuple(s[1] for s in steps if s[0] == MATCH)
    consumed = [p for p, c in zip(patterns, consumes) if c]
    steps = [s[:6] + (s[6] and consumed.count(s[1]) >= 2,) if s[0] == MATCH else s
             for s in steps]
    pattern_of, k = [], 0
    for s in steps:
        pattern_of.append(k if s[0] == MATCH else -1)
        k += s[0] == MATCH
    return BodyPlan(steps, tuple(consumes), frozenset(bound), patterns, tuple(pattern_of))


def plan_head(program: ir.Program, items, bound: frozenset, plans: Plans) -> list:
    head = []
    for item in items:
        if isinstance(item, ir.Emit):
            head.append(Emit(item.kind, item.pred, compile_code(program, item.code)))
        else:
            body = plan_body(program, item.body, bound, plans)
            head.append(CompPlan(body, plan_head(program, item.head, body.bound, plans)))
    return head
