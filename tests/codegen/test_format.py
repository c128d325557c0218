"""The format table is the single source: header, docs and codecs agree with it."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from rmr.codegen import cheader, docgen
from rmr.codegen import format as fmt
from tests.codegen.support import ROOT, UPDATE


def test_c_header_is_generated_from_the_table():
    text = cheader.header()
    if UPDATE:
        cheader.write(ROOT)
    for rel in cheader.PATHS:       # the documented copy and the one the C VM compiles
        assert (ROOT / rel).read_text() == text, f"{rel} is stale: python -m rmr.codegen.cheader --write"
    for o in fmt.OPCODES:
        assert f"#define RMRB_OP_{o.name} 0x{o.number:02X}u" in text
    for s in fmt.SECTIONS:
        assert f"#define RMRB_SECTION_{s.name} {s.id}u" in text


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed")
def test_c_header_compiles_and_matches_the_layout(tmp_path):
    src = tmp_path / "check.c"
    checks = [f"    if (sizeof(rmrb_{s.name.lower()}) != {s.row_size}) return 1;"
              for s in fmt.SECTIONS if s.kind == "table"]
    src.write_text('#include <stddef.h>\n#include "rmrb.h"\nint main(void) {\n'
                   f"    if (sizeof(rmrb_header) != {fmt.HEADER_SIZE}) return 1;\n"
                   "    if (offsetof(rmrb_header, crc32) != RMRB_CRC_OFFSET) return 1;\n"
                   + "\n".join(checks) + "\n    return 0;\n}\n")
    exe = tmp_path / "check"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Werror", "-pedantic", f"-I{ROOT / 'include'}",
                    str(src), "-o", str(exe)], check=True, capture_output=True)
    assert subprocess.run([str(exe)]).returncode == 0


@pytest.mark.parametrize("rel", docgen.DOCS)
def test_docs_are_generated_from_the_table(rel):
    path = ROOT / rel
    text = path.read_text()
    rendered = docgen.render(text)
    if UPDATE:
        path.write_text(rendered)
    assert rendered == text, f"{rel} is stale: python -m rmr.codegen.docgen"


def test_every_opcode_is_documented_once():
    doc = (ROOT / "docs" / "bytecode.md").read_text()
    for o in fmt.OPCODES:
        assert doc.count(f"| `{o.name}` |") == 1


def test_table_invariants():
    numbers = [o.number for o in fmt.OPCODES]
    assert len(numbers) == len(set(numbers)) and all(0 < n < 256 for n in numbers)
    assert fmt.HEADER_SIZE % 4 == 0 and fmt.HEADER.size == 20
    for s in fmt.SECTIONS:
        assert s.kind != "table" or s.row_size % 4 == 0
    assert fmt.MAX_STACK >= fmt.MAX_ARITY + 8


def test_lowering_doc_shows_both_examples():
    doc = (ROOT / "docs" / "lowering.md").read_text()
    assert "SEND       ready" in doc
    assert 'relay of rule 0 at B' in doc and "MATCH      free@rule0" in doc


C_READER = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "rmrb.h"

/* Reads a .rmrb in place through the generated structs: no parsing code. */
int main(int argc, char **argv) {
    static uint32_t buf[1 << 16];
    FILE *f = fopen(argv[1], "rb");
    size_t n;
    const rmrb_header *h = (const rmrb_header *)buf;
    const uint8_t *base = (const uint8_t *)buf;
    const rmrb_predicates *preds;
    const rmrb_rules *rules;
    const rmrb_strings *strings;
    const uint8_t *data;
    uint32_t i, j;
    if (argc < 2 || !f) return 2;
    n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    if (n < RMRB_HEADER_SIZE || h->magic != RMRB_MAGIC || h->version != RMRB_VERSION) return 3;
    preds = (const rmrb_predicates *)(base + h->sections[RMRB_SECTION_PREDICATES].offset);
    rules = (const rmrb_rules *)(base + h->sections[RMRB_SECTION_RULES].offset);
    strings = (const rmrb_strings *)(base + h->sections[RMRB_SECTION_STRINGS].offset);
    data = base + h->sections[RMRB_SECTION_DATA].offset;
    for (i = 0; i < h->sections[RMRB_SECTION_PREDICATES].count; i++) {
        printf("p%u", (unsigned)i);
        for (j = 0; j < preds[i].arity; j++) printf(" %u", (unsigned)data[preds[i].types + j]);
        if (preds[i].flags & RMRB_PRED_INTERFACE)
            printf(" %s", (const char *)(data + strings[preds[i].interface].offset));
        printf("\n");
    }
    for (i = 0; i < h->sections[RMRB_SECTION_RULES].count; i++) {
        const uint32_t *code = (const uint32_t *)(base + h->sections[RMRB_SECTION_CODE].offset);
        uint32_t first = code[rules[i].body];
        printf("r%u %u %u\n", (unsigned)i, (unsigned)RMRB_INSTR_OP(first), (unsigned)RMRB_INSTR_B(first));
    }
    return 0;
}
"""


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed")
def test_a_c_program_reads_the_bytecode_in_place(tmp_path):
    from rmr.codegen.decode import decode
    from tests.codegen.support import compile_rel
    c = compile_rel(ROOT / "samples" / "relay.rmr")
    (tmp_path / "prog.rmrb").write_bytes(c.bytecode)
    (tmp_path / "reader.c").write_text(C_READER)
    exe = tmp_path / "reader"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Werror", f"-I{ROOT / 'include'}",
                    str(tmp_path / "reader.c"), "-o", str(exe)], check=True, capture_output=True)
    out = subprocess.run([str(exe), str(tmp_path / "prog.rmrb")], capture_output=True, text=True)
    assert out.returncode == 0
    p = decode(c.bytecode)
    want = []
    for pr in p.predicates:
        line = f"p{pr.id} " + " ".join(str(fmt.TYPE_CODES[t]) for t in pr.types)
        want.append(line + (f" {p.strings[pr.interface]}" if pr.interface is not None else ""))
    for r in p.rules:
        want.append(f"r{r.id} {fmt.OPCODE['MATCH'].number} {r.body[0].pred}")
    assert out.stdout.splitlines() == want
