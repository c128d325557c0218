"""Every command the README and docs/*.md show is run, so the docs stay true.

Commands are the lines of ```sh blocks and of indented code blocks that
start with a command (rmr, rmrc, make, .venv/bin/python, npm, code, cd);
they run in order, one working directory per document (with samples/,
tests/, bench/ and editors/ linked in), and must exit 0 unless a trailing
comment says `exit status N`; a comment line right after a command quotes
its output, which must appear. A line with placeholders (`FILE...`,
`[--seconds 2]`) is a synopsis: it is parsed by the real command line
(click), not run; so are the commands written inline (`rmrc check
--format json`). What cannot run inside a test says why in NOT_RUN_HERE.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import click
import pytest

from rmr.cli.rmr import rmr as rmr_group
from rmr.cli.rmrc import rmrc as rmrc_group

ROOT = Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
VSCODE = ROOT / "editors" / "vscode"
STARTS = ("rmr", "rmrc", "make", ".venv/bin/python", "python", "npm", "npx", "code", "cd")
PLACEHOLDER = re.compile(r"^[A-Z][A-Z_]*(\.\.\.)?(\.[a-z]+)?$")
TOKEN = "docs-test-token"

# command prefix -> (why it is not run by this test, what checks it instead)
NOT_RUN_HERE = {
    "make test": "this is the test suite itself; .ci/run runs it",
    "npm ci": "needs the npm registry; .ci/run runs it before the tests",
    "npm install": "needs the npm registry; .ci/run runs `npm ci` before the tests",
    "make vsix": "tests/packaging/test_vscode_package.py runs it",
    "npm run package": "tests/packaging/test_vscode_package.py runs it (`make vsix`)",
    "code --install-extension": "needs VS Code; the .vsix named must be the one `make vsix` makes",
}


def commands_of(path: Path) -> list[tuple[int, str, list[str]]]:
    """(line number, command, the comment lines quoting its output)."""
    out: list[tuple[int, str, list[str]]] = []
    lines = path.read_text(encoding="utf-8").splitlines()
    fence, prev_blank = None, True
    for n, line in enumerate(lines, 1):
        if line.startswith("```"):
            fence = None if fence is not None else line[3:].strip()
            prev_blank = False
            continue
        if fence is not None:
            code = line if fence in ("sh", "bash", "shell", "console") else None
        elif line.startswith("    ") and (prev_blank or (out and out[-1][0] == n - 1)
                                          or lines[n - 2].startswith("    ")):
            code = line[4:]
        else:
            code = None
        prev_blank = not line.strip()
        if code is None:
            continue
        code = code.strip()
        if code.startswith("# ") and out and out[-1][0] >= n - 1 - len(out[-1][2]):
            out[-1][2].append(code[2:])
        elif code.split(" ", 1)[0] in STARTS:
            out.append((n, code, []))
    return out


def split_comment(command: str) -> tuple[str, str]:
    if "  #" in command:
        cmd, _, comment = command.partition("  #")
        return cmd.strip(), comment.strip()
    return command, ""


def is_synopsis(argv: list[str]) -> bool:
    return any(PLACEHOLDER.match(a) or a.startswith("[") or a.endswith("]") or a.endswith("...")
               for a in argv[1:])


# ---------------------------------------------------------------- parsing only

def check_with_click(argv: list[str], fragment: bool = False) -> None:
    """Parse a command line with the real click commands (no run): the
    subcommand and every option must exist; placeholders become values of
    the parameter's type. A fragment (inline prose) may leave out arguments."""
    group = {"rmr": rmr_group, "rmrc": rmrc_group}[argv[0]]
    with click.Context(group) as ctx:
        cmd = group.get_command(ctx, argv[1])
    assert cmd is not None, f"no command `{argv[0]} {argv[1]}`"
    options = {o: p for p in cmd.params for o in (*p.opts, *p.secondary_opts)}
    args, arguments = [], [p for p in cmd.params if isinstance(p, click.Argument)]
    words = [w.strip("[]") for w in argv[2:] if w.strip("[]") not in ("", "...")]
    for i, word in enumerate(words):
        word = word.removesuffix("...")
        if word.startswith("-") and word != "-":
            assert word.split("=")[0] in options, f"`{' '.join(argv)}`: no option {word}"
            args.append(word)
            continue
        before = options.get(words[i - 1]) if i else None
        param = before if before is not None and not getattr(before, "is_flag", False) else \
            (arguments[0] if arguments else None)
        if PLACEHOLDER.match(word) and param is not None:
            word = sample_value(param, word)
        if param is not None and param in arguments and param is not before:
            arguments = arguments[1:] if param.nargs == 1 else arguments
        args.append(word)
    try:
        cmd.make_context(argv[1], args, resilient_parsing=False)
    except click.MissingParameter:
        if not fragment:
            raise


def sample_value(param: click.Parameter, word: str) -> str:
    t = param.type
    if isinstance(t, click.Choice):
        return str(t.choices[0])
    if isinstance(t, (click.types.IntParamType, click.types.FloatParamType, click.IntRange,
                      click.FloatRange)):
        return "1"
    ext = re.search(r"\.[a-z]+$", word)
    return "sample" + (ext.group(0) if ext else "")


