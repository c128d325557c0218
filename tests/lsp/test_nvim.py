"""End to end with a real editor: Neovim's built-in LSP client (headless,
Debian's 0.7.2 or newer) against `rmr lsp`, on a file with non-ASCII text,
in UTF-8 and in UTF-16 mode. Neovim converts every position with the
encoding it negotiated, so a server that counts differently puts the
diagnostics on the wrong bytes and corrupts the rename."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest

from rmr.lsp.analysis import analyze
from rmr.parser.formatter import format_source
from tests.lsp.conftest import ROOT

NVIM = shutil.which("nvim")
pytestmark = pytest.mark.skipif(NVIM is None, reason="needs nvim (Debian package neovim)")
SCRIPT = os.path.join(os.path.dirname(__file__), "nvim_client.lua")

TEXT = ("// Zone ☕ é 🤖 ünïcode\n"
        "type action beep(robot).\n"
        "/* café ☕ */ foo(X, Y) -o beep(X).\n"
        "foo(r1, 2).\n"
        "x(é, 🤖).\n")


def byte_col(line: str, col: int) -> int:
    """Neovim's byte column of a 1-based code-point column."""
    return len(line[:col - 1].encode())


@pytest.mark.parametrize("offer, encoding, general", [
    (["utf-8", "utf-16"], "utf-8", False), (["utf-16"], "utf-16", False),
    (["utf-8", "utf-16"], "utf-8", True)])
def test_neovim_diagnostics_hover_definition_rename_formatting(tmp_path, offer, encoding, general):
    path = tmp_path / "zone.rmr"
    path.write_text(TEXT, encoding="utf-8")
    result = tmp_path / "result.json"
    lines = TEXT.split("\n")
    rule = 2
    config = {"file": str(path), "root": str(tmp_path), "result": str(result), "offer": offer, "general": general,
              "cmd": [sys.executable, "-m", "rmr.cli.rmr", "lsp", "--debounce-ms", "20"],
              "bad_line": 4, "use": [rule, len(lines[rule][:lines[rule].index("beep")].encode()) + 1]}
    (tmp_path / "config.json").write_text(json.dumps(config))
    env = {**os.environ, "RMR_NVIM_CONFIG": str(tmp_path / "config.json"),
           "XDG_CONFIG_HOME": str(tmp_path), "XDG_DATA_HOME": str(tmp_path),
           "XDG_STATE_HOME": str(tmp_path)}
    r = subprocess.run([NVIM, "--headless", "--clean", "-c", f"luafile {SCRIPT}"], env=env, cwd=ROOT,
                       capture_output=True, text=True, timeout=180)
    assert result.exists(), f"nvim wrote no result: {r.stdout} {r.stderr}"
    got = json.loads(result.read_text())
    assert "error" not in got, got["error"]
    assert got["offset_encoding"] == encoding

    # Diagnostics on the bytes the compiler's spans name.
    want = set()
    for d in analyze(TEXT, str(path), path.as_uri()).diagnostics:
        line = lines[d.span.line - 1]
        want.add((d.code, d.span.line - 1, byte_col(line, d.span.col), byte_col(line, d.span.end_col)))
    seen = {(d["code"], d["lnum"], d["col"], d["end_col"]) for d in got["diagnostics"]}
    assert seen == want
    assert {"E001", "W005"} <= {c for c, *_ in seen}

    assert "type action beep(robot)." in got["hover"]
    assert got["definition"]["line"] == 1 and got["definition"]["character"] == len("type action ")
    renamed = TEXT.replace("beep", "honk").replace("x(é, 🤖).\n", "")
    assert got["after_rename"] == renamed.split("\n")[:-1]
    assert "/* café ☕ */ foo(X, Y) -o honk(X)." in got["after_rename"]
    assert got["formatted"] == format_source(renamed, str(path)).split("\n")[:-1]
