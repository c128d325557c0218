"""The checker: resolves includes and the stdlib prelude, builds the symbol
table, infers predicate signatures by unification, and reports every
semantic error of the program with a registered code.

Owns: `check_file`, `check_source`, `CheckedProgram` (program.py).
Imports: rmr.parser, rmr.diagnostics.
"""

from rmr.typecheck.checker import check_file, check_source, prelude_path, stdlib_dir
from rmr.typecheck.program import TYPES, CheckedProgram, Module, PredicateInfo, Reference

__all__ = ["CheckedProgram", "Module", "PredicateInfo", "Reference", "TYPES", "check_file",
           "check_source", "prelude_path", "stdlib_dir"]
