"""The bytecode verifier: nothing runs before every byte has been checked.

`verify(data)` returns None for a valid file, else the first `BytecodeError`
(code E1xx, section, byte offset, message). The decoder calls the checkers
of rmr.codegen.valid while it reads, so a program that `decode` returns has passed every
check: header, directory layout, CRC, every offset, length, id, type code,
flag mask and operand, register binding and the typed stack depth of all
code. No input raises anything but `BytecodeError`.
"""

from __future__ import annotations

from rmr.codegen import ir
from rmr.codegen.decode import decode
from rmr.codegen.valid import BytecodeError, CodeChecker, Where

__all__ = ["BytecodeError", "CodeChecker", "Where", "verify", "verify_program"]


def verify(data: bytes) -> BytecodeError | None:
    try:
        decode(data)
    except BytecodeError as e:
        return e
    return None


def verify_program(program: ir.Program) -> BytecodeError | None:
    """Check an IR program by encoding it and verifying the bytes."""
    from rmr.codegen.encode import EncodeError, encode
    try:
        return verify(encode(program))
    except EncodeError as e:
        return BytecodeError("E113", "IR", 0, str(e))
