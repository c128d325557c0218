"""ir.Program -> `.rmrb` bytes. Mirrors decode.py function for function.

Deterministic: the bytes depend only on the IR (no dicts iterated in
insertion-unstable ways, no time, no paths beyond those in Debug).
"""

from __future__ import annotations

import struct
import zlib

from rmr.codegen import format as fmt
from rmr.codegen import ir


class EncodeError(Exception):
    """The IR exceeds a limit of the format (an E113 diagnostic upstream)."""


class _Blob:
    """A byte area of 4-aligned arrays; identical arrays share one offset."""

    def __init__(self):
        self.buf = bytearray()
        self.seen: dict[bytes, int] = {}

    def add(self, data: bytes) -> int:
        if not data:
            return 0
        if data in self.seen:
            return self.seen[data]
        off = len(self.buf)
        self.buf += data
        self.buf += b"\0" * (-len(self.buf) % 4)
        self.seen[data] = off
        return off

    def u8s(self, xs) -> int:
        return self.add(bytes(xs))

    def u16s(self, xs) -> int:
        return self.add(struct.pack(f"<{len(xs)}H", *xs))

    def u32s(self, xs) -> int:
        return self.add(struct.pack(f"<{len(xs)}I", *xs))

    def text(self, s: str) -> tuple[int, int]:
        raw = s.encode("utf-8")
        # the NUL is part of the stored array, so "a" and "a\0..." never share
        off = len(self.buf)
        self.buf += raw + b"\0"
        self.buf += b"\0" * (-len(self.buf) % 4)
        return off, len(raw)


def _limit(ok: bool, what: str) -> None:
    if not ok:
        raise EncodeError(what)


def _types(ts) -> list[int]:
    return [fmt.TYPE_CODES[t] for t in ts]


# ---------------------------------------------------------------- code

def _word(op: str, a: int = 0, b: int = 0) -> int:
    _limit(0 <= a <= 0xFF and 0 <= b <= 0xFFFF, f"operand out of range in {op}")
    return fmt.instr_word(op, a, b)


def encode_instr(i: ir.Instr) -> int:
    op = fmt.OPCODE.get(i.op)
    _limit(op is not None and op.group == "expr", f"not an expression instruction: {i.op}")
    where = fmt.operand_field(op)
    return _word(i.op, i.arg if where == "A" else 0, i.arg if where == "B" else 0)


def encode_pattern(p: ir.Pattern) -> int:
    if isinstance(p, ir.Bind):
        return _word("P_BIND", p.reg)
    if isinstance(p, ir.Eq):
        return _word("P_EQ", p.reg)
    if isinstance(p, ir.Lit):
        return _word("P_CONST", 0, p.const)
    return _word("P_ANY")


def encode_match(m: ir.Match) -> list[int]:
    words = [_word("MATCH", fmt.MATCH_CONSUME if m.consume else 0, m.pred)]
    words += [encode_pattern(p) for p in m.args]
    return words


def encode_body(items) -> list[int]:
    words: list[int] = []
    for item in items:
        if isinstance(item, ir.Match):
            words += encode_match(item)
        else:
            words += [encode_instr(i) for i in item.code]
            words.append(_word("TEST") if item.bind is None else _word("STORE", item.bind))
    return words


def encode_head(items) -> list[int]:
    words: list[int] = []
    for item in items:
        if isinstance(item, ir.Emit):
            _limit(item.kind in ir.EMIT_KINDS, f"unknown emit kind {item.kind}")
            words += [encode_instr(i) for i in item.code]
            words.append(_word(item.kind, 0, item.pred))
        else:
            words.append(_word("COMP"))
            words += encode_body(item.body)
            words.append(_word("COMP_DO"))
            words += encode_head(item.head)
            words.append(_word("COMP_END"))
    return words


# ---------------------------------------------------------------- program

