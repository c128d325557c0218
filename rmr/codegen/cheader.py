"""rmrb.h, generated from format.py: `python -m rmr.codegen.cheader --write`.

Written twice, byte for byte the same: include/rmrb.h (the documented copy
for firmware authors) and rmr/vm/c/rmrb.h (compiled into the C VM, shipped
in the package). Besides the layout it carries the tables the C verifier
and VM read (opcode groups, operand fields and stack effects; section row
sizes, kinds and checked fields), so nothing is kept in step by hand."""

from __future__ import annotations

from rmr.codegen import format as fmt
from rmr.codegen.ir import NAMED_TYPES, TYPES


def _struct(name: str, fields, size: int) -> list[str]:
    out = [f"typedef struct {name} {{"]
    for f in fields:
        out.append(f"    {fmt.ctype(f):<9} {f.name};{' ' * max(1, 16 - len(f.name))}/* {f.meaning} */")
    out.append(f"}} {name};")
    out.append(f"typedef char {name}_size_check[(sizeof({name}) == {size}) ? 1 : -1];")
    return out


def header() -> str:
    out = [
        "/* rmrb.h: the RMR node bytecode (.rmrb) format, for a C VM reading it in place.",
        " * GENERATED from rmr/codegen/format.py by `python -m rmr.codegen.cheader --write`; do not edit.",
        " * Little-endian; every table row is naturally aligned; offsets, never pointers.",
        " * Instruction word: bits 0-7 opcode, 8-15 operand A (u8), 16-31 operand B (u16). */",
        "#ifndef RMRB_H",
        "#define RMRB_H",
        "",
        "#include <stdint.h>",
        "",
        f"#define RMRB_MAGIC 0x{int.from_bytes(fmt.MAGIC, 'little'):08X}u /* \"{fmt.MAGIC.decode()}\" */",
        f"#define RMRB_VERSION {fmt.VERSION}u",
        f"#define RMRB_FLAG_DEBUG 0x{fmt.FLAG_DEBUG:04X}u",
        f"#define RMRB_HEADER_SIZE {fmt.HEADER_SIZE}u",
        f"#define RMRB_CRC_OFFSET {fmt.CRC_OFFSET}u",
        f"#define RMRB_SECTION_COUNT {len(fmt.SECTIONS)}u",
        f"#define RMRB_NONE8 0x{fmt.NONE8:02X}u",
        f"#define RMRB_NONE16 0x{fmt.NONE16:04X}u",
        f"#define RMRB_MAX_STACK {fmt.MAX_STACK}u",
        f"#define RMRB_MAX_REGS {fmt.MAX_REGS}u",
        f"#define RMRB_MAX_ARITY {fmt.MAX_ARITY}u",
        f"#define RMRB_MAX_COMP_DEPTH {fmt.MAX_COMP_DEPTH}u",
        f"#define RMRB_F32_EXP_MASK 0x{fmt.F32_EXP_MASK:08X}u",
        "",
        "/* value types */",
    ]
    out += [f"#define RMRB_TYPE_{t.upper()} {i}u" for i, t in enumerate(TYPES)]
    out.append(f"#define RMRB_TYPE_COUNT {len(TYPES)}u")
    named = sum(1 << i for i, t in enumerate(TYPES) if t in NAMED_TYPES)
    out.append(f"#define RMRB_TYPE_NAMED_MASK 0x{named:02X}u /* bit per type whose words are string ids */")
    out += ["", "/* flags */"]
    for name in sorted(n for n in vars(fmt) if n.split("_")[0] in ("PRED", "RULE", "ASSERT", "MATCH", "ENSURE")
                       and isinstance(getattr(fmt, n), int)):
        out.append(f"#define RMRB_{name} 0x{getattr(fmt, name):02X}u")
    out += ["", "/* sections: index into rmrb_header.sections */"]
    out += [f"#define RMRB_SECTION_{s.name} {s.id}u /* {s.meaning} */" for s in fmt.SECTIONS]
    out.append("#define RMRB_SECTION_NAMES " + ", ".join(f'"{s.name}"' for s in fmt.SECTIONS))
    out += ["", "/* opcodes */"]
    for o in fmt.OPCODES:
        operand = f" [{o.operand}]" if o.operand else ""
        out.append(f"#define RMRB_OP_{o.name} 0x{o.number:02X}u /* {o.meaning}{operand} */")
    out += [
        "",
        "#define RMRB_INSTR_OP(w) ((uint8_t)((w) & 0xFFu))",
        "#define RMRB_INSTR_A(w) ((uint8_t)(((w) >> 8) & 0xFFu))",
        "#define RMRB_INSTR_B(w) ((uint16_t)(((w) >> 16) & 0xFFFFu))",
        "",
    ]
    out += _struct("rmrb_section", fmt.DIRECTORY_FIELDS, fmt.DIRECTORY.size)
    out.append("")
    out += ["typedef struct rmrb_header {"]
    for f in fmt.HEADER_FIELDS:
        out.append(f"    {fmt.ctype(f):<9} {f.name};{' ' * max(1, 16 - len(f.name))}/* {f.meaning} */")
    out.append(f"    rmrb_section sections[{len(fmt.SECTIONS)}];")
    out.append("} rmrb_header;")
    out.append(f"typedef char rmrb_header_size_check[(sizeof(rmrb_header) == {fmt.HEADER_SIZE}) ? 1 : -1];")
    seen: dict[tuple, str] = {}
    for s in fmt.SECTIONS:
        if s.kind != "table":
            continue
        name = "rmrb_" + s.name.lower()
        if s.fields in seen:
            out += ["", f"/* {s.name}: {s.meaning} */", f"typedef {seen[s.fields]} {name};"]
            continue
        seen[s.fields] = name
        out.append("")
        out.append(f"/* {s.name}: {s.meaning} */")
        out += _struct(name, s.fields, s.row_size)
    out += _tables()
    out += ["", "#endif /* RMRB_H */", ""]
    return "\n".join(out)


