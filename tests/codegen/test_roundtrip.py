"""Laws: generated valid programs compile; decode(encode(ir)) == ir;
encode(decode(bytes)) == bytes; compiling twice gives the same bytes."""

from __future__ import annotations

import pytest
from hypothesis import given, settings

from rmr.codegen.decode import decode
from rmr.codegen.disasm import disassemble
from rmr.codegen.encode import encode
from rmr.codegen.verify import verify, verify_program
from tests.codegen.irgen import ir_programs
from tests.codegen.programs import programs
from tests.codegen.support import compiled_ok


@given(programs())
def test_generated_programs_round_trip(text):
    c = compiled_ok(text)
    assert decode(encode(c.program)) == c.program
    assert encode(decode(c.bytecode)) == c.bytecode
    assert verify(c.bytecode) is None and verify_program(c.program) is None
    assert compiled_ok(text).bytecode == c.bytecode
    stripped = compiled_ok(text, debug=False)
    assert decode(stripped.bytecode) == c.program.stripped()
    assert disassemble(decode(stripped.bytecode))


@pytest.mark.fuzz
@settings(max_examples=3000)
@given(programs())
def test_generated_programs_round_trip_long(text):
    test_generated_programs_round_trip.hypothesis.inner_test(text)


@given(ir_programs())
def test_ir_round_trips_through_bytes(program):
    data = encode(program)
    assert verify(data) is None
    assert decode(data) == program
    assert encode(decode(data)) == data
    assert disassemble(decode(data))


@pytest.mark.fuzz
@settings(max_examples=5000)
@given(ir_programs())
def test_ir_round_trips_long(program):
    test_ir_round_trips_through_bytes.hypothesis.inner_test(program)
