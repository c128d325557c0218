"""Guards and head arithmetic: int32 and IEEE binary32, as a C VM computes them."""

from __future__ import annotations

import struct

from hypothesis import given, strategies as st

from rmr.vm.values import INT_MAX, INT_MIN, ArithmeticFault, arith, f32, format_float
from tests.vm.support import run


def c_float(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def final(text, robot="r1"):
    result = run(text, robots=1)
    assert not result.faults, result.faults
    return result.robot(robot).facts


def test_binary32_rounding_in_guards_and_heads():
    facts = final("x(R, 0.1).\nx(R, X), Y = X * 3.0, Z = Y / 7.0 -o y(R, Y, Z).\n")
    y = c_float(c_float(0.1) * 3.0)
    z = c_float(y / 7.0)
    assert facts == [f"y(r1, {format_float(y)}, {format_float(z)})"]
    assert format_float(y) == "0.3"           # binary32 0.3 prints shortest, not 0.30000001192


def test_integer_division_truncates_toward_zero_like_c():
    assert final("n(R, -7).\nn(R, A), Q = A / 2, M = A % 2 -o r(R, Q, M).\n") == ["r(r1, -3, -1)"]


def test_comparisons_select_matches():
    facts = final("v(R, 1). v(R, 5). v(R, 9).\nv(R, X), X > 2, X <= 9 -o big(R, X).\n")
    assert sorted(facts) == ["big(r1, 5)", "big(r1, 9)", "v(r1, 1)"]


def test_strings_and_booleans_print_in_rmr_syntax():
    facts = final('greet(R, "hi \\"there\\"", true).\n')
    assert facts == ['greet(r1, "hi \\"there\\"", true)']


@given(st.integers(INT_MIN, INT_MAX), st.integers(INT_MIN, INT_MAX),
       st.sampled_from(["+", "-", "*", "/", "%"]))
def test_int_ops_are_exact_or_fault(a, b, op):
    try:
        got = arith(op, a, b)
    except ArithmeticFault:
        if op in "/%":
            assert b == 0 or (a == INT_MIN and b == -1 and op == "/")
        else:
            exact = {"+": a + b, "-": a - b, "*": a * b}[op]
            assert not INT_MIN <= exact <= INT_MAX
        return
    assert INT_MIN <= got <= INT_MAX
    if op in "+-*":
        assert got == {"+": a + b, "-": a - b, "*": a * b}[op]
    elif op == "/":
        assert got == int(a / b) if abs(a) < 2**52 else True
        assert got * b + arith("%", a, b) == a


floats32 = st.floats(width=32, allow_nan=False, allow_infinity=False)


@given(floats32, floats32, st.sampled_from(["+", "-", "*"]))
def test_float_ops_round_once_to_binary32(a, b, op):
    exact = {"+": a + b, "-": a - b, "*": a * b}[op]
    try:
        got = arith(op, a, b)
    except ArithmeticFault:
        return
    assert got == c_float(exact) and got == f32(got)


@given(floats32)
def test_printed_floats_read_back_as_the_same_binary32(x):
    assert c_float(float(format_float(x))) == x
