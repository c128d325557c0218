"""The parser's fast path is invisible: for any text, `parse` (lark's parse
table driven by `_fast_run`, falling back to the interactive parser at the
first statement with an error) and `parse_reference` (the interactive
parser for every statement) give equal ASTs and equal diagnostics.

Inputs: random token streams (every terminal, keywords and literals that
overflow, lexical errors, line breaks that matter for a missing `.`),
random grammar-shaped programs, and token-level mutations of valid
programs (samples, test programs, the benchmark's generated program)."""

from __future__ import annotations

import sys
from pathlib import Path

from hypothesis import given
from hypothesis import strategies as st

from rmr.parser.parse import _CTX, _Ctx, _fast_run, decode_source, lex, parse, parse_reference

ROOT = Path(__file__).parents[2]
sys.path.insert(0, str(ROOT / "bench"))
from generated import generate  # noqa: E402  (bench/generated.py)

FILES = sorted((ROOT / "samples").glob("*.rmr")) + sorted((ROOT / "tests" / "programs").rglob("*.rmr"))
SOURCES = [text for p in FILES if (text := decode_source(p.read_bytes(), str(p))[0]) is not None]
SOURCES.append(generate(60))


def same(text: str, file: str = "<fast>"):
    fast, fast_diags = parse(text, file)
    ref, ref_diags = parse_reference(text, file)
    assert fast == ref
    assert fast_diags == ref_diags
    # Equal and alike: the same node types and containers, not merely equal values.
    assert repr(fast) == repr(ref)
    assert repr(fast_diags) == repr(ref_diags)
    return fast, fast_diags


# -------------------------------------------------------------- token streams

WORDS = ["include", "type", "action", "ensures", "assert", "true", "false", "and", "or",
         "not", "p", "q", "location", "moveto", "robot", "int", "r1", "s", "R", "N", "M",
         "_", "Robot", "0", "7", "99999999999", "2147483648", "1.5", "2e3", "1e999",
         '"a"', '"x\\n"', ".", ",", "(", ")", "{", "}", "|", "!", "?", "-o", ":-", "=",
         "!=", "<", "<=", ">", ">=", "+", "-", "*", "/", "%"]
NOISE = ["€", '"open', "/* c */", "// c\n", "/*"]
SEP = st.sampled_from([" ", " ", " ", "\n", "\n  ", ""])


@st.composite
def token_stream(draw):
    words = draw(st.lists(st.sampled_from(WORDS * 4 + NOISE), max_size=60))
    out = []
    for w in words:
        out.append(w)
        out.append(draw(SEP))
    return "".join(out)


@given(token_stream())
def test_random_token_streams(text):
    same(text)


# -------------------------------------------------------------- grammar-shaped programs

NAMES = st.sampled_from(["p", "q", "location", "edge", "moveto", "beep", "Loc"])
VARS = st.sampled_from(["R", "N", "M", "_", "A", "b"])
LITS = st.sampled_from(["0", "3", "2147483648", "99999999999", "1.5", "1e999", '"s"',
                        "true", "false", "t", "middle"])
OPS = st.sampled_from(["+", "-", "*", "/", "%", "=", "!=", "<", "<=", ">", ">=", "and", "or"])


def exprs():
    leaf = st.one_of(VARS, LITS)
    return st.recursive(leaf, lambda e: st.one_of(
        st.tuples(e, OPS, e).map(" ".join),
        e.map(lambda x: f"({x})"),
        e.map(lambda x: f"-{x}"),
        e.map(lambda x: f"not {x}")), max_leaves=6)


@st.composite
def atom(draw):
    args = draw(st.lists(exprs(), max_size=3))
    return f"{draw(NAMES)}({', '.join(args)})"


@st.composite
def body_item(draw):
    k = draw(st.integers(0, 2))
    return draw(atom()) if k == 0 else ("!" + draw(atom()) if k == 1 else draw(exprs()))


