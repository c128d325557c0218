"""Large inputs (issue #11, H4): the parser streams tokens a chunk of whole
statements at a time, which changes no result; statements and programs have
size limits with codes, so memory stays bounded (bench/bench_bigfile.py
measures time and memory per statement)."""

from __future__ import annotations

from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from rmr.parser import parse
from rmr.parser.parse import MAX_FILE_BYTES, MAX_STATEMENT_TOKENS
from rmr.typecheck import check_file
from tests.fuzz import cli

SAMPLES = sorted((Path(__file__).parents[2] / "samples").glob("*.rmr"))
PIECES = st.sampled_from(["p(R).", "q(R -o r(R).", "x(R) -o", " .", "\n", "\r", "\"ab", "€",
                          "// c\n", "/* b */", "p(R), X = 1 + 2 -o s(R, X).", "type t(robot)."]
                         + [p.read_text() for p in SAMPLES[:3]])


def _shape(text):
    program, diags = parse(text, "c.rmr")
    return program.statements, [(d.code, d.span, d.message) for d in diags], program.comments


def _with_chunks(n, text):
    import importlib
    mod = importlib.import_module("rmr.parser.parse")
    old = mod.CHUNK_TOKENS
    mod.CHUNK_TOKENS = n
    try:
        return _shape(text)
    finally:
        mod.CHUNK_TOKENS = old


@settings(max_examples=40, deadline=None)
@given(st.lists(PIECES, max_size=30).map("".join))
def test_chunking_changes_nothing(text):
    assert _with_chunks(1, text) == _with_chunks(10**9, text)     # a chunk per statement vs one


def test_a_statement_of_too_many_tokens_is_E019_and_the_rest_is_parsed():
    text = "p(R" + ", 1" * (MAX_STATEMENT_TOKENS // 2 + 10) + ").\nq(R).\nq(R -o\n"
    program, diags = parse(text)
    assert [d.code for d in diags][:1] == ["E019"]
    assert [s.atom.name for s in program.statements] == ["q"]
    assert "E004" in [d.code for d in diags] or "E007" in [d.code for d in diags]


def test_the_2m_facts_file_is_refused_at_once(tmp_path):
    """The reproducer: 12 MB of 2 M facts, over the 2 MiB limit: E006."""
    big = tmp_path / "big.rmr"
    big.write_bytes(b"p(R).\n" * 2_000_000)
    r = cli("rmrc", ["check", str(big)])
    assert r.exit_code == 1 and r.codes == {"E006"}


def test_includes_count_towards_the_limit(tmp_path):
    half = b"p(R).\n" * (MAX_FILE_BYTES // 6 // 2 + 1000)
    (tmp_path / "a.rmr").write_bytes(half)
    (tmp_path / "b.rmr").write_bytes(half)
    main = tmp_path / "main.rmr"
    main.write_text('include "a.rmr".\ninclude "b.rmr".\n')
    codes = [(d.code, d.span.line) for d in check_file(str(main)).diagnostics if d.is_error]
    assert codes == [("E006", 2)]


def test_a_long_line_excerpt_is_a_window_around_the_caret(tmp_path):
    src = tmp_path / "long.rmr"
    src.write_text("p(R, " + "1, " * 5000 + "zz(.\n")
    r = cli("rmrc", ["check", str(src)])
    lines = r.output.splitlines()
    text, caret = lines[1], lines[2]
    assert len(text) < 200 and "…" in text
    assert text[caret.index("^")] == "("


def test_past_200_syntax_errors_bad_statements_are_only_skipped():
    from rmr.parser.parse import MAX_SYNTAX_ERRORS
    text = "q(R -o r(R).\n" * 1000 + "p(R).\n"
    program, diags = parse(text)
    e004 = [d for d in diags if d.code == "E004"]
    assert len(e004) == MAX_SYNTAX_ERRORS + 1
    assert "more than 200 syntax errors" in e004[-1].message and e004[-1].span.line == 201
    assert [s.atom.name for s in program.statements] == ["p"]       # good statements still parse
