"""`rmrc fmt -` (stdin to stdout) and `rmrc fmt --diff`."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MESSY = "location(R,s).\n?location(R,  t).\nlocation(R,L),L=s -o moveto(R,t).\n"
CANON = "location(R, s).\n?location(R, t).\nlocation(R, L), L = s -o moveto(R, t).\n"


def rmrc(*args, stdin: str | bytes | None = None, cwd=None):
    data = stdin.encode() if isinstance(stdin, str) else stdin
    r = subprocess.run([sys.executable, "-m", "rmr.cli.rmrc", *args], cwd=cwd, input=data,
                       capture_output=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    return r.returncode, r.stdout.decode(), r.stderr.decode()


def test_stdin_to_stdout():
    code, out, err = rmrc("fmt", "-", stdin=MESSY)
    assert (code, out, err) == (0, CANON, "")
    assert rmrc("fmt", "-", stdin=CANON)[:2] == (0, CANON)           # idempotent


def test_stdin_with_syntax_errors_reports_and_prints_nothing():
    code, out, err = rmrc("fmt", "-", stdin="location(R, ) -o moveto(R, t).\n")
    assert code == 1 and out == ""
    assert "<stdin>:1:13: error[E004]" in err and "Traceback" not in err
    code, out, err = rmrc("fmt", "-", stdin=b"\x00\x01")
    assert code == 1 and out == "" and "E005" in err


def test_stdin_check():
    code, out, err = rmrc("fmt", "--check", "-", stdin=MESSY)
    assert code == 1 and out == "" and "would reformat <stdin>" in err
    assert rmrc("fmt", "--check", "-", stdin=CANON)[0] == 0


def test_diff_prints_a_unified_diff_and_changes_nothing(tmp_path):
    f = tmp_path / "a.rmr"
    f.write_text(MESSY)
    code, out, err = rmrc("fmt", "--diff", str(f))
    assert code == 0 and f.read_text() == MESSY
    assert out.splitlines()[:3] == [f"--- {f} (original)", f"+++ {f} (formatted)",
                                    "@@ -1,3 +1,3 @@"]
    assert "\n-location(R,s).\n" in out and "\n+location(R, s).\n" in out
    if shutil.which("patch"):                     # the diff, applied, gives the canonical text
        patched = tmp_path / "patched.rmr"
        patched.write_text(MESSY)
        p = subprocess.run(["patch", "-s", str(patched)], input=out, text=True,
                           capture_output=True)
        assert p.returncode == 0, p.stderr
        assert patched.read_text() == CANON
    assert rmrc("fmt", "--diff", "--check", str(f))[0] == 1
    f.write_text(CANON)
    assert rmrc("fmt", "--diff", str(f))[:2] == (0, "")


def test_diff_from_stdin():
    code, out, _ = rmrc("fmt", "--diff", "-", stdin=MESSY)
    assert code == 0 and out.startswith("--- <stdin> (original)\n+++ <stdin> (formatted)\n")


def test_stdin_given_twice_is_a_usage_error():
    code, _, err = rmrc("fmt", "-", "-", stdin=MESSY)
    assert code == 2 and "once" in err
