"""`.rmrb` bytes -> ir.Program, verifying as it reads. Mirrors encode.py.

Every read is bounds-checked; every failure is a `BytecodeError` naming the
section and the byte offset. See verify.py for what is checked.
"""

from __future__ import annotations

import struct
import zlib

from rmr.codegen import format as fmt
from rmr.codegen import ir
from rmr.codegen.valid import BytecodeError, CodeChecker, Where

_TYPE_NAMES = {i: n for n, i in fmt.TYPE_CODES.items()}
_ARRAY = {"u8": ("B", 1), "u16": ("H", 2), "u32": ("I", 4)}


class _Reader:
    def __init__(self, data: bytes):
        if not isinstance(data, (bytes, bytearray, memoryview)):
            raise BytecodeError("E102", "HEADER", 0, "not a byte string")
        self.data = bytes(data)
        self.dir: dict[str, tuple[int, int, int]] = {}

    # ------------------------------------------------------------ header

    def header(self) -> int:
        d = self.data
        if len(d) < 4 or d[:4] != fmt.MAGIC:
            raise BytecodeError("E100", "HEADER", 0, "not an RMR bytecode file (magic is not RMRB)")
        if len(d) < fmt.HEADER.size:
            raise BytecodeError("E102", "HEADER", len(d), f"file is {len(d)} bytes, shorter than the header")
        _, version, flags, header_size, nsec, size, crc = fmt.HEADER.unpack_from(d, 0)
        if version != fmt.VERSION:
            raise BytecodeError("E101", "HEADER", 4, f"format version {version}, this compiler reads {fmt.VERSION}")
        if flags & ~fmt.FLAG_DEBUG:
            raise BytecodeError("E102", "HEADER", 6, f"unknown header flags 0x{flags:04x}")
        if nsec != len(fmt.SECTIONS):
            raise BytecodeError("E102", "HEADER", 10, f"{nsec} sections, format {fmt.VERSION} has {len(fmt.SECTIONS)}")
        if header_size != fmt.HEADER_SIZE:
            raise BytecodeError("E102", "HEADER", 8, f"header size {header_size}, expected {fmt.HEADER_SIZE}")
        if size != len(d):
            raise BytecodeError("E102", "HEADER", 12, f"header says {size} bytes, the file has {len(d)} (truncated?)")
        if len(d) < fmt.HEADER_SIZE:
            raise BytecodeError("E102", "HEADER", len(d), "file ends inside the section directory")
        zeroed = d[:fmt.CRC_OFFSET] + b"\0\0\0\0" + d[fmt.CRC_OFFSET + 4:]
        if zlib.crc32(zeroed) != crc:
            raise BytecodeError("E103", "HEADER", fmt.CRC_OFFSET,
                                f"CRC32 mismatch (stored 0x{crc:08x}, computed 0x{zlib.crc32(zeroed):08x})")
        end = fmt.HEADER_SIZE
        for s in fmt.SECTIONS:
            at = fmt.HEADER.size + s.id * fmt.DIRECTORY.size
            off, count, nbytes = fmt.DIRECTORY.unpack_from(d, at)
            where = f"directory entry of {s.name}"
            if off % 4 or nbytes % 4:
                raise BytecodeError("E104", s.name, at, f"{where}: offset {off} or size {nbytes} not 4-aligned")
            if off < end or off + nbytes > len(d):
                raise BytecodeError("E104", s.name, at, f"{where}: section [{off}, {off + nbytes}) "
                                                        f"overlaps another or leaves the file")
            if count * s.row_size != nbytes:
                raise BytecodeError("E104", s.name, at, f"{where}: {count} rows of {s.row_size} bytes "
                                                        f"do not make {nbytes} bytes")
            if s.debug and not flags & fmt.FLAG_DEBUG and count:
                raise BytecodeError("E109", s.name, at, "debug section present but the debug flag is clear")
            self.dir[s.name] = (off, count, nbytes)
            end = off + nbytes
        if end != len(d):
            raise BytecodeError("E104", "HEADER", end, f"{len(d) - end} bytes after the last section")
        return flags

    # ------------------------------------------------------------ tables and arrays

    def rows(self, name: str) -> list[tuple[int, tuple]]:
        """(file offset, fields) of every row, pads and flag masks checked."""
        s = fmt.SECTION[name]
        off, count, _ = self.dir[name]
        out = []
        for i in range(count):
            at = off + i * s.row_size
            vals = s.struct.unpack_from(self.data, at)
            for f, v in zip(s.fields, vals):
                if f.name.startswith("_pad") and v:
                    raise BytecodeError("E104", name, at, f"row {i}: reserved field {f.name} is not zero")
                if f.ref.startswith("flags:") and v & ~int(f.ref[6:], 16):
                    raise BytecodeError("E104", name, at, f"row {i}: unknown {f.name} bits 0x{v:x}")
            out.append((at, vals))
        return out

    def array(self, blob: str, kind: str, off: int, count: int, section: str, at: int) -> tuple[int, ...]:
        if count == 0:
            if off != 0:
                raise BytecodeError("E105", section, at, f"empty array with offset {off} (must be 0)")
            return ()
        code, size = _ARRAY[kind]
        base, _, nbytes = self.dir[blob]
        if off % 4 or off + count * size > nbytes:
            raise BytecodeError("E105", section, at, f"array of {count} {kind} at {blob} offset {off} "
                                                     f"is misaligned or leaves {blob} ({nbytes} bytes)")
        return struct.unpack_from(f"<{count}{code}", self.data, base + off)

    def text(self, blob: str, off: int, length: int, section: str, at: int) -> str:
        base, _, nbytes = self.dir[blob]
        if off % 4 or off + length + 1 > nbytes:
            raise BytecodeError("E105", section, at, f"string of {length} bytes at {blob} offset {off} leaves {blob}")
        raw = self.data[base + off: base + off + length]
        if self.data[base + off + length] != 0 or b"\0" in raw:
            raise BytecodeError("E105", section, at, "string is not NUL-terminated exactly at its length")
        try:
            return raw.decode("utf-8")
        except UnicodeDecodeError:
            raise BytecodeError("E105", section, at, "string is not valid UTF-8") from None

    def types(self, off: int, count: int, section: str, at: int) -> tuple[str, ...]:
        codes = self.array("DATA", "u8", off, count, section, at)
        for c in codes:
            if c not in _TYPE_NAMES:
                raise BytecodeError("E106", section, at, f"unknown type code {c}")
        return tuple(_TYPE_NAMES[c] for c in codes)

    # ------------------------------------------------------------ code

    def code(self, start: int, length: int, section: str, at: int) -> tuple[list[int], int]:
        base, count, _ = self.dir["CODE"]
        if start + length > count or (length == 0 and start > count):
            raise BytecodeError("E105", section, at, f"code [{start}, {start + length}) leaves CODE ({count} words)")
        return list(struct.unpack_from(f"<{length}I", self.data, base + 4 * start)), base + 4 * start


