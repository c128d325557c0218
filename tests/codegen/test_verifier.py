"""The verifier refuses each kind of bad file with its code, section and byte
offset (wasm-style assert_malformed / assert_invalid cases)."""

from __future__ import annotations

import struct

import pytest

from rmr.codegen import format as fmt
from rmr.codegen.decode import decode
from rmr.codegen.verify import BytecodeError, verify
from tests.codegen.support import compiled_ok
from tests.codegen.test_mutation import fix_crc

SOURCE = """
type action beep(robot).
count(R, 3).
?done(R).
count(R, N), N > 0, M = N - 1 -o count(R, M).
count(R, 0) -o !done(R), beep(R).
assert(count(R, N), !done(R), 2, beep(R)).
"""
GOOD = compiled_ok(SOURCE).bytecode


def section(data: bytes, name: str) -> tuple[int, int, int]:
    s = fmt.SECTION[name]
    return fmt.DIRECTORY.unpack_from(data, fmt.HEADER.size + s.id * fmt.DIRECTORY.size)


def patch(data: bytes, at: int, fmt_: str, value: int, crc: bool = True) -> bytes:
    out = bytearray(data)
    struct.pack_into(fmt_, out, at, value)
    return bytes(fix_crc(out) if crc else out)


def refused(data: bytes) -> BytecodeError:
    e = verify(data)
    assert e is not None, "the verifier accepted a bad file"
    with pytest.raises(BytecodeError):
        decode(data)
    return e


def rule_row(data: bytes, i: int = 0) -> tuple[int, tuple]:
    off, _, _ = section(data, "RULES")
    at = off + i * fmt.SECTION["RULES"].row_size
    return at, fmt.SECTION["RULES"].struct.unpack_from(data, at)


def body_word(data: bytes, rule: int, k: int) -> int:
    """File offset of word k of a rule's body."""
    _, row = rule_row(data, rule)
    code_off, _, _ = section(data, "CODE")
    return code_off + 4 * (row[6] + k)


def test_good_file_verifies():
    assert verify(GOOD) is None


def test_E100_magic():
    e = refused(b"ELF\x7f" + GOOD[4:])
    assert (e.code, e.section, e.offset) == ("E100", "HEADER", 0)


def test_E101_version():
    e = refused(patch(GOOD, 4, "<H", fmt.VERSION + 1))
    assert (e.code, e.section, e.offset) == ("E101", "HEADER", 4)


def test_E102_truncated_and_unknown_flags():
    e = refused(GOOD[:len(GOOD) // 2])
    assert (e.code, e.section, e.offset) == ("E102", "HEADER", 12)
    assert "truncated" in e.message
    e = refused(patch(GOOD, 6, "<H", 0x8001))
    assert (e.code, e.offset) == ("E102", 6)
    assert refused(GOOD[:10]).code == "E102"


def test_E103_checksum():
    off, _, _ = section(GOOD, "DATA")
    e = refused(patch(GOOD, off, "<B", GOOD[off] ^ 0xFF, crc=False))
    assert (e.code, e.section, e.offset) == ("E103", "HEADER", fmt.CRC_OFFSET)


def test_E104_layout_and_reserved_fields():
    entry = fmt.HEADER.size + fmt.SECTION["RULES"].id * fmt.DIRECTORY.size
    off, _, _ = section(GOOD, "RULES")
    e = refused(patch(GOOD, entry, "<I", off + 2))
    assert (e.code, e.section, e.offset) == ("E104", "RULES", entry)
    at, _ = rule_row(GOOD, 1)
    e = refused(patch(GOOD, at + 3, "<B", 1))          # RULES._pad
    assert (e.code, e.section, e.offset) == ("E104", "RULES", at)


def test_E105_goal_and_predicate_ids():
    at, row = rule_row(GOOD, 1)
    assert row[5] == 1                                  # rule 1 derives goal 0
    strings_off, _, _ = section(GOOD, "STRINGS")
    text_off = struct.unpack_from("<I", GOOD, strings_off)[0]
    e = refused(patch(GOOD, at + 32 - 8, "<I", text_off))   # goal ids := the bytes of a name
    assert (e.code, e.section, e.offset) == ("E105", "RULES", at)
    w = body_word(GOOD, 0, 0)                           # MATCH count
    e = refused(patch(GOOD, w + 2, "<H", 999))
    assert (e.code, e.offset) == ("E105", w) and e.section == "CODE (rule 0 body)"


def test_E106_type_code():
    off, _, _ = section(GOOD, "PREDICATES")
    types = struct.unpack_from("<I", GOOD, off + 4)[0]
    data_off, _, _ = section(GOOD, "DATA")
    e = refused(patch(GOOD, data_off + types, "<B", 9))
    assert (e.code, e.section, e.offset) == ("E106", "PREDICATES", off)


def test_E107_unknown_opcode():
    w = body_word(GOOD, 0, 1)
    e = refused(patch(GOOD, w, "<I", 0xEE))
    assert (e.code, e.offset) == ("E107", w) and "unknown opcode 0xee" in e.message


def test_E108_unbound_register_and_stack_types():
    w = body_word(GOOD, 0, 1)                           # P_BIND R0 -> P_EQ R0
    e = refused(patch(GOOD, w, "<I", fmt.instr_word("P_EQ", 0)))
    assert (e.code, e.offset) == ("E108", w) and "before it is bound" in e.message
    # `N > 0` : PUSH_VAR N, PUSH_CONST 0, GT_I, TEST -> make GT_I an ADD_I: TEST of an int
    w = body_word(GOOD, 0, 5)
    assert GOOD[w] == fmt.OPCODE["GT_I"].number
    e = refused(patch(GOOD, w, "<I", fmt.instr_word("ADD_I")))
    assert e.code == "E108" and "TEST of a int" in e.message
    assert e.offset == w + 4


def test_E109_debug_sections():
    e = refused(patch(GOOD, 6, "<H", 0))                # debug flag cleared, sections kept
    assert e.code == "E109" and e.section.startswith("DEBUG_")
    entry = fmt.HEADER.size + fmt.SECTION["DEBUG_PREDICATES"].id * fmt.DIRECTORY.size
    off, count, size = section(GOOD, "DEBUG_PREDICATES")
    data = patch(GOOD, entry + 4, "<I", count - 1)
    data = patch(data, entry + 8, "<I", size - 4)
    e = refused(data)
    assert (e.code, e.section, e.offset) == ("E109", "DEBUG_PREDICATES", off)


def test_every_check_names_section_and_offset():
    e = refused(GOOD[:-4])
    assert str(e).startswith("HEADER at byte ")
