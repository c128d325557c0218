"""include/rmrb.h, generated from format.py: `python -m rmr.codegen.cheader > include/rmrb.h`."""

from __future__ import annotations

from rmr.codegen import format as fmt
from rmr.codegen.ir import TYPES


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
        " * GENERATED from rmr/codegen/format.py by `python -m rmr.codegen.cheader`; do not edit.",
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
        "",
        "/* value types */",
    ]
    out += [f"#define RMRB_TYPE_{t.upper()} {i}u" for i, t in enumerate(TYPES)]
    out += ["", "/* flags */"]
    for name in sorted(n for n in vars(fmt) if n.split("_")[0] in ("PRED", "RULE", "ASSERT", "MATCH", "ENSURE")
                       and isinstance(getattr(fmt, n), int)):
        out.append(f"#define RMRB_{name} 0x{getattr(fmt, name):02X}u")
    out += ["", "/* sections: index into rmrb_header.sections */"]
    out += [f"#define RMRB_SECTION_{s.name} {s.id}u /* {s.meaning} */" for s in fmt.SECTIONS]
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
    out += ["", "#endif /* RMRB_H */", ""]
    return "\n".join(out)


if __name__ == "__main__":
    import sys
    sys.stdout.write(header())