GROUPS = ("pattern", "guard", "expr", "head", "comp")
_STACK_CODE = {"i": "RMRB_TYPE_INT", "f": "RMRB_TYPE_FLOAT", "b": "RMRB_TYPE_BOOL",
               "T": "RMRB_STACK_SAME", "*": "RMRB_STACK_ARITY", "R": "RMRB_STACK_REG",
               "K": "RMRB_STACK_CONST", "": "RMRB_STACK_NONE"}


def _stack(op: fmt.Opcode) -> tuple[int, str, str]:
    ins, _, out = op.stack.partition(">")
    assert len(set(ins)) <= 1 and len(out) <= 1, f"{op.name}: stack effect {op.stack!r} has no C encoding"
    nin = 0 if ins in ("", "*") else len(ins)
    return nin, _STACK_CODE[ins[:1]], _STACK_CODE[out]


def _tables() -> list[str]:
    ops = {o.number: o for o in fmt.OPCODES}
    size = max(ops) + 1
    out = ["", "/* Tables for the C verifier and VM. A translation unit defining RMRB_DEFINE_TABLES",
           " * before including this header defines them (verify.c does); RMRB_ROM places them in",
           " * program memory where data memory is separate (AVR). */",
           "#if defined(__AVR__) && defined(__FLASH) && !defined(__cplusplus)",
           "#define RMRB_ROM __flash",
           "#else",
           "#define RMRB_ROM",
           "#endif",
           ""]
    out += [f"#define RMRB_GROUP_{g.upper()} {i + 1}u" for i, g in enumerate(GROUPS)]
    out += ["#define RMRB_OPERAND_A 0x01u",
            "#define RMRB_OPERAND_B 0x02u",
            "#define RMRB_STACK_SAME 0xF0u   /* two values of one non-float type */",
            "#define RMRB_STACK_ARITY 0xF1u  /* the argument types of predicate B */",
            "#define RMRB_STACK_REG 0xF2u    /* the type of register A */",
            "#define RMRB_STACK_CONST 0xF3u  /* the type of constant B */",
            "#define RMRB_STACK_NONE 0xFFu",
            f"#define RMRB_OPINFO_SIZE {size}u /* opcode numbers below this index rmrb_opinfo */",
            "",
            "typedef struct rmrb_opinfo {",
            "    uint8_t   group;           /* RMRB_GROUP_*; 0: not an opcode */",
            "    uint8_t   operands;        /* RMRB_OPERAND_* bits of the fields it uses; the others are zero */",
            "    uint8_t   nin;             /* values it pops (expressions) */",
            "    uint8_t   in;              /* type of each popped value (RMRB_TYPE_* or RMRB_STACK_*) */",
            "    uint8_t   out;             /* type it pushes (RMRB_TYPE_*, RMRB_STACK_*) */",
            "} rmrb_opinfo;",
            "",
            "typedef struct rmrb_section_info {",
            "    uint8_t   row_size;        /* bytes per row (CODE: 4, DATA: 1) */",
            "    uint8_t   debug;           /* 1: present only with RMRB_FLAG_DEBUG */",
            "    uint8_t   first_check;     /* index of its first rmrb_field_check */",
            "    uint8_t   nchecks;         /* reserved (must be zero) and flag fields of each row */",
            "} rmrb_section_info;",
            "",
            "typedef struct rmrb_field_check {",
            "    uint8_t   offset;          /* byte offset in the row */",
            "    uint8_t   size;            /* 1, 2 or 4 */",
            "    uint8_t   allowed;         /* bits that may be set: 0 for reserved fields */",
            "} rmrb_field_check;",
            ""]
    checks: list[tuple[int, int, int, str]] = []
    infos = []
    for s in fmt.SECTIONS:
        first = len(checks)
        pos = 0
        for f in s.fields:
            nbytes = fmt._CTYPE[f.ctype][2]
            if f.name.startswith("_pad"):
                checks.append((pos, nbytes, 0, f"{s.name}.{f.name}"))
            elif f.ref.startswith("flags:"):
                checks.append((pos, nbytes, int(f.ref[6:], 16), f"{s.name}.{f.name}"))
            pos += nbytes
        infos.append((s.row_size, int(s.debug), first, len(checks) - first, s.name))
    out += [f"#define RMRB_FIELD_CHECKS {len(checks)}u", "",
            "extern const RMRB_ROM rmrb_opinfo rmrb_opinfo_table[RMRB_OPINFO_SIZE];",
            "extern const RMRB_ROM rmrb_section_info rmrb_section_table[RMRB_SECTION_COUNT];",
            "extern const RMRB_ROM rmrb_field_check rmrb_field_checks[RMRB_FIELD_CHECKS];",
            "",
            "#ifdef RMRB_DEFINE_TABLES",
            "const RMRB_ROM rmrb_opinfo rmrb_opinfo_table[RMRB_OPINFO_SIZE] = {"]
    for n in range(size):
        o = ops.get(n)
        if o is None:
            out.append("    {0, 0, 0, 0, 0},")
            continue
        used = {part.split(":")[0] for part in o.operand.split()}
        operands = " | ".join(f"RMRB_OPERAND_{x}" for x in sorted(used)) or "0"
        nin, tin, tout = _stack(o)
        out.append(f"    {{RMRB_GROUP_{o.group.upper()}, {operands}, {nin}, {tin}, {tout}}}, /* 0x{n:02X} {o.name} */")
    out += ["};", "const RMRB_ROM rmrb_section_info rmrb_section_table[RMRB_SECTION_COUNT] = {"]
    out += [f"    {{{rs}, {dbg}, {first}, {n}}}, /* {name} */" for rs, dbg, first, n, name in infos]
    out += ["};", "const RMRB_ROM rmrb_field_check rmrb_field_checks[RMRB_FIELD_CHECKS] = {"]
    out += [f"    {{{o}, {n}, 0x{a:02X}u}}, /* {name} */" for o, n, a, name in checks]
    out += ["};", "#endif /* RMRB_DEFINE_TABLES */"]
    return out


PATHS = ("include/rmrb.h", "rmr/vm/c/rmrb.h")


def write(root) -> None:
    """Write both copies under the repository root."""
    from pathlib import Path
    text = header()
    for rel in PATHS:
        (Path(root) / rel).write_text(text)


if __name__ == "__main__":
    import sys
    from pathlib import Path
    if sys.argv[1:] == ["--write"]:
        write(Path(__file__).resolve().parents[2])
    else:
        sys.stdout.write(header())
