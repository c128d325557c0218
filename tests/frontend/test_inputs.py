"""Bad input of every kind gets a clean diagnostic; the CLI's exit codes and
output formats are what the docs promise."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from rmr.diagnostics import CODES
from rmr.parser import parse
from rmr.parser.parse import MAX_FILE_BYTES
from rmr.typecheck import check_file, check_source

SAMPLES = sorted((Path(__file__).parents[2] / "samples").glob("*.rmr"))


def rmrc(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "rmr.cli.rmrc", *args], capture_output=True,
                          text=True, cwd=cwd)


def test_huge_file(tmp_path):
    big = tmp_path / "big.rmr"
    big.write_bytes(b"location(R, s).\n" * (MAX_FILE_BYTES // 16 + 1))
    codes = [d.code for d in check_file(str(big)).diagnostics]
    assert codes == ["E006"]


def test_samples_check_clean_of_errors():
    assert SAMPLES, "samples/ must hold the thesis programs"
    r = rmrc("check", *map(str, SAMPLES))
    assert r.returncode == 0, r.stdout + r.stderr


def test_text_output_has_location_caret_and_notes(tmp_path):
    f = tmp_path / "p.rmr"
    f.write_text("level(R, 3).\nlevel(R, s) -o done(R).\n?done(R).\n")
    r = rmrc("check", str(f))
    assert r.returncode == 1
    lines = r.stdout.splitlines()
    assert lines[0] == (f"{f}:2:10: error[E041]: type mismatch: argument 2 of `level` is a "
                        "number, but `s` is a constant")
    assert lines[1] == "   2 | level(R, s) -o done(R)."
    assert lines[2] == "     |          ^"
    assert any(line.startswith(f"  {f}:1:10: note:") for line in lines)


def test_json_lines(tmp_path):
    f = tmp_path / "p.rmr"
    f.write_text("location(R, S).\nfoo(R) -o bar(R.\n")
    r = rmrc("check", "--format", "json", str(f))
    assert r.returncode == 1
    rows = [json.loads(line) for line in r.stdout.splitlines()]
    assert [(x["code"], x["range"]["start"]["line"], x["severity"]) for x in rows] == [
        ("E046", 1, "error"), ("E004", 2, "error")]
    assert set(rows[0]) == {"schema_version", "file", "range", "code", "severity", "message",
                            "notes"}


def test_warnings_exit_zero_unless_werror(tmp_path):
    f = tmp_path / "w.rmr"
    f.write_text("start(R).\nstart(R) -o finished(R).\n")
    assert rmrc("check", str(f)).returncode == 0
    assert rmrc("check", "--werror", str(f)).returncode == 1


def test_usage_errors_exit_two():
    assert rmrc("check").returncode == 2
    assert rmrc("check", "--format", "xml", "x.rmr").returncode == 2
    assert rmrc("explain", "E999").returncode == 2
    assert rmrc("no-such-command").returncode == 2


def test_missing_file_is_a_diagnostic(tmp_path):
    r = rmrc("check", str(tmp_path / "nope.rmr"))
    assert r.returncode == 1
    assert "error[E020]" in r.stdout
    assert "Traceback" not in r.stdout + r.stderr


def test_explain_every_code():
    from click.testing import CliRunner

    from rmr.cli.check_cmd import explain
    runner = CliRunner()
    for code, row in CODES.items():
        r = runner.invoke(explain, [code.lower()])
        assert r.exit_code == 0
        assert r.output.startswith(f"{code} ({row.severity}): {row.title}")
    listing = runner.invoke(explain, []).output.splitlines()
    assert [line.split()[0] for line in listing] == list(CODES)


def test_internal_error_is_short_and_exits_three(tmp_path):
    # Run the CLI with the checker sabotaged: the user sees one line, no traceback.
    code = ("import rmr.typecheck.checker as c, rmr.cli.check_cmd as k\n"
            "def boom(*a, **k): raise RuntimeError('sabotage')\n"
            "k.check_file = boom\n"
            "import sys; sys.argv = ['rmrc', 'check', 'x.rmr']\n"
            "from rmr.cli.rmrc import main; main()\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 3
    assert "internal error, please report" in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize("data", [b"\xef\xbb\xbflocation(R, s).\n", b"location(R, s).\r\n"])
def test_bom_and_crlf_are_accepted(tmp_path, data):
    f = tmp_path / "p.rmr"
    f.write_bytes(data)
    assert check_file(str(f)).diagnostics == ()


def test_every_syntax_error_in_one_run():
    _, diags = parse("a(R -o b(R).\nc(R) -o .\nd(R) -o e(R) f(R).\ng(R) :- h(R.\nok(R).\n")
    assert [(d.code, d.span.line) for d in diags] == [
        ("E004", 1), ("E004", 2), ("E004", 3), ("E004", 4)]


def test_message_in_users_words():
    _, diags = parse("location(R, s -o moveto(R, t).\n")
    assert diags[0].message == ("expected `,` or `)` to close the argument list of `location`, "
                                "found `-o`")
    assert "__ANON" not in diags[0].message


def test_include_resolution_uses_editor_buffers(tmp_path):
    (tmp_path / "defs.rmr").write_text("type action beep(robot).\n")
    buffers = {str(tmp_path / "defs.rmr"): "type action honk(robot).\n"}
    prog = check_source('include "defs.rmr".\nstart(R).\nstart(R) -o honk(R).\n',
                        str(tmp_path / "main.rmr"), read_file=buffers.get)
    assert [d.code for d in prog.diagnostics if d.is_error] == []
    assert prog.predicates["honk"].is_action and "beep" not in prog.predicates
