"""Deep nesting (issue #11, C2): the parser refuses a statement nested past
the documented limits with a coded error, so that the checker, the
lowering, the formatter and the language server, which walk the AST
recursively, never overflow; at the limit everything still works."""

from __future__ import annotations

import sys

import pytest

from rmr.codegen.driver import compile_source
from rmr.codegen.verify import verify
from rmr.parser.formatter import format_source
from rmr.parser.parse import MAX_EXPR_NESTING
from rmr.typecheck import check_source
from tests.fuzz import cli

SUM_988 = "n(R, 1).\nn(R, X), Y = X" + " + 1" * 988 + " -o m(R, Y).\n"
NOT_989 = "b(R, true).\nb(R, X), " + "not " * 989 + "X -o c(R).\n"


@pytest.mark.parametrize("text", [SUM_988, NOT_989], ids=["988 terms", "989 not"])
def test_the_reproducers_are_E011_not_a_crash(tmp_path, text):
    src = tmp_path / "deep.rmr"
    src.write_text(text)
    for prog, args in (("rmrc", ["check", str(src)]), ("rmrc", ["compile", str(src)]),
                       ("rmr", ["run", str(src), "--robots", "1"]), ("rmrc", ["fmt", str(src)])):
        r = cli(prog, args)
        assert r.exit_code == 1, r.output
    r = cli("rmrc", ["check", str(src)])
    assert "E011" in r.codes and "deep.rmr:2:" in r.output


def _at_depth(shape: str, n: int) -> str:
    if shape == "left":
        return "n(R, 1).\nn(R, X), Y = X" + " + 1" * n + ", Y > 0 -o m(R, Y).\n?m(r1, 0).\n"
    if shape == "not":
        return "b(R, true).\nb(R, X), " + "not " * n + "X -o c(R).\n?c(r1).\n"
    return "n(R, 1).\nn(R, X), Y = " + "1 + (" * n + "X" + ")" * n + ", Y > 0 -o m(R, Y).\n?m(r1, 0).\n"


@pytest.mark.parametrize("shape", ["left", "not", "right"])
def test_at_the_limit_every_stage_works_with_little_stack(shape):
    """A statement exactly at the limit checks, compiles and formats, even
    with the recursion limit lowered to 400 frames (the walks take about one
    frame per level)."""
    n = {"left": MAX_EXPR_NESTING - 1, "not": MAX_EXPR_NESTING, "right": 40}[shape]   # `Y = ` is one
    text = _at_depth(shape, n)
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(400, n + 200))
    try:
        checked = check_source(text)
        c = compile_source(text)
        formatted = format_source(text)
    finally:
        sys.setrecursionlimit(old)
    assert checked.ok, checked.diagnostics
    assert c.ok and verify(c.bytecode) is None
    assert format_source(formatted) == formatted


def test_one_past_the_limit_is_E011():
    codes = {d.code for d in check_source(_at_depth("left", MAX_EXPR_NESTING)).diagnostics}
    assert "E011" in codes
    codes = {d.code for d in check_source(_at_depth("not", MAX_EXPR_NESTING + 1)).diagnostics}
    assert "E011" in codes


def test_a_deep_statement_does_not_hide_the_others():
    text = SUM_988 + "n(R, X), Y = X + zz -o m(R, Y).\n"
    codes = [d.code for d in check_source(text).diagnostics if d.is_error]
    assert codes.count("E011") == 1 and "E049" in codes