class _CodeParser:
    """Turns instruction words into IR items (framing only; CodeChecker types them)."""

    def __init__(self, words: list[int], base: int, section: str, preds):
        self.words = words
        self.base = base
        self.section = section
        self.preds = preds
        self.i = 0

    def fail(self, message: str, code: str = "E107"):
        raise BytecodeError(code, self.section, self.base + 4 * self.i, message)

    def peek(self) -> fmt.Opcode:
        if self.i >= len(self.words):
            self.fail("code ends inside an instruction sequence")
        number, a, b = fmt.split_word(self.words[self.i])
        op = fmt.OPCODE_BY_NUMBER.get(number)
        if op is None:
            self.fail(f"unknown opcode 0x{number:02x}")
        used = {part.split(":")[0] for part in op.operand.split()}
        if ("A" not in used and a) or ("B" not in used and b):
            self.fail(f"{op.name}: unused operand field is not zero")
        return op

    def take(self) -> tuple[fmt.Opcode, int, int]:
        op = self.peek()
        _, a, b = fmt.split_word(self.words[self.i])
        self.i += 1
        return op, a, b

    def done(self) -> bool:
        return self.i >= len(self.words)

    def match(self) -> ir.Match:
        op, a, b = self.take()
        if op.name != "MATCH":
            self.i -= 1
            self.fail(f"expected MATCH, found {op.name}")
        if a & ~fmt.MATCH_CONSUME:
            self.i -= 1
            self.fail(f"MATCH: unknown flags 0x{a:x}")
        if b >= len(self.preds):
            self.i -= 1
            self.fail(f"MATCH of predicate {b}, there are {len(self.preds)}", "E105")
        args = []
        for _ in range(self.preds[b].arity):
            op, pa, pb = self.take()
            if op.name == "P_BIND":
                args.append(ir.Bind(pa))
            elif op.name == "P_EQ":
                args.append(ir.Eq(pa))
            elif op.name == "P_CONST":
                args.append(ir.Lit(pb))
            elif op.name == "P_ANY":
                args.append(ir.Wild())
            else:
                self.i -= 1
                self.fail(f"expected an argument pattern, found {op.name}")
        return ir.Match(b, bool(a & fmt.MATCH_CONSUME), tuple(args))

    def expr_until(self, groups: tuple[str, ...]) -> tuple[list[ir.Instr], fmt.Opcode, int, int]:
        code = []
        while True:
            op, a, b = self.take()
            if op.group == "expr":
                code.append(ir.Instr(op.name, a if fmt.operand_field(op) == "A" else b))
            elif op.group in groups or op.name in groups:
                return code, op, a, b
            else:
                self.i -= 1
                self.fail(f"unexpected {op.name} in an expression")

    def body(self, stop: str | None) -> tuple:
        items = []
        while not (self.done() and stop is None):
            if stop is not None and self.peek().name == stop:
                self.i += 1
                break
            if self.peek().name == "MATCH":
                items.append(self.match())
            else:
                code, op, a, _ = self.expr_until(("guard",))
                items.append(ir.Guard(tuple(code), None if op.name == "TEST" else a))
        return tuple(items)

    def head(self, stop: str | None, depth: int = 0) -> tuple:
        items = []
        while not (self.done() and stop is None):
            if stop is not None and self.peek().name == stop:
                self.i += 1
                break
            if self.peek().name == "COMP":
                if depth >= fmt.MAX_COMP_DEPTH:
                    self.fail(f"comprehensions nested deeper than {fmt.MAX_COMP_DEPTH}")
                self.i += 1
                body = self.body("COMP_DO")
                head = self.head("COMP_END", depth + 1)
                items.append(ir.Comprehension(body, head))
            else:
                code, op, _, b = self.expr_until(("head",))
                items.append(ir.Emit(op.name, b, tuple(code)))
        return tuple(items)


