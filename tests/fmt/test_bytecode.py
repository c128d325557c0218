"""Formatting never changes the compiled bytecode (without the debug
section, whose source spans move with the layout by design)."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rmr.codegen.driver import compile_source
from rmr.parser.formatter import format_source
from rmr.parser.parse import lex
from tests.fmt.programs import gap

ROOT = Path(__file__).resolve().parents[2]
COMPILABLE = [p for p in sorted([*ROOT.glob("samples/*.rmr"), *ROOT.glob("tests/lsp/fixtures/*.rmr")])
              if compile_source(p.read_text(), str(p), debug=False).ok]


def bytecode(text: str, file: str) -> bytes:
    compiled = compile_source(text, file, debug=False)
    assert compiled.ok, compiled.diagnostics
    return compiled.bytecode


def test_there_are_compilable_programs():
    assert len(COMPILABLE) >= 5


@pytest.mark.parametrize("path", COMPILABLE, ids=lambda p: p.name)
def test_formatting_keeps_the_bytecode(path):
    src = path.read_text()
    assert bytecode(format_source(src, str(path)), str(path)) == bytecode(src, str(path))


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.sampled_from(COMPILABLE), st.data())
def test_formatting_a_random_layout_keeps_the_bytecode(path, data):
    src = path.read_text()
    tokens = lex(src).tokens
    relaid = "".join(t.value + data.draw(gap()) for t in tokens)
    formatted = format_source(relaid, str(path))
    assert bytecode(formatted, str(path)) == bytecode(src, str(path))
    assert format_source(formatted, str(path)) == formatted