def encode(program: ir.Program) -> bytes:
    _limit(len(program.predicates) <= fmt.MAX_INDEX16, "too many predicates")
    _limit(len(program.constants) <= fmt.MAX_INDEX16, "too many constants")
    _limit(len(program.strings) <= fmt.MAX_INDEX16, "too many strings")
    _limit(len(program.goals) <= fmt.MAX_INDEX16, "too many goals")
    _limit(all(k < fmt.ENSURE_CONST or k & ~fmt.ENSURE_CONST < len(program.constants)
               for a in program.actions for e in a.ensures for k in e.params),
           "an `ensures` argument names a constant that does not exist")
    _limit(len(program.rules) <= 0xFFFFFF, "too many rules")
    data = _Blob()
    code: list[int] = []

    def put_code(words: list[int]) -> tuple[int, int]:
        start = len(code)
        code.extend(words)
        return start, len(words)

    rows: dict[str, list[tuple]] = {s.name: [] for s in fmt.SECTIONS}

    for p in program.predicates:
        flags = ((fmt.PRED_PERSISTENT if p.persistent else 0) | (fmt.PRED_ACTION if p.is_action else 0)
                 | (fmt.PRED_GENERATED if p.generated else 0)
                 | (fmt.PRED_INTERFACE if p.interface is not None else 0))
        _limit(1 <= p.arity <= fmt.MAX_ARITY, "predicate arity out of range")
        rows["PREDICATES"].append((p.arity, flags,
                                   fmt.NONE16 if p.interface is None else p.interface,
                                   data.u8s(_types(p.types))))

    for r in program.rules:
        _limit(r.nregs <= fmt.MAX_REGS, "too many registers in a rule")
        _limit(0 <= r.source <= 0xFFFF and len(r.goals) <= 0xFFFF, "rule field out of range")
        body, body_len = put_code(encode_body(r.body))
        head, head_len = put_code(encode_head(r.head))
        flags = ((fmt.RULE_LINEAR if r.linear else 0) | (fmt.RULE_GENERATED if r.generated else 0)
                 | (fmt.RULE_HOME if r.home is not None else 0))
        rows["RULES"].append((flags, fmt.NONE8 if r.home is None else r.home, r.nregs, 0,
                              r.source, len(r.goals), body, body_len, head, head_len,
                              data.u16s(r.goals), data.u8s(_types(r.reg_types))))

    for c in program.constants:
        rows["CONSTANTS"].append((fmt.TYPE_CODES[c.type], 0, 0, c.word & 0xFFFFFFFF))

    for s in program.strings:
        rows["STRINGS"].append(data.text(s))

    for a in program.actions:
        rows["ACTIONS"].append((a.pred, len(a.ensures), len(rows["ENSURES"])))
        for e in a.ensures:
            rows["ENSURES"].append((e.pred, 0, data.u16s(e.params)))

    for g in program.goals:
        rows["GOALS"].append((g.pred, fmt.NONE16 if g.owner is None else g.owner, data.u16s(g.args)))

    for a in program.assertions:
        _limit(a.nregs <= fmt.MAX_REGS, "too many registers in an assertion")
        start = put_code(encode_match(a.start))
        finish = put_code(encode_match(a.finish))
        violation = put_code(encode_head(a.violation))
        flags = fmt.ASSERT_DEADLINE_REG if a.deadline_reg is not None else 0
        rows["ASSERTIONS"].append((flags, fmt.NONE8 if a.deadline_reg is None else a.deadline_reg,
                                   a.nregs, 0, a.deadline_ms, *start, *finish, *violation,
                                   data.u8s(_types(a.reg_types))))

    for f in program.facts:
        rows["FACTS"].append((f.pred, fmt.NONE16 if f.owner is None else f.owner, data.u16s(f.args)))

    flags = 0
    blobs = {"CODE": struct.pack(f"<{len(code)}I", *code)}
    if program.debug is not None:
        flags |= fmt.FLAG_DEBUG
        _encode_debug(program.debug, rows, blobs)
    blobs["DATA"] = bytes(data.buf)
    return _assemble(flags, rows, blobs)


def _encode_debug(d: ir.Debug, rows, blobs) -> None:
    ddata = _Blob()
    strings: dict[str, int] = {}

    def sid(s: str) -> int:
        if s not in strings:
            strings[s] = len(strings)
            rows["DEBUG_STRINGS"].append(ddata.text(s))
        return strings[s]

    def span(s: ir.SrcSpan) -> tuple:
        # columns are u16: past column 65535 (a 2 MB string literal on one
        # line) the debug span says 65535, the program itself is unaffected
        return (s.file, s.line, min(s.col, fmt.NONE16), min(s.end_col, fmt.NONE16), s.end_line)

    def item(x: ir.RuleDebug) -> tuple:
        name = sid(x.name)
        sp = span(x.span)
        text = sid(x.text)
        return (name, *sp, text, ddata.u32s([sid(v) for v in x.var_names]))

    for f in d.files:
        rows["DEBUG_FILES"].append((sid(f),))
    for n in d.predicate_names:
        rows["DEBUG_PREDICATES"].append((sid(n),))
    for x in d.rules:
        rows["DEBUG_RULES"].append(item(x))
    for x in d.assertions:
        rows["DEBUG_ASSERTIONS"].append(item(x))
    for s in d.goals:
        rows["DEBUG_GOALS"].append(span(s))
    for s in d.facts:
        rows["DEBUG_FACTS"].append(span(s))
    blobs["DEBUG_DATA"] = bytes(ddata.buf)


def _assemble(flags: int, rows, blobs) -> bytes:
    body = bytearray()
    directory = []
    pos = fmt.HEADER_SIZE
    for s in fmt.SECTIONS:
        if s.kind == "table":
            try:
                raw = b"".join(s.struct.pack(*r) for r in rows[s.name])
            except struct.error as e:
                raise EncodeError(f"{s.name}: value out of range ({e})") from None
            count = len(rows[s.name])
        else:
            raw = blobs.get(s.name, b"")
            count = len(raw) // s.row_size
        assert len(raw) % 4 == 0
        directory.append((pos, count, len(raw)))
        body += raw
        pos += len(raw)
    size = fmt.HEADER_SIZE + len(body)
    head = fmt.HEADER.pack(int.from_bytes(fmt.MAGIC, "little"), fmt.VERSION, flags,
                           fmt.HEADER_SIZE, len(fmt.SECTIONS), size, 0)
    out = bytearray(head + b"".join(fmt.DIRECTORY.pack(*d) for d in directory) + body)
    crc = zlib.crc32(out)
    out[fmt.CRC_OFFSET:fmt.CRC_OFFSET + 4] = struct.pack("<I", crc)
    return bytes(out)