def decode(data: bytes) -> ir.Program:
    r = _Reader(data)
    flags = r.header()

    strings = []
    for i, (at, (off, length)) in enumerate(r.rows("STRINGS")):
        strings.append(r.text("DATA", off, length, "STRINGS", at))
    if len(set(strings)) != len(strings):
        seen = set()
        for i, s in enumerate(strings):
            if s in seen:
                raise BytecodeError("E105", "STRINGS", r.dir["STRINGS"][0] + 8 * i, f"string {i} is a duplicate")
            seen.add(s)
    strings = tuple(strings)

    constants = []
    for i, (at, (tcode, _, _, word)) in enumerate(r.rows("CONSTANTS")):
        t = _TYPE_NAMES.get(tcode)
        if t is None:
            raise BytecodeError("E106", "CONSTANTS", at, f"constant {i}: unknown type code {tcode}")
        if t in ir.NAMED_TYPES and word >= len(strings):
            raise BytecodeError("E105", "CONSTANTS", at, f"constant {i}: string {word} out of range")
        if t == "bool" and word > 1:
            raise BytecodeError("E106", "CONSTANTS", at, f"constant {i}: bool word {word}")
        if t == "float" and word & fmt.F32_EXP_MASK == fmt.F32_EXP_MASK:
            raise BytecodeError("E116", "CONSTANTS", at, f"constant {i}: float word 0x{word:08x} is "
                                                         f"{'NaN' if word & 0x7FFFFF else 'infinite'}")
        constants.append(ir.Constant(t, word))
    constants = tuple(constants)

    preds = []
    for i, (at, (arity, pflags, iface, toff)) in enumerate(r.rows("PREDICATES")):
        if not 1 <= arity <= fmt.MAX_ARITY:
            raise BytecodeError("E104", "PREDICATES", at, f"predicate {i}: arity {arity}")
        types = r.types(toff, arity, "PREDICATES", at)
        if types[0] != "robot":
            raise BytecodeError("E106", "PREDICATES", at, f"predicate {i}: first argument is a {types[0]}, not a robot")
        has_iface = bool(pflags & fmt.PRED_INTERFACE)
        if has_iface != (iface != fmt.NONE16) or (has_iface and iface >= len(strings)):
            raise BytecodeError("E105", "PREDICATES", at, f"predicate {i}: interface name {iface} invalid")
        is_action = bool(pflags & fmt.PRED_ACTION)
        if is_action and pflags & fmt.PRED_PERSISTENT:
            raise BytecodeError("E104", "PREDICATES", at, f"predicate {i}: an action cannot be persistent")
        preds.append(ir.Predicate(i, types, bool(pflags & fmt.PRED_PERSISTENT), is_action,
                                  bool(pflags & fmt.PRED_GENERATED), iface if has_iface else None))
    preds = tuple(preds)

    def pred_at(p: int, section: str, at: int, action: bool | None = None) -> ir.Predicate:
        if not 0 <= p < len(preds):
            raise BytecodeError("E105", section, at, f"predicate {p} out of range ({len(preds)})")
        if action is not None and preds[p].is_action != action:
            raise BytecodeError("E105", section, at, f"predicate {p} is {'an action' if preds[p].is_action else 'a fact'}")
        return preds[p]

    ensure_rows = r.rows("ENSURES")
    actions = []
    next_ensure = 0
    action_preds = [p.id for p in preds if p.is_action]
    action_rows = r.rows("ACTIONS")
    if len(action_rows) != len(action_preds):
        raise BytecodeError("E105", "ACTIONS", r.dir["ACTIONS"][0],
                            f"{len(action_rows)} rows for {len(action_preds)} action predicates")
    for (at, (pred, nens, first)), want in zip(action_rows, action_preds):
        if pred != want:
            raise BytecodeError("E105", "ACTIONS", at, f"row for predicate {pred}, expected action {want}")
        if first != next_ensure or first + nens > len(ensure_rows):
            raise BytecodeError("E105", "ACTIONS", at, f"ENSURES rows [{first}, {first + nens}) out of order or range")
        ens = []
        for eat, (fact, _, poff) in ensure_rows[first:first + nens]:
            fp = pred_at(fact, "ENSURES", eat, action=False)
            params = r.array("DATA", "u16", poff, fp.arity, "ENSURES", eat)
            for j, k in enumerate(params):
                if k & fmt.ENSURE_CONST:
                    c = k & ~fmt.ENSURE_CONST
                    if c >= len(constants) or constants[c].type != fp.types[j]:
                        raise BytecodeError("E106", "ENSURES", eat, f"argument {j} takes constant {c} of the wrong type or range")
                elif k >= preds[pred].arity or preds[pred].types[k] != fp.types[j]:
                    raise BytecodeError("E106", "ENSURES", eat, f"argument {j} takes action parameter {k} of the wrong type or range")
            ens.append(ir.Ensure(fact, params))
        next_ensure = first + nens
        actions.append(ir.Action(pred, tuple(ens)))
    if next_ensure != len(ensure_rows):
        raise BytecodeError("E105", "ENSURES", r.dir["ENSURES"][0], "ENSURES rows not owned by any action")

    def ground(section: str, cls, with_id: bool):
        out = []
        for i, (at, (pred, owner, aoff)) in enumerate(r.rows(section)):
            p = pred_at(pred, section, at, action=False)
            if owner != fmt.NONE16 and (owner >= len(constants) or constants[owner].type != "robot"):
                raise BytecodeError("E105", section, at, f"row {i}: owner {owner} is not a robot constant")
            args = r.array("DATA", "u16", aoff, p.arity - 1, section, at)
            for j, k in enumerate(args):
                if k >= len(constants) or constants[k].type != p.types[j + 1]:
                    raise BytecodeError("E106", section, at, f"row {i}: argument {j + 1} constant {k} invalid for a {p.types[j + 1]}")
            own = None if owner == fmt.NONE16 else owner
            out.append(cls(i, pred, own, args) if with_id else cls(pred, own, args))
        return tuple(out)

    goals = ground("GOALS", ir.Goal, True)
    facts = ground("FACTS", ir.InitialFact, False)

    rules = []
    for i, (at, row) in enumerate(r.rows("RULES")):
        rflags, home, nregs, _, source, ngoals, body, blen, head, hlen, goff, toff = row
        reg_types = r.types(toff, nregs, "RULES", at)
        if nregs > fmt.MAX_REGS:
            raise BytecodeError("E104", "RULES", at, f"rule {i}: {nregs} registers")
        goal_ids = r.array("DATA", "u16", goff, ngoals, "RULES", at)
        if any(g >= len(goals) for g in goal_ids) or list(goal_ids) != sorted(set(goal_ids)):
            raise BytecodeError("E105", "RULES", at, f"rule {i}: goal ids {list(goal_ids)} invalid or unsorted")
        has_home = bool(rflags & fmt.RULE_HOME)
        if has_home != (home != fmt.NONE8):
            raise BytecodeError("E105", "RULES", at, f"rule {i}: home register {home} inconsistent with flags")
        linear = bool(rflags & fmt.RULE_LINEAR)
        bwords, bbase = r.code(body, blen, "RULES", at)
        hwords, hbase = r.code(head, hlen, "RULES", at)
        body_items = _CodeParser(bwords, bbase, f"CODE (rule {i} body)", preds).body(None)
        head_items = _CodeParser(hwords, hbase, f"CODE (rule {i} head)", preds).head(None)
        checker = CodeChecker(preds, constants, reg_types, linear, Where(f"CODE (rule {i} body)", bbase))
        checker.body(0, body_items)
        if not any(isinstance(b, ir.Match) for b in body_items):
            raise BytecodeError("E107", f"CODE (rule {i} body)", bbase, "a rule body needs a MATCH")
        if has_home:
            if home >= nregs or reg_types[home] != "robot" or home not in checker.bound:
                raise BytecodeError("E105", "RULES", at, f"rule {i}: home register {home} is not a bound robot")
        checker.where = Where(f"CODE (rule {i} head)", hbase)
        checker.head(0, head_items)
        rules.append(ir.Rule(i, home if has_home else None, linear, reg_types, body_items, head_items,
                             goal_ids, bool(rflags & fmt.RULE_GENERATED), source))

    assertions = []
    for i, (at, row) in enumerate(r.rows("ASSERTIONS")):
        aflags, dreg, nregs, _, dms, st, stl, fi, fil, vi, vil, toff = row
        reg_types = r.types(toff, nregs, "ASSERTIONS", at)
        parts = []
        for (start, length, what) in ((st, stl, "start"), (fi, fil, "finish"), (vi, vil, "violation")):
            words, base = r.code(start, length, "ASSERTIONS", at)
            parts.append((_CodeParser(words, base, f"CODE (assertion {i} {what})", preds), base))
        (sp, sbase), (fp, fbase), (vp, vbase) = parts
        start_m = sp.match()
        if not sp.done():
            sp.fail("start must be exactly one MATCH")
        finish_m = fp.match()
        if not fp.done():
            fp.fail("finish must be exactly one MATCH")
        violation = vp.head(None, depth=fmt.MAX_COMP_DEPTH)
        checker = CodeChecker(preds, constants, reg_types, False, Where(f"CODE (assertion {i} start)", sbase))
        checker.match(0, start_m, allow_consume=False)
        start_bound = set(checker.bound)
        if aflags & fmt.ASSERT_DEADLINE_REG:
            if dreg not in start_bound or reg_types[dreg] not in ("int", "float") or dms:
                raise BytecodeError("E105", "ASSERTIONS", at, f"assertion {i}: deadline register {dreg} invalid")
        elif dreg != fmt.NONE8 or dms == 0:
            raise BytecodeError("E105", "ASSERTIONS", at, f"assertion {i}: deadline {dms} ms invalid")
        checker.where = Where(f"CODE (assertion {i} finish)", fbase)
        checker.match(0, finish_m, allow_consume=False)
        checker.bound = start_bound
        checker.where = Where(f"CODE (assertion {i} violation)", vbase)
        checker.head(0, violation, allow_comp=False)
        assertions.append(ir.Assertion(i, reg_types, start_m, finish_m, dms,
                                       dreg if aflags & fmt.ASSERT_DEADLINE_REG else None, violation))

    debug = _debug(r, len(preds), len(goals), len(facts), rules, assertions) \
        if flags & fmt.FLAG_DEBUG else None
    return ir.Program(preds, tuple(rules), constants, strings, tuple(actions), goals,
                      tuple(assertions), facts, debug)


