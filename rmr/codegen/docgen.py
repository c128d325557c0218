"""Generated parts of docs/bytecode.md and docs/lowering.md.

Each generated block sits between `<!-- BEGIN GENERATED: key -->` and
`<!-- END GENERATED: key -->`; `python -m rmr.codegen.docgen` rewrites them
in place and the tests fail when a doc differs from what this produces.
"""

from __future__ import annotations

import os
import re

from rmr.codegen import format as fmt

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

# docs/lowering.md examples: (key, program text); the doc shows their disassembly.
EXAMPLES = {
    "comprehension": """\
!edge(r1, r2). !edge(r1, r3).
online(r1, l1).
online(A, L) :- {B | edge(A, B) | ready(B, A)}.
""",
    "relay": """\
!edge(r1, r2).
waiting(r1). free(r2, middle).
waiting(A), !edge(A, B), !free(B, X) -o moveto(A, X).
""",
}


def sections_table() -> str:
    out = ["| id | section | kind | row bytes | meaning |", "| --- | --- | --- | --- | --- |"]
    for s in fmt.SECTIONS:
        size = s.row_size if s.kind == "table" else ("4 (word)" if s.kind == "code" else "1 (byte)")
        out.append(f"| {s.id} | `{s.name}` | {s.kind}{' (debug)' if s.debug else ''} | {size} | {s.meaning} |")
    return "\n".join(out)


def rows_tables() -> str:
    out = []
    for title, fields in (("header", fmt.HEADER_FIELDS), ("directory entry", fmt.DIRECTORY_FIELDS)):
        out += [f"**{title}**", "", "| field | type | meaning |", "| --- | --- | --- |"]
        out += [f"| `{f.name}` | {f.ctype} | {f.meaning} |" for f in fields]
        out.append("")
    for s in fmt.SECTIONS:
        if s.kind != "table":
            continue
        out += [f"**{s.name}** ({s.row_size} bytes per row)", "", "| field | type | meaning |",
                "| --- | --- | --- |"]
        out += [f"| `{f.name}` | {f.ctype} | {f.meaning} |" for f in s.fields]
        out.append("")
    return "\n".join(out).rstrip()


def opcodes_table() -> str:
    out = ["| number | opcode | group | operands | stack | meaning |", "| --- | --- | --- | --- | --- | --- |"]
    for o in fmt.OPCODES:
        out.append(f"| 0x{o.number:02X} | `{o.name}` | {o.group} | {o.operand or '-'} | "
                   f"{o.stack.replace('>', ' → ') or '-'} | {o.meaning} |")
    return "\n".join(out)


def limits_table() -> str:
    rows = [("MAX_STACK", fmt.MAX_STACK, "evaluation stack, values"),
            ("MAX_REGS", fmt.MAX_REGS, "registers per rule or assertion"),
            ("MAX_ARITY", fmt.MAX_ARITY, "arguments per predicate"),
            ("MAX_INDEX16", fmt.MAX_INDEX16, "largest predicate, constant, string or goal id"),
            ("MAX_COMP_DEPTH", fmt.MAX_COMP_DEPTH, "nesting of comprehensions"),
            ("ENSURE_CONST", f"0x{fmt.ENSURE_CONST:04X}", "an ENSURES argument source with this bit "
             "set is a constant id (low 15 bits, so at most 32767); else an action-parameter index"),
            ("HEADER_SIZE", fmt.HEADER_SIZE, "bytes before the first section")]
    return "\n".join(["| limit | value | meaning |", "| --- | --- | --- |"]
                     + [f"| `{n}` | {v} | {m} |" for n, v, m in rows])


def example(key: str) -> str:
    from rmr.codegen.disasm import disassemble
    from rmr.codegen.driver import compile_source
    c = compile_source(EXAMPLES[key], f"{key}.rmr")
    assert c.ok, [d.message for d in c.diagnostics]
    return "```rmr\n" + EXAMPLES[key] + "```\n\n```text\n" + _rules_part(disassemble(c.program)) + "```"


def _rules_part(text: str) -> str:
    """The program's own predicates and its rules (the prelude's are left out)."""
    blocks = text.strip().split("\n\n")
    out = []
    in_rules = False
    for b in blocks:
        if b.startswith("predicates"):
            head, *rows = b.splitlines()
            out.append("\n".join(["predicates (the program's own)"] + [r for r in rows if "interface" not in r]))
        elif b.startswith("rules"):
            in_rules = True
        elif b.startswith("assertions"):
            in_rules = False
        if in_rules:
            out.append(b)
    return "\n\n".join(out) + "\n"


GENERATORS = {
    "sections": sections_table,
    "rows": rows_tables,
    "opcodes": opcodes_table,
    "limits": limits_table,
    "example comprehension": lambda: example("comprehension"),
    "example relay": lambda: example("relay"),
}

_BLOCK = re.compile(r"(<!-- BEGIN GENERATED: (.+?) -->\n)(.*?)(<!-- END GENERATED: \2 -->)", re.S)


def render(text: str) -> str:
    return _BLOCK.sub(lambda m: m.group(1) + GENERATORS[m.group(2)]() + "\n" + m.group(4), text)


DOCS = ("docs/bytecode.md", "docs/lowering.md")


def main() -> None:
    for rel in DOCS:
        path = os.path.join(ROOT, rel)
        with open(path, encoding="utf-8") as f:
            text = f.read()
        new = render(text)
        if new != text:
            with open(path, "w", encoding="utf-8") as f:
                f.write(new)
            print(f"updated {rel}")


if __name__ == "__main__":
    main()
