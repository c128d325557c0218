"""Inputs stay where they belong (issue #11): includes resolve inside the
project and the stdlib, other directories only with `--include-path`; a
diagnostic never shows the contents of a file that is not RMR source, and
never prints a raw control character."""

from __future__ import annotations

import os

import pytest

from rmr.typecheck import check_file, check_source
from rmr.typecheck.includes import Refused, Resolved, resolve_include
from tests.fuzz import cli

SECRET = "s3cret-value-for-the-test"


@pytest.fixture
def project(tmp_path):
    proj = tmp_path / "proj"
    (proj / "sub").mkdir(parents=True)
    (proj / "sub" / "inner.rmr").write_text("inner(R).\n")
    (tmp_path / "outside.rmr").write_text(f"// {SECRET}\noutside(R x\n")
    return proj


@pytest.mark.parametrize("name", ["/etc/passwd", "/proc/self/environ"])
def test_system_files_are_refused_unread(project, monkeypatch, name):
    monkeypatch.setenv("RMR_TEST_SECRET", SECRET)
    src = project / "p.rmr"
    src.write_text(f'include "{name}".\np(R).\n')
    r = cli("rmrc", ["check", str(src)])
    assert r.exit_code == 1 and r.codes == {"E016"}
    assert "p.rmr:1:9:" in r.output
    assert "root:" not in r.output and SECRET not in r.output


def test_leaving_the_project_needs_include_path(project):
    src = project / "p.rmr"
    src.write_text('include "../outside.rmr".\np(R).\n')
    r = cli("rmrc", ["check", str(src)])
    assert r.codes == {"E016"} and SECRET not in r.output
    allowed = cli("rmrc", ["check", "--include-path", str(project.parent), str(src)])
    assert "E016" not in allowed.codes and "E004" in allowed.codes     # now it is read
    compiled = cli("rmrc", ["compile", str(src)])
    assert compiled.exit_code == 1 and "E016" in compiled.codes


def test_a_link_out_of_the_project_is_refused(project):
    os.symlink(project.parent / "outside.rmr", project / "link.rmr")
    src = project / "p.rmr"
    src.write_text('include "link.rmr".\np(R).\n')
    r = cli("rmrc", ["check", str(src)])
    assert r.codes == {"E016"} and SECRET not in r.output


def test_the_project_tree_and_the_stdlib_are_open(project):
    src = project / "p.rmr"
    src.write_text('include "sub/inner.rmr".\ninclude "formation.rmr".\n'
                   "inner(R) -o done(R).\n?done(r1).\n")
    assert check_file(str(src)).ok


def test_the_policy_for_the_language_server(project):
    """The LSP resolves with its workspace root as the project."""
    inner = str(project / "sub" / "x.rmr")
    assert isinstance(resolve_include("inner.rmr", inner, str(project)), Resolved)
    assert isinstance(resolve_include("../../outside.rmr", inner, str(project)), Refused)
    assert isinstance(resolve_include("/etc/passwd", inner, str(project)), Refused)
    assert resolve_include("missing.rmr", inner, str(project)) is None
    # the workspace root, not the file's directory, bounds the project
    assert isinstance(resolve_include("../outside.rmr", str(project / "p.rmr"), str(project.parent)),
                      Resolved)
    checked = check_source('include "../inner.rmr".\n', inner, project_root=str(project / "sub"))
    assert [d.code for d in checked.diagnostics if d.is_error] == ["E016"]


def test_a_binary_include_is_one_line_naming_it(project):
    (project / "blob.rmr").write_bytes(b"ab\x00\x1b[2J" + SECRET.encode() + b"\n")
    src = project / "p.rmr"
    src.write_text('include "blob.rmr".\np(R).\n')
    r = cli("rmrc", ["check", str(src)])
    assert r.codes == {"E017"} and "blob.rmr" in r.output and SECRET not in r.output


@pytest.mark.parametrize("data", [b"p(R).\x00" + SECRET.encode() + b"\n",
                                  b"p(R). \xff\xfe " + SECRET.encode() + b"\n"])
