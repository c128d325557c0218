"""Fuzzer `bytecode`: .rmrb files, with the CRC fixed up after every
mutation (so that mutants reach the checks behind it), through the Python
decoder/verifier (`rmrc disasm`) and VM (`rmr run`).

Oracles, beyond "no exit 3, no traceback, no raw control bytes": `verify`
and `rmrc disasm` agree, and a file the verifier accepts runs (exit 0 or 1).
"""

from __future__ import annotations

import struct
import tempfile
import zlib
from pathlib import Path

from tests.fuzz import Finding, cli

NAME = "bytecode"
MAX_LEN = 1 << 20
ROOT = Path(__file__).resolve().parents[2]
WORDS = [0, 1, 2, 3, 4, 0x7F, 0x80, 0xFF, 0x100, 0xFFFE, 0xFFFF, 0x10000, 0x7FFFFFFF, 0x80000000,
         0xFFFFFFFF, 0x7FC00000, 0x7F800000, 0xFF800000, 0x00000001, 0x3F800000, 0x80000001]

_DIR: Path | None = None


def fix_crc(data: bytes) -> bytes:
    from rmr.codegen import format as fmt
    if len(data) < fmt.CRC_OFFSET + 4:
        return data
    b = bytearray(data)
    b[fmt.CRC_OFFSET:fmt.CRC_OFFSET + 4] = b"\0\0\0\0"
    b[fmt.CRC_OFFSET:fmt.CRC_OFFSET + 4] = struct.pack("<I", zlib.crc32(b))
    return bytes(b)


def seeds() -> list[bytes]:
    from rmr.codegen.driver import compile_source
    out = []
    files = sorted(ROOT.glob("samples/*.rmr")) + sorted(ROOT.glob("tests/programs/valid/*.rmr"))
    for p in files:
        for debug in (True, False):
            c = compile_source(p.read_text(), str(p), debug=debug)
            if c.ok:
                out.append(c.bytecode)
    for src in ("type action go(robot, float).\np(R).\np(R) -o go(R, 1.5).\n",
                "p(R, 1).\np(R, X), X < 3, Y = X + 1 -o p(R, Y), {S | !q(R, S) | t(R, S)}.\n"
                "!q(R, a).\n?t(r1, a).\n"):
        c = compile_source(src, "seed.rmr")
        if c.ok:
            out.append(c.bytecode)
    return out


def mutate(data: bytes, rng) -> bytes:
    """Word-level edits (interesting values at aligned offsets, mostly
    inside the sections), then the CRC is fixed."""
    b = bytearray(data)
    for _ in range(rng.choice([1, 1, 2, 3, 8])):
        n = len(b) // 4
        if n == 0:
            break
        i = rng.randrange(n) * 4
        op = rng.randrange(6)
        if op == 0:
            b[i:i + 4] = struct.pack("<I", rng.choice(WORDS))
        elif op == 1:
            b[i + rng.randrange(4)] ^= 1 << rng.randrange(8)
        elif op == 2:
            word = struct.unpack_from("<I", b, i)[0]
            b[i:i + 4] = struct.pack("<I", (word + rng.choice([-1, 1, -2, 2, 0x100, -0x100])) & 0xFFFFFFFF)
        elif op == 3:
            b[i + rng.randrange(4)] = rng.randrange(256)
        elif op == 4:                                       # duplicate a word over another
            j = rng.randrange(n) * 4
            b[j:j + 4] = b[i:i + 4]
        else:                                               # a byte of a field (u8/u16 layouts)
            b[i + rng.randrange(4)] = rng.choice([0, 1, 0x7F, 0x80, 0xFE, 0xFF])
    return fix_crc(bytes(b))


def _path() -> Path:
    global _DIR
    if _DIR is None:
        _DIR = Path(tempfile.mkdtemp(prefix="rmr-fuzz-bc-"))
    return _DIR / "p.rmrb"


def one(data: bytes):
    from rmr.codegen.verify import verify
    path = _path()
    path.write_bytes(data)
    refused = verify(data)
    dis = cli("rmrc", ["disasm", str(path)], allowed=(0, 1))
    if (refused is None) != (dis.exit_code == 0):
        raise Finding("verify-disasm", f"verify says {refused}, `rmrc disasm` exits {dis.exit_code}",
                      "verify and disasm disagree")
    if refused is not None:
        return ("refused", refused.code, refused.section.split(" ")[0])
    run = cli("rmr", ["run", str(path), "--robots", "2", "--until", "5", "--work-budget", "2000"],
              allowed=(0, 1))
    return ("accepted", run.exit_code, run.codes)
