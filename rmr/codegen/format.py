"""The `.rmrb` format, defined once: header, sections, opcodes, limits.

Everything else is derived from these tables: the encoder and decoder
(struct layouts), the verifier (operand kinds, stack effects), the
disassembler (names, meanings), docs/bytecode.md and include/rmrb.h.

Layout invariants:
* little-endian; the file is the header, then every section in `SECTIONS`
  order, each at a 4-aligned offset, no overlap; sizes are multiples of 4;
* table rows have fixed size and naturally aligned fields (a C struct with
  no padding reads them in place); fields named `_pad` are zero;
* variable-length arrays live in DATA (or DEBUG_DATA) and are referenced by
  byte offset, aligned to 4; code lives in CODE as 32-bit instruction words
  referenced by word index;
* CRC32 (zlib) covers the whole file with the crc field read as zero.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from rmr.codegen.ir import TYPES

MAGIC = b"RMRB"
VERSION = 2                      # 2: ENSURES arguments may be constants

FLAG_DEBUG = 0x0001              # header flags: the debug sections are present

NONE8 = 0xFF                     # "no register"
NONE16 = 0xFFFF                  # "no string / every robot"
MAX_STACK = 48                   # evaluation stack in values (>= MAX_ARITY + expression depth)
MAX_REGS = 255                   # registers per rule (u8 operand, 0xFF reserved)
MAX_ARITY = 32
MAX_INDEX16 = 0xFFFE             # predicates, constants, strings, goals
MAX_COMP_DEPTH = 8               # nesting of comprehensions
F32_EXP_MASK = 0x7F800000        # a float constant with all exponent bits set (NaN, +-Inf) is refused

TYPE_CODES = {name: i for i, name in enumerate(TYPES)}

_STRUCTS: dict[tuple, struct.Struct] = {}
_CTYPE = {"u8": ("B", "uint8_t", 1), "u16": ("H", "uint16_t", 2), "u32": ("I", "uint32_t", 4)}


# ---------------------------------------------------------------- fields and tables

@dataclass(frozen=True, slots=True)
class Field:
    name: str
    ctype: str            # u8, u16, u32
    meaning: str
    ref: str = ""         # what the value indexes, checked by the verifier:
                          # pred, const, string, reg, code, data, ensure, dstring,
                          # ddata, file, type, flags:<mask>, count, ms, line, col, ""


@dataclass(frozen=True, slots=True)
class Section:
    id: int
    name: str
    kind: str             # "table": fixed rows; "code": u32 words; "bytes": byte blob
    fields: tuple[Field, ...]
    meaning: str
    debug: bool = False   # present only with FLAG_DEBUG

    @property
    def struct(self) -> struct.Struct:
        s = _STRUCTS.get(self.fields)
        if s is None:
            s = _STRUCTS[self.fields] = struct.Struct("<" + "".join(_CTYPE[f.ctype][0] for f in self.fields))
        return s

    @property
    def row_size(self) -> int:
        if self.kind == "table":
            return self.struct.size
        return 4 if self.kind == "code" else 1


def F(name, ctype, meaning, ref=""):
    return Field(name, ctype, meaning, ref)


# Predicate flags
PRED_PERSISTENT = 0x01
PRED_ACTION = 0x02
PRED_GENERATED = 0x04
PRED_INTERFACE = 0x08
# Rule flags
RULE_LINEAR = 0x01
RULE_GENERATED = 0x02
RULE_HOME = 0x04          # `home` holds a register
# Assertion flags
ASSERT_DEADLINE_REG = 0x01
# MATCH flags (operand A)
MATCH_CONSUME = 0x01

ENSURE_CONST = 0x8000     # an ENSURES argument: a constant id in the low 15 bits; else a parameter index

_SPAN = (
    F("file", "u32", "index into DEBUG_FILES", "file"),
    F("line", "u32", "first line (from 1)", "line"),
    F("col", "u16", "first column (from 1)", "col"),
    F("end_col", "u16", "column after the last character", "col"),
    F("end_line", "u32", "last line", "line"),
)
_DEBUG_ITEM = (
    F("name", "u32", "display name", "dstring"),
    *_SPAN,
    F("text", "u32", "source text of the statement", "dstring"),
    F("var_names", "u32", "DEBUG_DATA offset of nregs u32 debug-string ids", "ddata"),
)

SECTIONS: tuple[Section, ...] = (
    Section(0, "PREDICATES", "table", (
        F("arity", "u8", "number of arguments, the owner robot first", "count"),
        F("flags", "u8", "1 persistent, 2 action, 4 generated, 8 has interface name", "flags:0x0F"),
        F("interface", "u16", "string id of the name the host knows (0xFFFF: internal)", "string?"),
        F("types", "u32", "DATA offset of arity u8 type codes", "data"),
    ), "one row per fact or action predicate; the row index is its id"),
    Section(1, "RULES", "table", (
        F("flags", "u8", "1 linear, 2 generated, 4 home is a register", "flags:0x07"),
        F("home", "u8", "register holding the robot that runs the rule", "reg?"),
        F("nregs", "u8", "number of registers", "count"),
        F("_pad", "u8", "zero"),
        F("source", "u16", "index of the user rule it comes from", "count"),
        F("ngoals", "u16", "number of goal ids at `goals`", "count"),
        F("body", "u32", "CODE word index of the body", "code"),
        F("body_len", "u32", "body length in words", "count"),
        F("head", "u32", "CODE word index of the head", "code"),
        F("head_len", "u32", "head length in words", "count"),
        F("goals", "u32", "DATA offset of ngoals u16 goal ids it can derive", "data"),
        F("reg_types", "u32", "DATA offset of nregs u8 type codes", "data"),
    ), "one row per node-level rule, in rule id order"),
    Section(2, "CONSTANTS", "table", (
        F("type", "u8", "type code", "type"),
        F("_pad", "u8", "zero"),
        F("_pad2", "u16", "zero"),
        F("word", "u32", "the value: int32/binary32 bits, bool 0/1, or a string id", "word"),
    ), "typed 32-bit values referenced by patterns and code"),
    Section(3, "STRINGS", "table", (
        F("offset", "u32", "DATA offset of the UTF-8 bytes, NUL-terminated", "data"),
        F("length", "u32", "length in bytes, without the NUL", "count"),
    ), "interned names of robots, areas, atoms, string values and interface names"),
    Section(4, "ACTIONS", "table", (
        F("pred", "u16", "the action predicate", "pred"),
        F("nensures", "u16", "number of ENSURES rows", "count"),
        F("first_ensure", "u32", "index of its first ENSURES row", "ensure"),
    ), "one row per action predicate, by predicate id"),
    Section(5, "ENSURES", "table", (
        F("fact", "u16", "the fact predicate its completion inserts", "pred"),
        F("_pad", "u16", "zero"),
        F("args", "u32", "DATA offset of arity(fact) u16 argument sources: an action-parameter "
          "index, or ENSURE_CONST | constant id", "data"),
    ), "facts an action's completion inserts, grouped by action"),
    Section(6, "GOALS", "table", (
        F("pred", "u16", "the goal's predicate", "pred"),
        F("owner", "u16", "constant id of the robot; 0xFFFF: every robot", "const?"),
        F("args", "u32", "DATA offset of arity-1 u16 constant ids", "data"),
    ), "goal facts `?p(...)`; the row index is the goal id"),
    Section(7, "ASSERTIONS", "table", (
        F("flags", "u8", "1 deadline is a register (seconds)", "flags:0x01"),
        F("deadline_reg", "u8", "register of the deadline, 0xFF when constant", "reg?"),
        F("nregs", "u8", "number of registers", "count"),
        F("_pad", "u8", "zero"),
        F("deadline_ms", "u32", "deadline in milliseconds (when constant)", "ms"),
        F("start", "u32", "CODE index: MATCH + patterns of the start fact", "code"),
        F("start_len", "u32", "words", "count"),
        F("finish", "u32", "CODE index: MATCH + patterns of the finish fact", "code"),
        F("finish_len", "u32", "words", "count"),
        F("violation", "u32", "CODE index: head code derived on violation", "code"),
        F("violation_len", "u32", "words", "count"),
        F("reg_types", "u32", "DATA offset of nregs u8 type codes", "data"),
    ), "time assertions `assert(Start, Finish, Deadline, Violation)`"),
    Section(8, "FACTS", "table", (
        F("pred", "u16", "the fact's predicate", "pred"),
        F("owner", "u16", "constant id of the robot; 0xFFFF: every robot", "const?"),
        F("args", "u32", "DATA offset of arity-1 u16 constant ids", "data"),
    ), "initial facts inserted when the VM starts"),
    Section(9, "CODE", "code", (), "32-bit instruction words (see the opcode table)"),
    Section(10, "DATA", "bytes", (), "arrays referenced by byte offset from the tables"),
    Section(11, "DEBUG_FILES", "table", (
        F("name", "u32", "debug string id of the path", "dstring"),
    ), "source files named by spans", debug=True),
    Section(12, "DEBUG_PREDICATES", "table", (
        F("name", "u32", "debug string id of the predicate's name", "dstring"),
    ), "one row per predicate", debug=True),
    Section(13, "DEBUG_RULES", "table", _DEBUG_ITEM, "one row per rule", debug=True),
    Section(14, "DEBUG_ASSERTIONS", "table", _DEBUG_ITEM, "one row per assertion", debug=True),
    Section(15, "DEBUG_GOALS", "table", _SPAN, "one span per goal", debug=True),
    Section(16, "DEBUG_FACTS", "table", _SPAN, "one span per initial fact", debug=True),
    Section(17, "DEBUG_STRINGS", "table", (
        F("offset", "u32", "DEBUG_DATA offset of the UTF-8 bytes, NUL-terminated", "ddata"),
        F("length", "u32", "length in bytes, without the NUL", "count"),
    ), "strings used only by the debug sections", debug=True),
    Section(18, "DEBUG_DATA", "bytes", (), "arrays referenced from the debug tables", debug=True),
)
SECTION = {s.name: s for s in SECTIONS}

HEADER_FIELDS: tuple[Field, ...] = (
    F("magic", "u32", "the bytes `RMRB`"),
    F("version", "u16", "format version"),
    F("flags", "u16", "1: debug sections present"),
    F("header_size", "u16", "bytes up to the first section"),
    F("section_count", "u16", "number of directory entries"),
    F("file_size", "u32", "total file size in bytes"),
    F("crc32", "u32", "CRC32 of the file with this field zero"),
)
DIRECTORY_FIELDS: tuple[Field, ...] = (
    F("offset", "u32", "byte offset of the section, 4-aligned"),
    F("count", "u32", "number of rows (CODE: words, DATA: bytes)"),
    F("size", "u32", "size in bytes, a multiple of 4"),
)
HEADER = struct.Struct("<" + "".join(_CTYPE[f.ctype][0] for f in HEADER_FIELDS))
DIRECTORY = struct.Struct("<" + "".join(_CTYPE[f.ctype][0] for f in DIRECTORY_FIELDS))
HEADER_SIZE = HEADER.size + DIRECTORY.size * len(SECTIONS)
CRC_OFFSET = 16


# ---------------------------------------------------------------- opcodes

@dataclass(frozen=True, slots=True)
class Opcode:
    name: str
    number: int
    group: str            # pattern, guard, expr, head, comp
    operand: str          # "", "A:reg", "A:flags", "B:pred", "B:const"
    stack: str            # stack effect: inputs ">" output; i f b robot..., T any non-float
    meaning: str


def O(number, name, group, operand, stack, meaning):
    return Opcode(name, number, group, operand, stack, meaning)


# Instruction word: bits 0-7 opcode, 8-15 operand A (u8), 16-31 operand B (u16).
OPCODES: tuple[Opcode, ...] = (
    O(0x01, "MATCH", "pattern", "A:flags B:pred", "",
      "match a local fact of pred (A&1: consume it); arity pattern words follow"),
    O(0x02, "P_BIND", "pattern", "A:reg", "", "argument: bind unbound register A to it"),
    O(0x03, "P_EQ", "pattern", "A:reg", "", "argument: must equal bound register A"),
    O(0x04, "P_CONST", "pattern", "B:const", "", "argument: must equal constant B"),
    O(0x05, "P_ANY", "pattern", "", "", "argument: anything"),
    O(0x06, "TEST", "guard", "", "b>", "end of a guard: the match fails unless the bool is true"),
    O(0x07, "STORE", "guard", "A:reg", "T>", "end of a guard: pop into unbound register A"),
    O(0x10, "PUSH_VAR", "expr", "A:reg", ">R", "push bound register A"),
    O(0x11, "PUSH_CONST", "expr", "B:const", ">K", "push constant B"),
    O(0x12, "ADD_I", "expr", "", "ii>i", "int add (overflow is a runtime error)"),
    O(0x13, "SUB_I", "expr", "", "ii>i", "int subtract (overflow is a runtime error)"),
    O(0x14, "MUL_I", "expr", "", "ii>i", "int multiply (overflow is a runtime error)"),
    O(0x15, "DIV_I", "expr", "", "ii>i", "int divide, truncating (by zero is a runtime error)"),
    O(0x16, "MOD_I", "expr", "", "ii>i", "int remainder, sign of the dividend (by zero: error)"),
    O(0x17, "NEG_I", "expr", "", "i>i", "int negate (of -2^31 is a runtime error)"),
    O(0x18, "ADD_F", "expr", "", "ff>f", "binary32 add"),
    O(0x19, "SUB_F", "expr", "", "ff>f", "binary32 subtract"),
    O(0x1A, "MUL_F", "expr", "", "ff>f", "binary32 multiply"),
    O(0x1B, "DIV_F", "expr", "", "ff>f", "binary32 divide"),
    O(0x1C, "MOD_F", "expr", "", "ff>f", "binary32 remainder (fmodf)"),
    O(0x1D, "NEG_F", "expr", "", "f>f", "binary32 negate"),
    O(0x20, "EQ", "expr", "", "TT>b", "equal words (same non-float type)"),
    O(0x21, "NE", "expr", "", "TT>b", "different words (same non-float type)"),
    O(0x22, "LT_I", "expr", "", "ii>b", "int less than"),
    O(0x23, "LE_I", "expr", "", "ii>b", "int less or equal"),
    O(0x24, "GT_I", "expr", "", "ii>b", "int greater than"),
    O(0x25, "GE_I", "expr", "", "ii>b", "int greater or equal"),
    O(0x26, "EQ_F", "expr", "", "ff>b", "binary32 equal (IEEE)"),
    O(0x27, "NE_F", "expr", "", "ff>b", "binary32 not equal (IEEE)"),
    O(0x28, "LT_F", "expr", "", "ff>b", "binary32 less than"),
    O(0x29, "LE_F", "expr", "", "ff>b", "binary32 less or equal"),
    O(0x2A, "GT_F", "expr", "", "ff>b", "binary32 greater than"),
    O(0x2B, "GE_F", "expr", "", "ff>b", "binary32 greater or equal"),
    O(0x2C, "AND", "expr", "", "bb>b", "bool and"),
    O(0x2D, "OR", "expr", "", "bb>b", "bool or"),
    O(0x2E, "NOT", "expr", "", "b>b", "bool not"),
    O(0x30, "FACT", "head", "B:pred", "*>", "pop arity(B) values; insert the fact at this robot"),
    O(0x31, "SEND", "head", "B:pred", "*>", "pop arity(B) values; send the fact (or action) to the robot in argument 0"),
    O(0x32, "ACTION", "head", "B:pred", "*>", "pop arity(B) values; hand the action to the host"),
    O(0x38, "COMP", "comp", "", "", "begin a comprehension: its body (patterns, guards) follows"),
    O(0x39, "COMP_DO", "comp", "", "", "end of the comprehension body; its head follows"),
    O(0x3A, "COMP_END", "comp", "", "", "end of the comprehension: run its head per body match"),
)
OPCODE = {o.name: o for o in OPCODES}
OPCODE_BY_NUMBER = {o.number: o for o in OPCODES}


def instr_word(opcode: str, a: int = 0, b: int = 0) -> int:
    return OPCODE[opcode].number | (a & 0xFF) << 8 | (b & 0xFFFF) << 16


def split_word(word: int) -> tuple[int, int, int]:
    return word & 0xFF, (word >> 8) & 0xFF, (word >> 16) & 0xFFFF


def operand_field(op: Opcode) -> str | None:
    """'A' or 'B': where the single IR operand of `op` lives (MATCH: see encoder)."""
    if not op.operand:
        return None
    return op.operand.split()[-1].split(":")[0]


def _check_table() -> None:
    numbers = [o.number for o in OPCODES]
    assert len(set(numbers)) == len(numbers), "duplicate opcode number"
    assert [s.id for s in SECTIONS] == list(range(len(SECTIONS)))
    for s in SECTIONS:
        pos = 0
        for f in s.fields:
            size = _CTYPE[f.ctype][2]
            assert pos % size == 0, f"{s.name}.{f.name} is not naturally aligned"
            pos += size
        assert pos % 4 == 0, f"{s.name} rows are not a multiple of 4 bytes"


_check_table()


def ctype(f: Field) -> str:
    return _CTYPE[f.ctype][1]