def test_a_binary_main_file_is_one_line_naming_it(project, data):
    src = project / "bad_binary.rmr"
    src.write_bytes(data)
    for prog, args in (("rmrc", ["check", str(src)]), ("rmrc", ["fmt", str(src)]),
                       ("rmrc", ["compile", str(src)])):
        r = cli(prog, args)          # also asserts no raw control character is printed
        assert r.exit_code == 1 and "E005" in r.codes and SECRET not in r.output
        assert sum("E005" in line for line in r.output.splitlines()) == 1


# ---------------------------------------------------------------- line ends and excerpts

def _excerpt(r, line_no: int) -> tuple[str, str]:
    lines = r.output.splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.startswith(f"{line_no:>4} | "))
    return lines[i], lines[i + 1]


def test_a_form_feed_does_not_move_the_caret_to_another_line(tmp_path):
    src = tmp_path / "ff.rmr"
    src.write_bytes(b"p(R).\x0cq(R -o r(R).\n")      # the reproducer
    r = cli("rmrc", ["check", str(src)])
    assert "ff.rmr:1:11:" in r.output
    text, caret = _excerpt(r, 1)
    assert text == "   1 | p(R).\\x0cq(R -o r(R)."
    assert caret.index("^") == text.index("-o")


def test_a_lone_cr_ends_a_line_comment(tmp_path):
    """What an editor shows on the next line is code, not comment."""
    src = tmp_path / "cr.rmr"
    src.write_bytes(b"p(R). // hidden\rq(R -o r(R).\n")
    r = cli("rmrc", ["check", str(src)])
    assert "cr.rmr:2:5:" in r.output and "E004" in r.codes
    text, caret = _excerpt(r, 2)
    assert text == "   2 | q(R -o r(R)." and caret.index("^") == text.index("-o")


@pytest.mark.parametrize("ends", ["\n", "\r\n", "\r"])
def test_every_line_end_counts_the_same(ends):
    text = ends.join(["p(R).", "// c", "p(R, 1) -o r(R).", ""])
    checked = check_source(text)
    spans = [(d.code, d.span.line) for d in checked.diagnostics if d.code in ("E041", "E040")]
    assert spans == [("E040", 3)]


def test_cr_at_the_end_of_a_file_formats_idempotently(tmp_path):
    from rmr.parser.formatter import format_source
    once = format_source("// a\r")
    assert once == "// a\n" and format_source(once) == once


def test_control_bytes_in_an_excerpt_are_escaped(tmp_path):
    src = tmp_path / "esc.rmr"
    src.write_bytes(b'p(R, "a\x1b[31mb\x07").\np(R -o q(R).\n')
    r = cli("rmrc", ["check", str(src)])       # cli() fails on any raw control character
    assert r.exit_code == 1


def test_a_float_that_rounds_to_zero_is_W007():
    checked = check_source("f(R, 1e-50).\n?f(r1, 1e-50).\n")
    assert [d.code for d in checked.diagnostics if d.code == "W007"] == ["W007", "W007"]
    assert "W007" not in {d.code for d in check_source("f(R, 1e-45).\n").diagnostics}


def test_a_2_mb_string_literal_compiles_or_is_coded(tmp_path):
    src = tmp_path / "big.rmr"
    src.write_text('s(R, "' + "x" * 2_000_000 + '").\n?s(r1, "x").\n')     # 2 MB, under 2 MiB
    r = cli("rmrc", ["compile", str(src), "-o", str(tmp_path / "big.rmrb")])
    assert "ushort" not in r.output
    assert r.exit_code == 0 or r.codes & {"E110", "E111"}, r.output


def test_rmr_run_confines_includes_and_include_path_widens_them(tmp_path):
    from click.testing import CliRunner

    from rmr.cli.rmr import rmr
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "defs.rmr").write_text("type ready(robot).\n")
    (tmp_path / "app").mkdir()
    prog = tmp_path / "app" / "prog.rmr"
    prog.write_text('include "../lib/defs.rmr".\nready(r1).\nready(R) -o done(R).\n')
    refused = CliRunner().invoke(rmr, ["run", str(prog), "--robots", "1"])
    assert refused.exit_code == 1 and "E016" in refused.output
    widened = CliRunner().invoke(rmr, ["run", str(prog), "--robots", "1", "--json",
                                       "--include-path", str(tmp_path / "lib")])
    assert widened.exit_code == 0, widened.output
    assert '"done(r1)"' in widened.output