def _debug(r: _Reader, npreds, ngoals, nfacts, rules, assertions) -> ir.Debug:
    strings = tuple(r.text("DEBUG_DATA", off, length, "DEBUG_STRINGS", at)
                    for at, (off, length) in r.rows("DEBUG_STRINGS"))

    def s(k: int, section: str, at: int) -> str:
        if k >= len(strings):
            raise BytecodeError("E109", section, at, f"debug string {k} out of range ({len(strings)})")
        return strings[k]

    files = tuple(s(k, "DEBUG_FILES", at) for at, (k,) in r.rows("DEBUG_FILES"))

    def span(vals, section, at) -> ir.SrcSpan:
        file, line, col, end_col, end_line = vals
        if file >= len(files):
            raise BytecodeError("E109", section, at, f"file {file} out of range ({len(files)})")
        return ir.SrcSpan(file, line, col, end_line, end_col)

    def counted(section: str, want: int):
        rows = r.rows(section)
        if len(rows) != want:
            raise BytecodeError("E109", section, r.dir[section][0], f"{len(rows)} rows, expected {want}")
        return rows

    def items(section: str, owners) -> tuple[ir.RuleDebug, ...]:
        out = []
        for (at, vals), owner in zip(counted(section, len(owners)), owners):
            name, *sp, text, voff = vals
            names = r.array("DEBUG_DATA", "u32", voff, owner.nregs, section, at)
            out.append(ir.RuleDebug(s(name, section, at), span(sp, section, at), s(text, section, at),
                                    tuple(s(k, section, at) for k in names)))
        return tuple(out)

    pred_names = tuple(s(k, "DEBUG_PREDICATES", at) for at, (k,) in counted("DEBUG_PREDICATES", npreds))
    return ir.Debug(files, pred_names, items("DEBUG_RULES", rules), items("DEBUG_ASSERTIONS", assertions),
                    tuple(span(v, "DEBUG_GOALS", at) for at, v in counted("DEBUG_GOALS", ngoals)),
                    tuple(span(v, "DEBUG_FACTS", at) for at, v in counted("DEBUG_FACTS", nfacts)))