@st.composite
def head_item(draw):
    k = draw(st.integers(0, 2))
    if k == 2:
        cvars = draw(st.lists(st.one_of(VARS, NAMES), min_size=1, max_size=2))
        body = draw(st.lists(body_item(), min_size=1, max_size=2))
        head = draw(st.lists(atom(), min_size=1, max_size=2))
        return f"{{{', '.join(cvars)} | {', '.join(body)} | {', '.join(head)}}}"
    return draw(atom()) if k == 0 else "!" + draw(atom())


@st.composite
def statement(draw):
    k = draw(st.integers(0, 5))
    if k == 0:
        params = draw(st.lists(st.one_of(NAMES, VARS, st.tuples(NAMES, VARS).map(" ".join),
                                         st.tuples(NAMES, NAMES).map(" ".join)), max_size=3))
        ens = draw(st.lists(atom(), max_size=2))
        kw = draw(st.sampled_from(["", "action "]))
        tail = f" ensures {', '.join(ens)}" if ens else ""
        return f"type {kw}{draw(NAMES)}({', '.join(params)}){tail}."
    if k == 1:
        return f"?{draw(atom())}."
    if k == 2:
        args = [draw(st.one_of(atom(), atom().map(lambda a: "!" + a), exprs())) for _ in range(4)]
        return f"assert({', '.join(args)})."
    if k == 3:
        return f'include "{draw(NAMES)}.rmr".'
    body = draw(st.lists(body_item(), min_size=1, max_size=3))
    if k == 4:
        return f"{', '.join(body)}."
    head = draw(st.lists(head_item(), min_size=1, max_size=3))
    return f"{', '.join(body)} {draw(st.sampled_from(['-o', ':-']))} {', '.join(head)}."


@given(st.lists(statement(), max_size=6), st.sampled_from([" ", "\n"]))
def test_random_programs(stmts, sep):
    same(sep.join(stmts))


# -------------------------------------------------------------- mutated valid programs

@st.composite
def mutated(draw):
    tokens = [t.value for t in lex(draw(st.sampled_from(SOURCES))).tokens]
    for _ in range(draw(st.integers(1, 4))):
        if not tokens:
            break
        i = draw(st.integers(0, len(tokens) - 1))
        op = draw(st.sampled_from(["delete", "duplicate", "swap", "replace", "newline"]))
        if op == "delete":
            del tokens[i]
        elif op == "duplicate":
            tokens.insert(i, tokens[i])
        elif op == "swap":
            j = draw(st.integers(0, len(tokens) - 1))
            tokens[i], tokens[j] = tokens[j], tokens[i]
        elif op == "replace":
            tokens[i] = draw(st.sampled_from(WORDS + NOISE))
        else:
            tokens[i] = tokens[i] + "\n"
    return " ".join(tokens)


@given(mutated())
def test_mutated_programs(text):
    same(text)


@given(st.text(max_size=200))
def test_arbitrary_text(text):
    same(text)


def test_every_sample_and_test_program():
    for src in SOURCES:
        same(src)
        same(" ".join(t.value for t in lex(src).tokens))


# -------------------------------------------------------------- the fast path is taken

def _run(text: str):
    tokens = lex(text).tokens
    diags, out = [], []
    token = _CTX.set(_Ctx("<fast>", diags))
    try:
        stop = _fast_run(tokens, 0, len(tokens), diags, out)
    finally:
        _CTX.reset(token)
    return tokens, stop, diags, out


def test_valid_programs_never_fall_back():
    text = generate(200)
    tokens, stop, diags, out = _run(text)
    assert stop == len(tokens) and not diags
    assert tuple(out) == parse_reference(text, "<fast>")[0].statements


def test_fallback_starts_at_the_failing_statement_and_undoes_its_diagnostics():
    # The second statement's callbacks report E010 before its syntax error.
    text = "p(R, 1).\nq(R, 99999999999) r(R).\nz(R)."
    tokens, stop, diags, out = _run(text)
    assert [t.value for t in tokens[stop:stop + 2]] == ["q", "("]
    assert len(out) == 1 and diags == []
    same(text)
