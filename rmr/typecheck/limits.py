"""What the bytecode can express, checked on the source (docs/language.md, "Limits").

The checker sits below codegen, so the format's limits are restated here;
tests/codegen/test_limits.py asserts they equal rmr/codegen/format.py's.
Invariant: a program these checks (and the rest of the checker) accept
lowers and encodes to bytecode the verifier accepts.

`stack_need` mirrors the lowering's code shapes exactly: a leaf pushes one
value, a unary operator works in place, a binary operator evaluates its
left operand, then its right one on top; a head fact pushes its arguments
in order. A literal (also `-3`) is one constant.
"""

from __future__ import annotations

import struct

from rmr.parser import ast as A

MAX_STACK = 48            # evaluation stack, values
MAX_REGS = 255            # registers of one rule or assertion
MAX_ARITY = 32            # arguments of a predicate, owner included
MAX_INDEX16 = 0xFFFE      # predicates, constants, strings, goals
MAX_DEADLINE_MS = 0xFFFFFFFF


def stack_need(e) -> int:
    """Values on the stack at the deepest point of evaluating `e`."""
    if isinstance(e, A.BinOp):
        return max(stack_need(e.left), 1 + stack_need(e.right))
    if isinstance(e, A.UnOp):
        if e.op == "-" and isinstance(e.operand, (A.Int, A.Float)):
            return 1                              # a negative literal is one constant
        return stack_need(e.operand)
    return 1


def args_need(args) -> int:
    """Stack needed to push a fact's arguments one after the other."""
    return max((k + stack_need(a) for k, a in enumerate(args)), default=0)


def rounds_to_zero(value: float) -> bool:
    """A nonzero float that binary32 represents as (signed) zero."""
    if value == 0:
        return False
    try:
        return struct.unpack("<f", struct.pack("<f", value))[0] == 0.0
    except OverflowError:
        return False
