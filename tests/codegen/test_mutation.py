"""Robustness: mutated .rmrb files are refused cleanly (E1xx BytecodeError) or
decode to a program that passes verification; nothing raises anything else."""

from __future__ import annotations

import struct
import zlib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rmr.codegen import format as fmt
from rmr.codegen.decode import decode
from rmr.codegen.disasm import disassemble_bytes
from rmr.codegen.encode import encode
from rmr.codegen.verify import BytecodeError, verify
from tests.codegen.irgen import ir_programs
from tests.codegen.support import ROOT, compile_rel

SAMPLES = sorted((ROOT / "samples").glob("*.rmr"))
CORPUS = [c.bytecode for p in SAMPLES for c in (compile_rel(p), compile_rel(p, debug=False)) if c.ok]


def fix_crc(data: bytearray) -> bytearray:
    data[fmt.CRC_OFFSET:fmt.CRC_OFFSET + 4] = b"\0\0\0\0"
    data[fmt.CRC_OFFSET:fmt.CRC_OFFSET + 4] = struct.pack("<I", zlib.crc32(data))
    return data


@st.composite
def mutants(draw, base=None):
    data = bytearray(draw(base if base is not None else st.sampled_from(CORPUS)))
    kind = draw(st.sampled_from(("flip", "truncate", "swap", "huge", "word", "extend")))
    if kind == "flip":
        for _ in range(draw(st.integers(1, 4))):
            i = draw(st.integers(0, len(data) - 1))
            data[i] ^= 1 << draw(st.integers(0, 7))
    elif kind == "truncate":
        data = data[:draw(st.integers(0, len(data) - 1))]
    elif kind == "swap":
        a, b = draw(st.lists(st.integers(0, len(fmt.SECTIONS) - 1), min_size=2, max_size=2, unique=True))
        ea, eb = (fmt.HEADER.size + x * fmt.DIRECTORY.size for x in (a, b))
        n = fmt.DIRECTORY.size
        data[ea:ea + n], data[eb:eb + n] = data[eb:eb + n], data[ea:ea + n]
    elif kind == "huge":
        section = draw(st.integers(0, len(fmt.SECTIONS) - 1))
        at = fmt.HEADER.size + section * fmt.DIRECTORY.size + draw(st.sampled_from((0, 4, 8)))
        data[at:at + 4] = struct.pack("<I", draw(st.sampled_from((0xFFFFFFFF, 0x7FFFFFFF, 1 << 20, 65535))))
    elif kind == "word":
        i = draw(st.integers(fmt.HEADER_SIZE // 4, len(data) // 4 - 1)) * 4
        data[i:i + 4] = struct.pack("<I", draw(st.integers(0, 0xFFFFFFFF)))
    else:
        data += bytes(draw(st.integers(1, 16)))
    if draw(st.booleans()) and len(data) >= fmt.HEADER.size:
        data = fix_crc(data)          # reach past the CRC into the deeper checks
    return bytes(data)


def check_mutant(data: bytes) -> None:
    error = verify(data)
    if error is None:
        program = decode(data)
        again = encode(program)
        assert verify(again) is None and decode(again) == program
        assert disassemble_bytes(data)
    else:
        assert isinstance(error, BytecodeError)
        assert error.code.startswith("E1") and error.section and error.offset >= 0
        with pytest.raises(BytecodeError):
            decode(data)


@given(mutants())
def test_mutants_are_refused_or_valid(data):
    check_mutant(data)


@given(mutants(ir_programs().map(encode)))
def test_mutants_of_generated_ir_are_refused_or_valid(data):
    check_mutant(data)


@pytest.mark.fuzz
@settings(max_examples=20000)
@given(mutants())
def test_mutants_long(data):
    check_mutant(data)


@pytest.mark.fuzz
@settings(max_examples=5000)
@given(mutants(ir_programs().map(encode)))
def test_mutants_of_generated_ir_long(data):
    check_mutant(data)


@given(st.binary(max_size=400))
def test_random_bytes_never_crash(data):
    assert verify(data) is None or verify(data).code.startswith("E1")
    refused = verify(b"RMRB" + data)          # past the magic: still only a coded refusal
    assert refused is None or refused.code.startswith("E1")


def test_corpus_is_valid():
    assert len(CORPUS) >= 10
    assert all(verify(b) is None for b in CORPUS)
