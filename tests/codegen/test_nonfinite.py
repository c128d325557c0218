"""Issue #11 C1: a NaN or infinite float constant is refused (E116) by the
verifier, so neither `rmr run` nor `rmrc disasm` gets to print it; printing a
non-finite float is safe anyway."""

from __future__ import annotations

import struct
import subprocess
import sys

import pytest

from rmr.codegen import format as fmt
from rmr.codegen.verify import verify
from rmr.vm.values import format_float
from tests.codegen.support import ROOT, compiled_ok
from tests.codegen.test_mutation import fix_crc

SOURCE = "type action go(robot, float). p(R). p(R) -o go(R, 1.5).\n"


def with_constant_word(word: int) -> bytes:
    data = bytearray(compiled_ok(SOURCE).bytecode)
    off, count, _ = fmt.DIRECTORY.unpack_from(data, fmt.HEADER.size + fmt.SECTION["CONSTANTS"].id * fmt.DIRECTORY.size)
    assert count == 1 and struct.unpack_from("<BxxxI", data, off) == (fmt.TYPE_CODES["float"], 0x3FC00000)
    struct.pack_into("<I", data, off + 4, word)
    return bytes(fix_crc(data))


@pytest.mark.parametrize("word", [0x7FC00000, 0x7F800000, 0xFF800000, 0x7F800001, 0xFFFFFFFF])
def test_verifier_refuses_non_finite_constant(word):
    e = verify(with_constant_word(word))
    assert e is not None and e.code == "E116" and e.section == "CONSTANTS"


@pytest.mark.parametrize("word", [0x7F7FFFFF, 0x00000001, 0x80000000])
def test_verifier_accepts_finite_edges(word):
    assert verify(with_constant_word(word)) is None


@pytest.mark.parametrize("word", [0x7FC00000, 0x7F800000])
@pytest.mark.parametrize("command", [["rmr.cli.rmr", "run", "{}", "--robots", "1"],
                                     ["rmr.cli.rmrc", "disasm", "{}"]])
def test_cli_exits_1_with_E116(tmp_path, word, command):
    path = tmp_path / "p.rmrb"
    path.write_bytes(with_constant_word(word))
    args = [sys.executable, "-m"] + [a.format(path) for a in command]
    r = subprocess.run(args, capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert r.returncode == 1, r.stderr
    assert "E116" in r.stderr and "internal error" not in r.stderr + r.stdout


def test_format_float_prints_non_finite_values():
    assert [format_float(x) for x in (float("nan"), float("inf"), float("-inf"))] == ["nan", "inf", "-inf"]
    assert format_float(1.5) == "1.5"
