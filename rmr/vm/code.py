"""Stack code -> Python closures, once at load time.

The IR's expression code has no jumps: every instruction is evaluated, so
`and`/`or` are eager (as in the C VM), and an error in either operand is an
error. `compile_code` runs the stack symbolically and returns one closure
per value the code leaves, each taking the rule's register frame.
"""

from __future__ import annotations

from typing import Callable

from rmr.codegen import ir
from rmr.vm.values import (COMPARE, FLOAT_OPS, INT_OPS, ArithmeticFault, Text, f32, int32)

Closure = Callable[[list], object]


def _neg_i(a):
    return int32(-a)


def _neg_f(a):
    return f32(-a)


BINARY = {
    "ADD_I": INT_OPS["+"], "SUB_I": INT_OPS["-"], "MUL_I": INT_OPS["*"],
    "DIV_I": INT_OPS["/"], "MOD_I": INT_OPS["%"],
    "ADD_F": FLOAT_OPS["+"], "SUB_F": FLOAT_OPS["-"], "MUL_F": FLOAT_OPS["*"],
    "DIV_F": FLOAT_OPS["/"], "MOD_F": FLOAT_OPS["%"],
    "EQ": COMPARE["="], "NE": COMPARE["!="],
    "LT_I": COMPARE["<"], "LE_I": COMPARE["<="], "GT_I": COMPARE[">"], "GE_I": COMPARE[">="],
    "EQ_F": COMPARE["="], "NE_F": COMPARE["!="],
    "LT_F": COMPARE["<"], "LE_F": COMPARE["<="], "GT_F": COMPARE[">"], "GE_F": COMPARE[">="],
    "AND": lambda a, b: a and b, "OR": lambda a, b: a or b,
}
UNARY = {"NEG_I": _neg_i, "NEG_F": _neg_f, "NOT": lambda a: not a}


def constant_value(program: ir.Program, k: int):
    """Constant k as a runtime value (string literals as `Text`)."""
    c = program.constants[k]
    value = program.constant_value(k)
    return Text(value) if c.type == "string" else value


def compile_code(program: ir.Program, code: tuple[ir.Instr, ...]) -> list[tuple[Closure, frozenset]]:
    """One (closure, registers it reads) per value the code leaves on the stack."""
    stack: list[tuple[Closure, frozenset]] = []
    for ins in code:
        op = ins.op
        if op == "PUSH_VAR":
            stack.append(((lambda f, r=ins.arg: f[r]), frozenset((ins.arg,))))
        elif op == "PUSH_CONST":
            v = constant_value(program, ins.arg)
            stack.append(((lambda f, v=v: v), frozenset()))
        elif op in BINARY:
            (b, rb), (a, ra) = stack.pop(), stack.pop()
            fn = BINARY[op]
            stack.append(((lambda f, a=a, b=b, fn=fn: fn(a(f), b(f))), ra | rb))
        elif op in UNARY:
            a, ra = stack.pop()
            fn = UNARY[op]
            stack.append(((lambda f, a=a, fn=fn: fn(a(f))), ra))
        else:
            raise ValueError(f"not an expression instruction: {op}")
    return stack


__all__ = ["ArithmeticFault", "Closure", "compile_code", "constant_value"]
