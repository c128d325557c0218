"""The front end never raises: for any text, and for token-level mutations of
the samples, it returns diagnostics whose codes are registered and whose
spans lie inside the text."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rmr.diagnostics import CODES
from rmr.parser import lex
from rmr.typecheck import check_source

SAMPLES = sorted((Path(__file__).parents[2] / "samples").glob("*.rmr"))
SOURCES = [p.read_text() for p in SAMPLES]
ALPHABET = st.sampled_from(list("abcRST_XYZ(){}|,.!?-o:=<>+*/%\"' \n\t019") +
                           ["-o", ":-", "type ", "action ", "assert(", "include ", "/*", "*/",
                            "//", "ensures ", "€", "\x00", "\ud7ff"])


def well_formed(text: str, file: str = "<fuzz>"):
    program = check_source(text, file)
    n = len(text)
    for d in program.diagnostics:
        assert d.code in CODES
        if d.span.file == file:
            assert 1 <= d.span.line and 1 <= d.span.col
            assert 0 <= d.span.start <= d.span.end <= n
    return program


@given(st.text(max_size=300))
def test_arbitrary_text(text):
    well_formed(text)


@given(st.lists(ALPHABET, max_size=80).map("".join))
def test_rmr_flavoured_text(text):
    well_formed(text)


def _tokens(src: str) -> list[str]:
    return [t.value for t in lex(src).tokens]


@st.composite
def mutated_sample(draw):
    tokens = _tokens(draw(st.sampled_from(SOURCES)))
    for _ in range(draw(st.integers(1, 4))):
        if not tokens:
            break
        i = draw(st.integers(0, len(tokens) - 1))
        op = draw(st.sampled_from(["delete", "duplicate", "swap"]))
        if op == "delete":
            del tokens[i]
        elif op == "duplicate":
            tokens.insert(i, tokens[i])
        else:
            j = draw(st.integers(0, len(tokens) - 1))
            tokens[i], tokens[j] = tokens[j], tokens[i]
    return " ".join(tokens)


@given(mutated_sample())
def test_mutated_samples(text):
    well_formed(text)


def test_samples_roundtrip_through_tokens():
    # The mutation strategy's starting point: re-joined tokens still check.
    for src in SOURCES:
        program = well_formed(" ".join(_tokens(src)))
        assert program.ok


@pytest.mark.fuzz
@settings(max_examples=20000)
@given(mutated_sample())
def test_mutated_samples_long(text):
    well_formed(text)
