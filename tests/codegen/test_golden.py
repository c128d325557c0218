"""Golden disassembly: the disassembler is the oracle for codegen (clox, Lua).

Each sample and each feature-folder program that compiles has its
disassembly checked in under golden/. `RMR_UPDATE_GOLDEN=1` rewrites them.
"""

from __future__ import annotations

import pytest

from rmr.codegen.decode import decode
from rmr.codegen.disasm import disassemble
from rmr.codegen.encode import encode
from tests.codegen.support import ROOT, UPDATE, compile_rel, corpus

GOLDEN = ROOT / "tests" / "codegen" / "golden"
PROGRAMS = corpus()


def golden_path(path):
    r = path.resolve().relative_to(ROOT)
    if r.parts[:2] == ("tests", "programs"):
        parts = r.parts[2:]
    elif r.parts[0] == "tests":
        parts = r.parts[1:]
    else:
        parts = r.parts
    return GOLDEN.joinpath(*parts).with_suffix(".disasm")


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: str(p.relative_to(ROOT)))
def test_disassembly_matches_golden(path):
    c = compile_rel(path)
    program = decode(c.bytecode)
    assert program == c.program
    text = disassemble(program)
    target = golden_path(path)
    if UPDATE or not target.exists():
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(text)
        if not UPDATE:
            pytest.fail(f"new golden file {target.relative_to(ROOT)} written; review and commit it")
    assert text == target.read_text(), f"disassembly changed; RMR_UPDATE_GOLDEN=1 to accept"


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: str(p.relative_to(ROOT)))
def test_compile_is_deterministic_and_round_trips(path):
    a, b = compile_rel(path), compile_rel(path)
    assert a.bytecode == b.bytecode
    assert encode(decode(a.bytecode)) == a.bytecode
    stripped = compile_rel(path, debug=False)
    assert decode(stripped.bytecode) == a.program.stripped()
    assert len(stripped.bytecode) < len(a.bytecode)


def test_no_orphan_golden_files():
    expected = {golden_path(p) for p in PROGRAMS}
    assert {p for p in GOLDEN.rglob("*.disasm")} <= expected


def test_corpus_covers_samples_and_features():
    names = {str(p.relative_to(ROOT)) for p in PROGRAMS}
    assert "samples/comprehension.rmr" in names and "samples/relay.rmr" in names
    assert any(n.startswith("tests/programs/") for n in names)


def test_every_opcode_appears_in_some_golden_file():
    """The feature programs exercise the whole instruction set. MOD_F is the
    exception: the format has it, but the language's `%` is int-only (the
    IR round-trip test covers it)."""
    from rmr.codegen import format as fmt
    text = "".join(p.read_text() for p in GOLDEN.rglob("*.disasm"))
    words = set(text.split())
    assert {o.name for o in fmt.OPCODES} - words == {"MOD_F"}
