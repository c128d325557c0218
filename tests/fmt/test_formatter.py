"""The formatter: canonical layout, meaning and comments kept, idempotent."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

from rmr.parser.formatter import WIDTH, FormatError, format_source
from rmr.parser.parse import parse
from tests.fmt.programs import programs, strip_spans

ROOT = Path(__file__).resolve().parents[2]
# A long run under `make fuzz` (RMR_FUZZ=1), a modest one otherwise.
EXAMPLES = 5000 if os.environ.get("RMR_FUZZ") == "1" else 300
def _parses(p: Path) -> bool:
    try:
        return not parse(p.read_text(encoding="utf-8"))[1]
    except UnicodeDecodeError:
        return False


SOURCES = sorted(p for p in [*ROOT.glob("samples/*.rmr"), *ROOT.glob("stdlib/*.rmr"),
                             *ROOT.glob("tests/lsp/fixtures/*.rmr"),
                             *ROOT.glob("tests/programs/**/*.rmr")] if _parses(p))


def assert_same_program(before: str, after: str, docs: bool = True):
    p1, d1 = parse(before)
    p2, d2 = parse(after)
    assert not d1 and not d2, (d1, d2)
    s1, s2 = strip_spans(p1), strip_spans(p2)
    if not docs:
        s1, s2 = _without_docs(s1), _without_docs(s2)
    assert s1 == s2
    assert [c.text for c in p1.comments] == [c.text for c in p2.comments]


def _without_docs(stmts):
    return tuple(s[:-1] + (None,) if s[0] == "TypeDecl" else s for s in stmts)


def test_canonical_spacing():
    src = ('type action moveto (robot R,area A)ensures location(R,A).\n'
           'location(R,s).\n!id( r1 , 1 ).\n? location(R , middle).\n'
           'location(R,L),L=s-o moveto (R,middle).\n'
           'count(R,N),M=(N-1)*2,X=-(N+1):-{B|edge(R,B)|ready(B,R)}.\n'
           'assert(left(R),location(R,t),10,report(R,late)).\ninclude   "x.rmr".\n')
    assert format_source(src) == (
        'type action moveto(robot R, area A) ensures location(R, A).\n'
        'location(R, s).\n!id(r1, 1).\n?location(R, middle).\n'
        'location(R, L), L = s -o moveto(R, middle).\n'
        'count(R, N), M = (N - 1) * 2, X = -(N + 1) :- {B | edge(R, B) | ready(B, R)}.\n'
        'assert(left(R), location(R, t), 10, report(R, late)).\ninclude "x.rmr".\n')


def test_parentheses_only_where_precedence_needs_them():
    src = "p(R), X = ((1 + 2) + (3 * 4)), Y = 1 - (2 - 3), Z = (not ((A and B))), W = -(-N) -o q(R).\n"
    assert format_source(src) == (
        "p(R), X = 1 + 2 + 3 * 4, Y = 1 - (2 - 3), Z = (not (A and B)), W = - -N -o q(R).\n")


def test_minus_before_constant_o_is_not_the_arrow():
    src = "p(R), X = - o -o q(R, X).\n"
    out = format_source(src)
    assert "- o -o" in out
    assert_same_program(src, out)


def test_long_rule_is_broken_one_item_per_line():
    src = ("location(R, L), !neighbor(R, B), distance(R, B, D), D < 10, L = s "
           "-o moveto(R, middle), count(R, 1), {X | edge(R, X) | ready(X, R)}.\n")
    out = format_source(src)
    assert out == ("location(R, L),\n!neighbor(R, B),\ndistance(R, B, D),\nD < 10,\nL = s\n"
                   "  -o moveto(R, middle),\n     count(R, 1),\n"
                   "     {X | edge(R, X) | ready(X, R)}.\n")
    assert all(len(line) <= WIDTH for line in out.splitlines())


def test_comments_inside_a_rule_stay_with_their_items():
    src = ("location(R, L), // where it is\n"
           "  // only from s\n"
           "  L = s /* s */\n"
           "  -o moveto(R, t). // go\n")
    out = format_source(src)
    assert out == ("location(R, L), // where it is\n"
                   "// only from s\n"
                   "L = s /* s */\n"
                   "  -o moveto(R, t). // go\n")


def test_blank_lines_collapse_and_comments_keep_their_lines():
    src = "\n\n// a\n\n\n\np(r1).   // trailing\n/* x */ /* y */\nq(r1).\n\n\n"
    assert format_source(src) == "// a\n\np(r1). // trailing\n/* x */ /* y */\nq(r1).\n"


def test_other_statements_with_inner_comments_are_kept_verbatim():
    src = "type p(robot, /* the count */ int).\n"
    assert format_source(src) == src


def test_line_comment_after_statement_does_not_become_a_doc():
    src = "p(R) -o q(R) // about q\n.\ntype q(robot).\n"
    out = format_source(src)
    assert_same_program(src, out)
    assert format_source(out) == out


def test_crlf_line_ends_become_lf():
    src = "// a\r\np(r1).  // b\r\n\r\nq(R) -o\r\n r(R).\r\n"
    assert format_source(src) == "// a\np(r1). // b\n\nq(R) -o r(R).\n"


def test_syntax_errors_refuse_formatting():
    with pytest.raises(FormatError) as e:
        format_source("p(R) -o .\nq(R\n")
    assert {d.code for d in e.value.diagnostics} >= {"E004"}


def test_empty_program():
    assert format_source("") == ""
    assert format_source("\n\n  \n") == ""
    assert format_source("// only a comment") == "// only a comment\n"


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: p.name)
def test_sources_keep_their_meaning_and_format_idempotently(path):
    src = path.read_text(encoding="utf-8")
    out = format_source(src, str(path))
    assert_same_program(src, out)
    assert format_source(out, str(path)) == out


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(programs())
def test_random_programs_keep_meaning_docs_and_comments(src):
    out = format_source(src)
    assert_same_program(src, out)
    assert format_source(out) == out


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(programs(own_lines=False))
def test_random_layouts_keep_meaning_and_comments(src):
    out = format_source(src)
    assert_same_program(src, out, docs=False)
    assert format_source(out) == out


# ------------------------------------------------------------------ the command

def rmrc(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "rmr.cli.rmrc", *args], cwd=cwd,
                          capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})


def test_fmt_rewrites_then_check_passes(tmp_path):
    f = tmp_path / "a.rmr"
    f.write_text("location(R,s).\n")
    r = rmrc("fmt", "--check", str(f))
    assert r.returncode == 1 and "would reformat" in r.stdout
    assert f.read_text() == "location(R,s).\n"
    r = rmrc("fmt", str(f))
    assert r.returncode == 0, r.stderr
    assert f.read_text() == "location(R, s).\n"
    assert rmrc("fmt", "--check", str(f)).returncode == 0


def test_fmt_reports_syntax_errors_and_leaves_the_file(tmp_path):
    f = tmp_path / "bad.rmr"
    src = "location(R, ) -o moveto(R, t).\ncount(R, 3)\nready(R, R).\n"
    f.write_text(src)
    r = rmrc("fmt", str(f))
    assert r.returncode == 1
    assert f"{f}:1:13: error[E004]" in r.stderr
    assert "error[E007]" in r.stderr
    assert "Traceback" not in r.stderr
    assert f.read_text() == src


def test_fmt_usage_and_missing_files(tmp_path):
    assert rmrc("fmt").returncode == 2
    r = rmrc("fmt", str(tmp_path / "missing.rmr"))
    assert r.returncode == 1 and "cannot read" in r.stderr and "Traceback" not in r.stderr
    b = tmp_path / "bin.rmr"
    b.write_bytes(b"\x00\x01")
    r = rmrc("fmt", str(b))
    assert r.returncode == 1 and "E005" in r.stderr
