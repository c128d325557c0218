"""rmr.codegen: the compiler back end (ensemble program -> node program -> `.rmrb`).

Pipeline, one file per stage:

    ir.py        the node IR (immutable, typed); the VM executes it
    lower.py     CheckedProgram -> ir.Program (locality, sends, relays, goals)
    format.py    THE table: every section, every opcode, every constant
    encode.py    ir.Program -> bytes          decode.py   bytes -> ir.Program
    verify.py    checks bytes / IR before anything runs (E1xx diagnostics)
    disasm.py    readable text of a program (the golden-test oracle)
    driver.py    source or CheckedProgram -> (ir.Program, bytes) in one call
    cheader.py   include/rmrb.h and rmr/vm/c/rmrb.h (+ C tables), generated from format.py
    docgen.py    generated parts of docs/bytecode.md and docs/lowering.md

Docs: docs/bytecode.md (the format), docs/lowering.md (ensemble -> node).
Regenerate after changing format.py:
    python -m rmr.codegen.cheader --write && python -m rmr.codegen.docgen

May import: rmr.parser.ast (spans), rmr.typecheck.program (CheckedProgram),
rmr.diagnostics, rmr.profiles. Nothing here imports rmr.vm.
"""
