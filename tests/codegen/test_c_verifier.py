"""The C verifier (rmr/vm/c/verify.c) refuses exactly the files the Python
verifier refuses, with the same E1xx code and byte offset, and accepts the
rest. verify.c is built into a shared library here with gcc (independent of
the C VM extension) and called through ctypes."""

from __future__ import annotations

import ctypes
import shutil
import struct
import subprocess

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rmr.codegen import format as fmt
from rmr.codegen.encode import encode
from rmr.codegen.verify import verify
from tests.codegen.irgen import ir_programs
from tests.codegen.support import ROOT, compiled_ok
from tests.codegen.test_mutation import CORPUS, fix_crc, mutants

CDIR = ROOT / "rmr" / "vm" / "c"

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed")


class VerifyError(ctypes.Structure):
    _fields_ = [("offset", ctypes.c_uint32), ("section", ctypes.c_char_p), ("message", ctypes.c_char_p)]


@pytest.fixture(scope="module")
def cverify(tmp_path_factory):
    lib = tmp_path_factory.mktemp("cverify") / "libverify.so"
    subprocess.run(["gcc", "-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Werror", "-pedantic", "-shared", "-fPIC",
                    str(CDIR / "verify.c"), "-o", str(lib)], check=True, capture_output=True)
    so = ctypes.CDLL(str(lib))
    so.rmr_verify.argtypes = [ctypes.c_char_p, ctypes.c_uint32, ctypes.POINTER(VerifyError)]
    so.rmr_verify.restype = ctypes.c_int
    so.rmr_crc32.argtypes = [ctypes.c_char_p, ctypes.c_uint32, ctypes.c_uint32]
    so.rmr_crc32.restype = ctypes.c_uint32

    def run(data: bytes) -> tuple[str, int] | None:
        err = VerifyError()
        code = so.rmr_verify(data, len(data), ctypes.byref(err))
        if code == 0:
            return None
        assert err.message, "a refusal always has a message"
        return f"E{code}", err.offset
    run.crc32 = so.rmr_crc32
    return run


def python_verdict(data: bytes) -> tuple[str, int] | None:
    e = verify(data)
    return None if e is None else (e.code, e.offset)


def same_verdict(cverify, data: bytes) -> None:
    assert cverify(data) == python_verdict(data)


def test_corpus_is_accepted(cverify):
    assert len(CORPUS) >= 10
    for data in CORPUS:
        assert cverify(data) is None


def test_crc_matches_zlib(cverify):
    import zlib
    for data in CORPUS[:4] + [b"", b"abc"]:
        zeroed = data[:fmt.CRC_OFFSET] + b"\0\0\0\0" + data[fmt.CRC_OFFSET + 4:] if len(data) >= 20 else data
        assert cverify.crc32(data, len(data), fmt.CRC_OFFSET) == zlib.crc32(zeroed)


@pytest.mark.parametrize("word,code", [(0x7FC00000, "E116"), (0x7F800000, "E116"), (0x3FC00000, None)])
def test_non_finite_constant(cverify, word, code):
    data = bytearray(compiled_ok("type action go(robot, float). p(R). p(R) -o go(R, 1.5).\n").bytecode)
    off = fmt.DIRECTORY.unpack_from(data, fmt.HEADER.size + fmt.SECTION["CONSTANTS"].id * fmt.DIRECTORY.size)[0]
    struct.pack_into("<I", data, off + 4, word)
    data = bytes(fix_crc(data))
    assert cverify(data) == python_verdict(data)
    assert (cverify(data) or (None,))[0] == code


def test_short_and_empty_inputs(cverify):
    for data in (b"", b"R", b"RMRB", b"RMRB" + bytes(16), b"XMRB" + bytes(300), CORPUS[0][:fmt.HEADER_SIZE]):
        same_verdict(cverify, data)


@settings(max_examples=400)
@given(mutants())
def test_mutants_of_samples_same_verdict(cverify, data):
    same_verdict(cverify, data)


@settings(max_examples=200)
@given(mutants(ir_programs().map(encode)))
def test_mutants_of_generated_ir_same_verdict(cverify, data):
    same_verdict(cverify, data)


@settings(max_examples=100)
@given(ir_programs().map(encode))
def test_generated_ir_is_accepted(cverify, data):
    assert cverify(data) is None


@st.composite
def code_mutants(draw):
    """Mutate instruction words and table fields only, CRC fixed: the deep checks."""
    data = bytearray(draw(st.sampled_from(CORPUS)))
    name = draw(st.sampled_from(("CODE", "CODE", "CODE", "RULES", "ASSERTIONS", "PREDICATES", "CONSTANTS",
                                 "ENSURES", "GOALS", "FACTS", "DATA", "DEBUG_RULES", "DEBUG_STRINGS")))
    off, _, nbytes = fmt.DIRECTORY.unpack_from(data, fmt.HEADER.size + fmt.SECTION[name].id * fmt.DIRECTORY.size)
    if nbytes == 0:
        return bytes(data)
    for _ in range(draw(st.integers(1, 3))):
        at = off + draw(st.integers(0, nbytes - 1))
        if draw(st.booleans()):
            data[at] = draw(st.sampled_from((0, 1, 2, 0xFF, 0x80, 0x10, 0x30, 0x38, data[at] ^ 1)))
        else:
            data[at] ^= 1 << draw(st.integers(0, 7))
    return bytes(fix_crc(data))


@settings(max_examples=400)
@given(code_mutants())
def test_deep_mutants_same_verdict(cverify, data):
    same_verdict(cverify, data)


@pytest.mark.fuzz
@settings(max_examples=20000)
@given(st.one_of(mutants(), code_mutants(), mutants(ir_programs().map(encode))))
def test_mutants_same_verdict_long(cverify, data):
    same_verdict(cverify, data)
