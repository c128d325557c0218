"""Runtime values: 32-bit integer and IEEE binary32 arithmetic, the PRNG,
and printing facts in RMR syntax.

Values at run time are Python objects: `int` (always within int32), `float`
(always exactly a binary32 value), `bool`, and `str` for robots, areas and
atoms. String literals are `Text` so that printing can quote them.

Every arithmetic result goes through `int32` or `f32`, so a C VM using
int32_t and float gives the same bits.
"""

from __future__ import annotations

import math
import struct

INT_MIN, INT_MAX = -(2**31), 2**31 - 1
_F32 = struct.Struct("<f")
MASK64 = (1 << 64) - 1


class ArithmeticFault(Exception):
    """An overflow or a division by zero; the VM adds the rule and location."""


class Text(str):
    """A string literal value (printed with quotes), as opposed to an atom."""
    __slots__ = ()


def f32(x: float) -> float:
    """Round to the nearest binary32 value; overflow to infinity is a fault."""
    try:
        r = _F32.unpack(_F32.pack(x))[0]
    except OverflowError:
        raise ArithmeticFault("float overflow (beyond binary32 range)") from None
    if math.isinf(r) or math.isnan(r):
        raise ArithmeticFault("float result is not finite (binary32 overflow)")
    return r


def int32(x: int) -> int:
    if x < INT_MIN or x > INT_MAX:
        raise ArithmeticFault(f"integer overflow: {x} is outside the 32-bit range")
    return x


def _int_div(a: int, b: int) -> int:
    if b == 0:
        raise ArithmeticFault("integer division by zero")
    q = abs(a) // abs(b)            # C99: truncate toward zero
    return int32(q if (a < 0) == (b < 0) else -q)


def _int_mod(a: int, b: int) -> int:
    if b == 0:
        raise ArithmeticFault("integer remainder by zero")
    return a - b * _int_div(a, b) if not (a == INT_MIN and b == -1) else 0


def _float_div(a: float, b: float) -> float:
    if b == 0.0:
        raise ArithmeticFault("float division by zero")
    return f32(a / b)


def _float_mod(a: float, b: float) -> float:
    if b == 0.0:
        raise ArithmeticFault("float remainder by zero")
    return f32(math.fmod(a, b))


INT_OPS = {
    "+": lambda a, b: int32(a + b),
    "-": lambda a, b: int32(a - b),
    "*": lambda a, b: int32(a * b),
    "/": _int_div,
    "%": _int_mod,
}
FLOAT_OPS = {
    "+": lambda a, b: f32(a + b),
    "-": lambda a, b: f32(a - b),
    "*": lambda a, b: f32(a * b),
    "/": _float_div,
    "%": _float_mod,
}
COMPARE = {
    "=": lambda a, b: a == b,
    "!=": lambda a, b: a != b,
    "<": lambda a, b: a < b,
    "<=": lambda a, b: a <= b,
    ">": lambda a, b: a > b,
    ">=": lambda a, b: a >= b,
}


def arith(op: str, a, b):
    """Apply an arithmetic operator; the operand types pick int32 or binary32."""
    if isinstance(a, float) or isinstance(b, float):
        return FLOAT_OPS[op](float(a), float(b))
    return INT_OPS[op](a, b)


def negate(a):
    return f32(-a) if isinstance(a, float) else int32(-a)


# ------------------------------------------------------------------ printing

def format_float(x: float) -> str:
    """The shortest decimal that reads back as the same binary32 value."""
    if not math.isfinite(x):        # never produced by verified code; printed safely anyway
        return "nan" if x != x else ("inf" if x > 0 else "-inf")
    if x == int(x) and abs(x) < 1e7:
        return f"{int(x)}.0"
    for digits in range(1, 10):
        text = f"{x:.{digits}g}"
        try:
            if _F32.unpack(_F32.pack(float(text)))[0] == x:
                break
        except OverflowError:
            continue
    if "e" not in text and "." not in text:
        text += ".0"
    return text


def format_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, Text):
        escaped = v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n").replace("\t", "\\t")
        return f'"{escaped}"'
    if isinstance(v, float):
        return format_float(v)
    return str(v)


def format_fact(name: str, args, persistent: bool = False) -> str:
    return ("!" if persistent else "") + f"{name}({', '.join(format_value(a) for a in args)})"


# ------------------------------------------------------------------ PRNG

class Prng:
    """SplitMix64: tiny, specified bit for bit, easy to port to the C VM."""

    __slots__ = ("state",)

    def __init__(self, seed: int) -> None:
        self.state = seed & MASK64

    def next64(self) -> int:
        self.state = (self.state + 0x9E3779B97F4A7C15) & MASK64
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
        return z ^ (z >> 31)

    def below(self, n: int) -> int:
        """Uniform in [0, n) (Lemire's multiply-shift; bias below 2^-40 for n < 2^24)."""
        return (self.next64() * n) >> 64


def robot_seed(seed: int, index: int) -> int:
    """The PRNG seed of the index-th robot (from 0) of a fleet run with `seed`."""
    return Prng((seed & MASK64) ^ ((index + 1) * 0xD1B54A32D192ED03 & MASK64)).next64()