def bench_synopsis(argv: list[str]) -> None:
    """A benchmark's synopsis: the script exists and knows every option shown."""
    script = ROOT / argv[1]
    assert script.is_file(), argv
    r = subprocess.run([sys.executable, str(script), "--help"], capture_output=True, text=True,
                       cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr
    for word in argv[2:]:
        word = word.strip("[]")
        if word.startswith("--"):
            assert word in r.stdout, f"{argv[1]} has no option {word}"


# ---------------------------------------------------------------- running

def workdir(tmp_path: Path) -> Path:
    for name in ("samples", "tests", "bench", "editors", "docs"):
        (tmp_path / name).symlink_to(ROOT / name)
    return tmp_path


def executable(argv: list[str]) -> list[str]:
    head = {"rmr": [sys.executable, "-m", "rmr.cli.rmr"],
            "rmrc": [sys.executable, "-m", "rmr.cli.rmrc"],
            ".venv/bin/python": [sys.executable], "python": [sys.executable],
            "python3": [sys.executable]}.get(argv[0])
    return (head or [argv[0]]) + argv[1:]


def lsp_session(argv: list[str], cwd: Path, env: dict) -> None:
    """`rmr lsp ...` on stdio: initialize, shutdown, exit; on TCP: it listens."""
    proc = subprocess.Popen(executable(argv), cwd=cwd, env=env, stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        if "--tcp" in argv:
            port = int(argv[argv.index("--tcp") + 1])
            deadline = time.monotonic() + 30
            while True:
                assert proc.poll() is None, proc.stderr.read().decode()
                try:
                    socket.create_connection(("127.0.0.1", port), timeout=1).close()
                    return
                except OSError:
                    assert time.monotonic() < deadline, "the server never listened"
                    time.sleep(0.2)
        msgs = [{"jsonrpc": "2.0", "id": 1, "method": "initialize",
                 "params": {"processId": None, "rootUri": None, "capabilities": {}}},
                {"jsonrpc": "2.0", "method": "initialized", "params": {}},
                {"jsonrpc": "2.0", "id": 2, "method": "shutdown"},
                {"jsonrpc": "2.0", "method": "exit"}]
        data = b"".join(b"Content-Length: %d\r\n\r\n%s" % (len(b), b)
                        for b in (json.dumps(m).encode() for m in msgs))
        out, err = proc.communicate(data, timeout=60)
        assert proc.returncode == 0, err.decode()[-2000:]
        assert b'"capabilities"' in out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def run_command(argv: list[str], cwd: Path, expect: int, quoted: list[str]) -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "RMR_LSP_TOKEN": TOKEN, "NO_COLOR": "1"}
    if argv[:2] == ["rmr", "lsp"]:
        return lsp_session(argv, cwd, env)
    if argv[:2] == ["make", "demo"]:
        recipe = re.search(r"(?m)^demo:.*\n\t(.*)$", (ROOT / "Makefile").read_text()).group(1)
        assert recipe == "$(BIN)/python -m rmr.cli.demo", recipe
        argv = ["python", "-m", "rmr.cli.demo"]
    if argv[0] in ("npm", "npx") and (shutil.which("npm") is None
                                      or not (VSCODE / "node_modules").is_dir()):
        pytest.skip("needs npm and `npm ci` in editors/vscode (.ci/run does both)")
    r = subprocess.run(executable(argv), cwd=cwd, env=env, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == expect, f"`{' '.join(argv)}` exited {r.returncode}:\n" \
                                   f"{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
    for line in quoted:
        assert line in r.stdout + r.stderr, (line, r.stdout[-2000:], r.stderr[-2000:])


def documented() -> list[tuple[str, list[tuple[int, str, list[str]]]]]:
    return [(p.relative_to(ROOT).as_posix(), cmds) for p in DOCS if (cmds := commands_of(p))]


@pytest.mark.parametrize("doc,commands", documented(), ids=lambda x: x if isinstance(x, str) else "")
def test_every_documented_command_runs(doc, commands, tmp_path):
    cwd = workdir(tmp_path)
    for line, command, quoted in commands:
        cmd, comment = split_comment(command)
        argv = shlex.split(cmd)
        where = f"{doc}:{line}: {cmd}"
        skipped = next((why for prefix, why in NOT_RUN_HERE.items() if cmd.startswith(prefix)),
                       None)
        if argv[0] == "cd":
            cwd = cwd / argv[1]
            assert cwd.is_dir(), where
        elif skipped:
            if cmd.startswith("code --install-extension"):
                manifest = json.loads((VSCODE / "package.json").read_text())
                assert Path(argv[-1]).name == f"{manifest['name']}-{manifest['version']}.vsix", \
                    where
        elif argv[0] == ".venv/bin/python" and argv[1].startswith("bench/"):
            bench_synopsis(argv)                  # `make bench` runs them; too long for a test
        elif is_synopsis(argv):
            assert argv[0] in ("rmr", "rmrc"), where
            check_with_click(argv)
        else:
            m = re.search(r"exit status (\d+)", comment)
            run_command(argv, cwd, int(m.group(1)) if m else 0, quoted)


def inline_commands() -> list[tuple[str, str]]:
    found = []
    for p in DOCS:
        for m in re.finditer(r"`((?:rmr|rmrc) [^`]+)`", p.read_text(encoding="utf-8")):
            found.append((p.name, m.group(1)))
    return sorted(set(found))


@pytest.mark.parametrize("doc,command", inline_commands(), ids=lambda x: x)
def test_every_inline_command_parses(doc, command):
    argv = shlex.split(command)
    if len(argv) > 1:
        check_with_click(argv, fragment=True)


def test_the_collector_finds_what_the_readme_shows():
    got = [c for _, c, _ in commands_of(ROOT / "README.md")]
    assert any(c.startswith("rmrc compile samples/s_to_t_moveto.rmr -o s.rmrb") for c in got)
    assert any(c.startswith("make demo") for c in got)
    assert ("README.md", "rmrc check --format json") in inline_commands() or \
        any("--format json" in c for _, c in inline_commands())
    with pytest.raises(AssertionError, match="no option --json"):
        check_with_click(["rmrc", "check", "--json", "FILE..."])
