"""Source to bytes in one call, for the CLI, the bench and the tests."""

from __future__ import annotations

from dataclasses import dataclass

from rmr.codegen import ir
from rmr.codegen.encode import EncodeError, encode
from rmr.codegen.lower import LoweringError, lower
from rmr.diagnostics import Diagnostic
from rmr.parser.ast import Span
from rmr.typecheck.program import CheckedProgram


@dataclass(frozen=True)
class Compiled:
    checked: CheckedProgram
    program: ir.Program | None        # None when there are errors
    bytecode: bytes | None
    diagnostics: tuple[Diagnostic, ...]

    @property
    def ok(self) -> bool:
        return self.bytecode is not None


def compile_checked(checked: CheckedProgram, debug: bool = True) -> Compiled:
    diags = tuple(checked.diagnostics)
    if not checked.ok:
        return Compiled(checked, None, None, diags)
    try:
        program = lower(checked)
        if not debug:
            program = program.stripped()
        data = encode(program)
    except LoweringError as e:
        return Compiled(checked, None, None, diags + (e.diagnostic,))
    except EncodeError as e:
        span = checked.main.statements[0].span if checked.main and checked.main.statements \
            else Span(checked.modules[-1].path if checked.modules else "<input>", 1, 1, 1, 1)
        return Compiled(checked, None, None, diags + (Diagnostic("E113", str(e), span),))
    return Compiled(checked, program, data, diags)


def compile_file(path: str, debug: bool = True, include_paths=()) -> Compiled:
    from rmr.typecheck import check_file
    return compile_checked(check_file(path, include_paths=include_paths), debug)


def compile_source(text: str, file: str = "<input>", debug: bool = True) -> Compiled:
    from rmr.typecheck import check_source
    return compile_checked(check_source(text, file), debug)
