"""Whatever checks clean compiles (issue #11, C3): the checker enforces the
bytecode's limits, so `rmrc compile` never emits bytecode its verifier
refuses. The reproducers exactly, then a property over programs built to
sit on both sides of every limit."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from rmr.codegen import format as fmt
from rmr.codegen.driver import compile_source
from rmr.codegen.verify import verify
from rmr.typecheck import check_source, limits
from tests.codegen.programs import programs
from tests.fuzz import cli


def nested_sum(n: int) -> str:
    return "(X + " * n + "1" + ")" * n


def test_limits_restate_the_format():
    assert (limits.MAX_STACK, limits.MAX_REGS, limits.MAX_ARITY, limits.MAX_INDEX16) == \
        (fmt.MAX_STACK, fmt.MAX_REGS, fmt.MAX_ARITY, fmt.MAX_INDEX16)
    from rmr.parser.parse import MAX_COMP_NESTING
    assert MAX_COMP_NESTING == fmt.MAX_COMP_DEPTH


def _codes(text):
    return [d.code for d in check_source(text).diagnostics if d.is_error]


def test_47_nested_sums_in_a_head_is_E012(tmp_path):
    src = tmp_path / "p.rmr"
    src.write_text("n(R, 1).\nn(R, X) -o m(R, " + nested_sum(47) + ").\n")
    check = cli("rmrc", ["check", str(src)])
    assert check.exit_code == 1 and "E012" in check.codes
    assert "p.rmr:2:" in check.output
    compiled = cli("rmrc", ["compile", str(src)])
    assert compiled.exit_code == 1 and "E012" in compiled.codes
    assert not (tmp_path / "p.rmrb").exists()
    run = cli("rmr", ["run", str(src), "--robots", "1"])
    assert run.exit_code == 1 and "E012" in run.codes and "E108" not in run.codes


def test_46_nested_sums_compile_and_verify():
    c = compile_source("n(R, 1).\nn(R, X) -o m(R, " + nested_sum(46) + ").\n?m(r1, 0).\n")
    assert c.ok and verify(c.bytecode) is None


def _comprehensions(n: int) -> str:
    return ("p(R, 1).\n!q(R, a).\np(R, X) -o " + "".join(
        "{S%d | !q(R, S%d) | " % (i, i) for i in range(n)) + "t(R, S0)" + "}" * n + ".\n?t(r1, a).\n")


def test_9_nested_comprehensions_is_E013(tmp_path):
    src = tmp_path / "p.rmr"
    src.write_text(_comprehensions(9))
    check = cli("rmrc", ["check", str(src)])
    assert check.exit_code == 1 and "E013" in check.codes
    compiled = cli("rmrc", ["compile", str(src)])
    assert compiled.exit_code == 1 and "E013" in compiled.codes


def test_8_nested_comprehensions_compile_and_verify():
    c = compile_source(_comprehensions(8))
    assert c.ok, c.diagnostics
    assert verify(c.bytecode) is None


def test_arity_33_is_E014_and_32_compiles():
    assert "E014" in _codes("f(R" + ", 1" * 32 + ").\n")
    c = compile_source("f(R" + ", 1" * 31 + ").\n?f(r1" + ", 1" * 31 + ").\n")
    assert c.ok and verify(c.bytecode) is None


def test_too_many_registers_is_E015():
    body = ", ".join(f"p(R, X{i})" for i in range(260))
    assert "E015" in _codes(f"p(R, 1).\n{body} -o q(R).\n")


def test_shipping_more_than_31_values_is_E014():
    args = ", ".join(f"X{i}" for i in range(32))
    text = (f"!link(R, S) :- !link(R, S).\nw(S, {', '.join('1' for _ in range(32))}).\n"
            f"!link(R, S), w(S, {args}) -o got(R).\n")
    assert "E014" in _codes(text)


def test_a_deadline_beyond_32_bit_milliseconds_is_E018_and_a_tiny_one_E051():
    base = "type action beep(robot).\n!on(R).\n!on(R) -o done(R).\n"
    assert "E018" in _codes(base + "assert(!on(R), done(R), 5000000, beep(R)).\n")
    assert "E051" in _codes(base + "assert(!on(R), done(R), 0.0001, beep(R)).\n")


# ---------------------------------------------------------------- the property

@st.composite
def exprs(draw, depth: int):
    """An int expression over X of about `depth` levels, of any shape."""
    if depth <= 0:
        return draw(st.sampled_from(["X", "1", "-2", "(-X)"]))
    op = draw(st.sampled_from(["+", "-", "*"]))
    left_depth = draw(st.integers(0, depth - 1))
    right_depth = depth - 1 if left_depth < depth - 1 and draw(st.booleans()) else draw(st.integers(0, depth - 1))
    left = draw(exprs(left_depth))
    right = draw(exprs(right_depth))
    return f"({left} {op} {right})" if draw(st.booleans()) else f"{left} {op} ({right})"


@st.composite
def limit_programs(draw):
    arity = draw(st.integers(1, 4))
    args = [draw(exprs(draw(st.sampled_from([0, 3, 20, 44, 46, 47, 48, 50])))) for _ in range(arity)]
    guard = draw(exprs(draw(st.sampled_from([0, 10, 46, 47, 48]))))
    comps = draw(st.sampled_from([0, 1, 7, 8, 9]))
    head = f"m(R, {', '.join(args)})"
    for i in range(comps):
        head = "{S%d | !q(R, S%d) | %s}" % (i, i, head)
    return (f"n(R, 1).\n!q(R, a).\nn(R, X), Y = {guard}, Y > 0 -o {head}.\n"
            f"?m(r1{', 0' * arity}).\n")


def _checks_clean_compiles(text: str):
    checked = check_source(text, "prop.rmr")
    if not checked.ok:
        return False
    c = compile_source(text, "prop.rmr")
    assert c.ok, [(d.code, d.message) for d in c.diagnostics if d.is_error]
    assert verify(c.bytecode) is None
    return True


@settings(max_examples=60, deadline=None)
@given(limit_programs())
def test_near_the_limits_what_checks_clean_compiles_and_verifies(text):
    _checks_clean_compiles(text)


@settings(max_examples=40, deadline=None)
@given(programs())
def test_generated_programs_that_check_clean_compile_and_verify(text):
    _checks_clean_compiles(text)


def test_the_property_sees_both_sides():
    """The near-limit programs are not all refused (nor all accepted)."""
    ok = _checks_clean_compiles("n(R, 1).\nn(R, X) -o m(R, " + nested_sum(46) + ").\n?m(r1, 0).\n")
    refused = _checks_clean_compiles("n(R, 1).\nn(R, X) -o m(R, " + nested_sum(47) + ").\n?m(r1, 0).\n")
    assert ok and not refused


def test_a_link_too_wide_to_send_on_is_E014():
    """A home-owned link is copied to the other robot with one more argument."""
    pad = ", ".join(f"P{i}" for i in range(30))
    text = (f"!edge(r1, r2, {', '.join('1' for _ in range(30))}).\n!far(r2, 1).\n"
            f"!edge(A, B, {pad}), !far(B, N) -o got(A, N).\n")
    assert "E014" in _codes(text)
    narrow = ("!edge(r1, r2, 1).\n!far(r2, 1).\n!edge(A, B, _), !far(B, N) -o got(A, N).\n"
              "?got(r1, 1).\n")
    assert _checks_clean_compiles(narrow)
