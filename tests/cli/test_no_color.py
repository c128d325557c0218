"""NO_COLOR (https://no-color.org) is honoured by every command that colours
its output when it writes to a terminal: the diagnostics printer of rmrc
check / compile and rmr run, rmr run's tables and rmr experiment's progress. The commands run on a
pseudo-terminal, so without NO_COLOR they do colour (the control case)."""

from __future__ import annotations

import os
import pty
import re
import select
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ESC = re.compile(rb"\x1b\[[0-9;]*m")
BAD = "location(R, s).\nfoo(R) -o bar(R, 1.\n"
WARN = "location(R, s).\nlocation(R, L), ready(R) -o moveto(R, t).\n"


def on_a_terminal(args: list[str], env: dict) -> bytes:
    """Run with stdout and stderr on one pseudo-terminal; everything it printed."""
    master, slave = pty.openpty()
    p = subprocess.Popen([sys.executable, *args], stdin=subprocess.DEVNULL, stdout=slave,
                         stderr=slave, env=env, cwd=ROOT)
    os.close(slave)
    out = b""
    while True:
        ready, _, _ = select.select([master], [], [], 60)
        if not ready:
            p.kill()
            break
        try:
            chunk = os.read(master, 65536)
        except OSError:                          # EIO: the child closed the terminal
            break
        if not chunk:
            break
        out += chunk
    p.wait(timeout=60)
    os.close(master)
    return out


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("nocolor")
    (d / "bad.rmr").write_text(BAD)
    (d / "warn.rmr").write_text(WARN)
    return d


PROGRESS = ("import time; from rmr.formation.experiments import run_jobs; "
            "run_jobs(lambda j: (time.sleep(0.3), [])[1], [1, 2, 3], 1, 'jobs')")
COMMANDS = [
    ["-m", "rmr.cli.rmrc", "check", "{d}/bad.rmr"],
    ["-m", "rmr.cli.rmrc", "compile", "{d}/bad.rmr", "-o", "{d}/bad.rmrb"],
    ["-m", "rmr.cli.rmr", "run", "{d}/bad.rmr"],
    ["-m", "rmr.cli.rmr", "run", "{d}/warn.rmr", "--robots", "2"],   # a table and a warning
    ["-c", PROGRESS],                             # rmr experiment's progress bar
]


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: " ".join(c[1:4])[:40])
def test_no_color_means_no_escape_codes(files, command):
    args = [a.format(d=files) for a in command]
    env = {k: v for k, v in os.environ.items() if k not in ("NO_COLOR", "FORCE_COLOR", "TERM")}
    env.update(PYTHONPATH=str(ROOT), TERM="xterm-256color", COLUMNS="120")
    coloured = on_a_terminal(args, env)
    assert ESC.search(coloured), coloured[:400]
    plain = on_a_terminal(args, {**env, "NO_COLOR": "1"})
    assert not ESC.search(plain), plain[:400]
    if command[0] == "-m":                         # the same text otherwise
        assert ESC.sub(b"", coloured).replace(b"\r", b"").split() == \
            plain.replace(b"\r", b"").split()
    empty = on_a_terminal(args, {**env, "NO_COLOR": ""})           # empty: not set (the spec)
    assert ESC.search(empty)
