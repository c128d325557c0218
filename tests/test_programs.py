"""The feature-folder runner: every program under tests/programs/ states the
diagnostics it must produce, clox style, in comments:

    // expect: E045 at 3:14
    // expect: E021 at _other.rmr:1:9

(code, optionally the included file it is reported in, line and column of
the primary span). A program without any
`expect:` line must check clean. Files named `_*.rmr` are only included by
others. Binary fixtures state their expectations in a sidecar `NAME.expect`.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from rmr.diagnostics import CODES
from rmr.typecheck import check_file

ROOT = Path(__file__).parent / "programs"
EXPECT = re.compile(r"//\s*expect:\s*([EW]\d{3})\s+at\s+(?:([\w.-]+\.rmr):)?(\d+):(\d+)")
# Codes whose trigger cannot be a checked-in program, and the test that covers each.
NOT_A_PROGRAM = {"E006": "tests/frontend/test_inputs.py::test_huge_file",
                 "E019": "tests/frontend/test_bigfile.py::test_a_statement_of_too_many_tokens_is_E019_and_the_rest_is_parsed"}
PROGRAMS = sorted(p for p in ROOT.rglob("*.rmr") if not p.name.startswith("_"))


def expectations(path: Path) -> list[tuple[str, int, int]]:
    sidecar = path.with_suffix(".expect")
    text = sidecar.read_text() if sidecar.exists() else path.read_bytes().decode("utf-8", "replace")
    return sorted((c, f or path.name, int(l), int(col)) for c, f, l, col in EXPECT.findall(text))


def produced(path: Path) -> list[tuple[str, str, int, int]]:
    program = check_file(str(path))
    return sorted((d.code, Path(d.span.file).name, d.span.line, d.span.col)
                  for d in program.diagnostics if Path(d.span.file).parent == path.parent)


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: str(p.relative_to(ROOT)))
def test_program(path):
    assert produced(path) == expectations(path)


def test_every_front_end_code_has_a_program():
    """Each E0xx/W0xx code of the registry is exercised by some program."""
    seen = {code for p in PROGRAMS for code, *_ in expectations(p)}
    front_end = {c for c in CODES if re.fullmatch(r"[EW]0\d\d", c)}
    assert front_end - seen == set(NOT_A_PROGRAM)


def test_every_registered_code_is_tested():
    """No code sits in the registry untested: each appears in some test."""
    tests = Path(__file__).parent
    corpus = "".join(p.read_text(errors="replace") for p in tests.rglob("*")
                     if p.is_file() and p.suffix in (".py", ".rmr", ".expect", ".disasm", ".txt"))
    missing = [c for c in CODES if c not in corpus]
    assert missing == []
