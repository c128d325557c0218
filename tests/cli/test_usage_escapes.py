"""click's usage errors quote the command line back: both groups (`rmr` and
`rmrc`, one definition in rmr/cli/base.py) print them with control
characters escaped, as the diagnostics print file names. Found by the cli
fuzzer with RMR_FUZZ_CLI_RMRC=1 (`rmrc explain E207 x\\x17`)."""

from __future__ import annotations

import os
import sys

import pytest
from click.testing import CliRunner

from rmr.cli.rmr import rmr
from rmr.cli.rmrc import rmrc
from tests.cli.test_no_color import on_a_terminal
from tests.fuzz import RAW_CONTROL

CASES = [
    (rmrc, ["explain", "E207", "x\x17"], r"(x\x17)"),
    (rmrc, ["explain", "E2\x0007"], r"`E2\x0007`"),
    (rmrc, ["explain", "\x1b[31m"], r"`\x1b[31m`"),          # not dropped either
    (rmrc, ["explain", "\u2028\x85"], r"`\u2028\x85`"),
    (rmrc, ["disasm", "a.rmrb", "b\x07"], r"(b\x07)"),
    (rmrc, ["no\x1bsuch"], r"no\x1bsuch"),
    (rmr, ["run", "x", "extra\x17"], r"(extra\x17)"),
    (rmr, ["run", "--bogus\x07", "x"], r"--bogus\x07"),
    # a NUL in a path (click.Path stat()ed it: ValueError, exit 3; found by
    # the cli fuzzer, tests/fuzz/crashes/cli/4ff736f99b15c483.bin)
    (rmrc, ["compile", "\x00"], r"\x00 contains a NUL byte"),
    (rmrc, ["compile", "samples/token_ring.rmr", "-o", "x\x00.rmrb"], r"x\x00.rmrb contains a NUL"),
    (rmrc, ["check", "a\x00b"], r"a\x00b contains a NUL byte"),
    (rmrc, ["disasm", "a\x00b"], r"a\x00b contains a NUL byte"),
    (rmrc, ["fmt", "a\x00b"], r"a\x00b contains a NUL byte"),
    (rmrc, ["verify", "a\x00b"], r"a\x00b contains a NUL byte"),
    (rmr, ["run", "samples/token_ring.rmr", "-I", "d\x00"], r"d\x00 contains a NUL byte"),
    (rmr, ["run", "samples/token_ring.rmr", "--replay-choices", "c\x00"], r"c\x00 contains a NUL"),
]


@pytest.mark.parametrize("group,args,shown", CASES, ids=[repr(c[1]) for c in CASES])
def test_a_usage_error_prints_the_argument_escaped(group, args, shown):
    result = CliRunner().invoke(group, args)
    assert result.exit_code == 2, result.output
    assert not RAW_CONTROL.search(result.output), repr(result.output)
    assert shown in result.output, repr(result.output)
    assert "Usage:" in result.output and "Error:" in result.output


def test_on_a_terminal_no_escape_sequence_reaches_it():
    """On a terminal click keeps ESC sequences: the raw `\\x1b[2J` (clear the
    screen) would act; it is printed as text."""
    out = on_a_terminal(["-m", "rmr.cli.rmrc", "explain", "\x1b[2J"], dict(os.environ))
    assert b"\x1b[2J" not in out and rb"`\x1b[2J`" in out, out
