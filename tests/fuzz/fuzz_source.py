"""Fuzzer `source`: .rmr text through `rmrc check`, `rmrc compile`,
`rmrc disasm`, `rmr run` and the formatter.

Oracles, beyond "no exit 3, no traceback, no raw control bytes":
* whatever checks clean compiles (only the target-fit errors E110/E111 may
  refuse it) and the bytecode passes `rmrc disasm`;
* formatting is idempotent and keeps the program's diagnostic codes;
* no output shows the contents of a file outside the project (a canary in
  the environment and /etc/passwd's first field stand for secrets).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from tests.fuzz import Finding, cli

NAME = "source"
MAX_LEN = 256 * 1024
ROOT = Path(__file__).resolve().parents[2]
CANARY = "rmr-fuzz-canary-5d1e7f"
TOKENS = [t.encode() for t in (
    "p", "q", "r", "location", "neighbor", "go", "R", "S", "X", "Y", "_", "r1", "s", "t",
    "(", ")", "{", "}", "|", ",", ".", "!", "?", "-o", ":-", "=", "!=", "<", "<=", ">", ">=",
    "+", "-", "*", "/", "%", "and", "or", "not", "true", "false", "type", "action", "ensures",
    "assert", "include", "robot", "int", "float", "bool", "atom", "area", "string",
    "0", "1", "-1", "2147483647", "2147483648", "1.5", "1e-50", "1e39", "0.0", "3.5e38",
    '"s"', '""', '"\\n"', "//", "/*", "*/", "\n", " ", "\t", "\r", "\r\n", "\x0c", "\x00",
    "\u2028", "\x1b", "é", "(X + ", "not ", "{X | p(R, X) | ", 'include "lib.rmr".',
    'include "/etc/passwd".', 'include "/proc/self/environ".', 'include "../outside.rmr".',
    'include "sub/inner.rmr".', "type action go(robot, float).", "type f(robot, int).",
)]

REPRODUCERS = [
    "n(R, 1).\nn(R, X), Y = X" + " + 1" * 990 + " -o m(R, Y).\n?m(r1, 0).\n",
    "b(R, true).\nb(R, X), Y = " + "not " * 990 + "X -o c(R, Y).\n",
    "n(R, 1).\nn(R, X) -o m(R, " + "(X + " * 47 + "1" + ")" * 47 + ").\n",
    "type action go(robot, float).\np(R).\np(R) -o go(R, 1.5).\n",
    "p(R).\x0cq(R -o r(R).\n",
    "// a\r",
    "p(R). // hidden\rq(R -o r(R).\n",
    'include "/etc/passwd".\n',
    'include "/proc/self/environ".\n',
    "f(R, 1e-50).\n",
]

_DIR: Path | None = None


def seeds() -> list[bytes]:
    files = sorted(ROOT.glob("samples/*.rmr")) + sorted(ROOT.glob("tests/programs/**/*.rmr")) \
        + sorted(ROOT.glob("stdlib/*.rmr"))
    return [p.read_bytes() for p in files] + [s.encode() for s in REPRODUCERS]


def _project() -> Path:
    """A per-process project: p.rmr is the input, beside an includable lib
    and a file outside the project that must stay unread."""
    global _DIR
    if _DIR is None:
        base = Path(tempfile.mkdtemp(prefix="rmr-fuzz-"))
        _DIR = base / "proj"
        (_DIR / "sub").mkdir(parents=True)
        (_DIR / "lib.rmr").write_text("lib(R).\n")
        (_DIR / "sub" / "inner.rmr").write_text("inner(R).\n")
        (base / "outside.rmr").write_text(f"// {CANARY}\noutside(R).\n")
        os.environ["RMR_FUZZ_CANARY"] = CANARY
    return _DIR


def _no_leak(out: str, what: str):
    if CANARY in out or "root:x:0:0" in out:
        raise Finding("leak", f"{what} printed the contents of a file outside the project:\n{out[-1500:]}",
                      f"{what} leaks file contents")


def one(data: bytes):
    d = _project()
    src = d / "p.rmr"
    src.write_bytes(data)
    out = d / "p.rmrb"
    if out.exists():
        out.unlink()
    check = cli("rmrc", ["check", str(src)], allowed=(0, 1))
    _no_leak(check.output, "rmrc check")
    compiled = None
    if check.exit_code == 0:
        compiled = cli("rmrc", ["compile", str(src), "-o", str(out), "--target", "pibot"],
                       allowed=(0, 1))
        _no_leak(compiled.output, "rmrc compile")
        if compiled.exit_code != 0 and not compiled.codes <= {"E110", "E111"} | {
                c for c in compiled.codes if c.startswith("W")}:
            raise Finding("check-compile", "the program checks clean but does not compile:\n"
                          + compiled.output[-2000:], "checks clean but does not compile: "
                          + ",".join(sorted(c for c in compiled.codes if c.startswith("E"))))
        if compiled.exit_code == 0:
            cli("rmrc", ["disasm", str(out)], allowed=(0,))
            cli("rmr", ["run", str(out), "--robots", "2", "--until", "5", "--work-budget", "2000"],
                allowed=(0, 1))
    _formatting(data, str(src))
    return (check.exit_code, compiled.exit_code if compiled else None, check.codes)


def _formatting(data: bytes, path: str):
    from rmr.parser.formatter import FormatError, format_source
    from rmr.parser.parse import decode_source
    from rmr.typecheck import check_source
    text, _ = decode_source(data, path)
    if text is None:
        return
    try:
        once = format_source(text, path)      # the worker times it (CPU seconds)
    except FormatError:
        return
    twice = format_source(once, path)
    if twice != once:
        raise Finding("fmt", f"formatting is not idempotent: {once[-300:]!r} -> {twice[-300:]!r}",
                      "fmt not idempotent")
    before = {d.code for d in check_source(text, path).diagnostics if d.is_error}
    after = {d.code for d in check_source(once, path).diagnostics if d.is_error}
    if before != after:
        raise Finding("fmt", f"formatting changed the errors {sorted(before)} -> {sorted(after)}",
                      f"fmt changes errors {sorted(before ^ after)}")
