"""Fuzzer `cli`: option vectors for `rmr run` (and the read-only `rmrc`
commands), one argument per line of the input.

Oracles, beyond "no exit 3, no traceback, no raw control bytes":
* the exit status is 0, 1 or 2, and 1 comes with a code (`error[E...]`);
* an option value refused by its field says which option
  (`error[E207]: invalid option value: --OPT ...`);
* the run is bounded: a `--wall-limit` of at most WALL_SECONDS is always
  in force, and file-writing options only ever point into the fuzzer's
  own directory.

`rmrc`'s commands (check, compile into the fuzzer's directory, disasm,
explain) join too; RMR_FUZZ_CLI_RMRC=0 leaves them out.

Inputs are confined: the program and world arguments are taken from a
fixed menu of copies in a temporary project, so no input reads or writes
anything else.
"""

from __future__ import annotations

import os
import random
import tempfile
from pathlib import Path

from tests.fuzz import Finding, cli

NAME = "cli"
MAX_LEN = 4096
ROOT = Path(__file__).resolve().parents[2]
WALL_SECONDS = 2.5

OPTIONS = ["--robots", "-n", "--seed", "-s", "--until", "--loss", "--latency", "--duplication",
           "--world", "--profile", "--capacity", "--work-budget", "--max-in-flight-link",
           "--max-in-flight", "--max-firings-per-instant", "--wall-limit", "--json",
           "--trace", "--view", "--help", "--bogus"]
VALUES = ["0", "1", "2", "3", "4", "12", "-1", "-0", "+3", "0.5", "1.5", "-0.1", "0.999999",
          "1", "1.0", "nan", "NaN", "inf", "-inf", "1e400", "1e-400", "1e7", "10000001",
          "2147483648", "9223372036854775808", "99999999999999999999999999999999", "",
          " ", "abc", "1_0", "0x10", "١", "5\x00", "\x1b[31m", "pibot", "kilobot", "../pibot",
          "/etc/passwd", "testbed", "corridor", "nosuch", "20000", "20001", "100000",
          "100001", "3.5", "1e3", "  7  "]
PROGRAMS = ["token_ring.rmr", "countdown.rmr", "s_to_t_moveto.rmr", "time_assertion.rmr",
            "ring.toml", "empty.rmr", "path_explosion.rmr", "missing.rmr", "bad.rmrb"]
WORLDS = ["testbed", "corridor", "world.toml", "testbed.toml", "bad.toml", "missing.toml"]
RMRC = [["check"], ["compile"], ["disasm"], ["explain", "E207"], ["explain", "E999"]]

_DIR: Path | None = None


def _project() -> Path:
    global _DIR
    if _DIR is None:
        d = _DIR = Path(tempfile.mkdtemp(prefix="rmr-fuzz-cli-"))
        for name in ("token_ring.rmr", "countdown.rmr", "s_to_t_moveto.rmr",
                     "time_assertion.rmr", "testbed.toml"):
            (d / name).write_bytes((ROOT / "samples" / name).read_bytes())
        (d / "path_explosion.rmr").write_bytes(
            (ROOT / "tests" / "fleet" / "programs" / "path_explosion.rmr").read_bytes())
        (d / "empty.rmr").write_text("", encoding="utf-8")
        (d / "bad.rmrb").write_bytes(b"RMRB" + b"\x00" * 60)
        (d / "ring.toml").write_text('program = "token_ring.rmr"\nrobots = 4\n'
                                     "[network]\nloss = 0.2\n", encoding="utf-8")
        (d / "world.toml").write_text("[areas]\ns = { x = 0, y = 0 }\nmiddle = { x = 1, y = 1 }"
                                      "\nt = { x = 2, y = 0 }\n", encoding="utf-8")
        (d / "bad.toml").write_text("[areas\n", encoding="utf-8")
        (d / "out").mkdir()
    return _DIR


def _vector(args: list[str]) -> bytes:
    return "\n".join(args).encode("utf-8")


def seeds() -> list[bytes]:
    base = [
        ["run", "token_ring.rmr", "--robots", "4", "--until", "5"],
        ["run", "token_ring.rmr", "--robots", "4", "--until", "nan"],
        ["run", "token_ring.rmr", "--robots", "4", "--until", "inf"],
        ["run", "token_ring.rmr", "--loss", "-0.1"],
        ["run", "token_ring.rmr", "--loss", "nan"],
        ["run", "token_ring.rmr", "--latency", "0", "--duplication", "0.5", "--json"],
        ["run", "countdown.rmr", "--world", "testbed", "--robots", "2", "--seed", "3"],
        ["run", "s_to_t_moveto.rmr", "--world", "world.toml", "--trace", "out/t.jsonl"],
        ["run", "s_to_t_moveto.rmr", "--world", "testbed", "--view", "out/v.html",
         "--until", "3"],
        ["run", "time_assertion.rmr", "--robots", "1", "--capacity", "10",
         "--work-budget", "100"],
        ["run", "ring.toml", "--seed", "9", "--max-in-flight", "3"],
        ["run", "path_explosion.rmr", "--robots", "12", "--until", "5"],
        ["run", "path_explosion.rmr", "--robots", "12", "--max-firings-per-instant", "50"],
        ["run", "empty.rmr"],
        ["run", "bad.rmrb"],
        ["run", "countdown.rmr", "--profile", "kilobot", "--robots", "20000"],
        ["check", "token_ring.rmr"], ["compile", "countdown.rmr"], ["explain", "E207"],
        ["--version"], ["run", "--help"], ["run", "x", "extra\x17"],
    ]
    return [_vector(v) for v in base]


def prepare() -> None:
    """Load and compile the simulator once (numba compiles its kernels on
    the first physical run, over 5 s of CPU when the cache is cold): that
    cost is the process's, not an input's."""
    one(_vector(["run", "s_to_t_moveto.rmr", "--world", "testbed", "--until", "1"]))


def mutate(data: bytes, rng: random.Random) -> bytes:
    args = data.decode("utf-8", "replace").split("\n")
    op = rng.randrange(6)
    if op == 0 or len(args) < 2:
        args += [rng.choice(OPTIONS), rng.choice(VALUES)]
    elif op == 1:
        i = rng.randrange(1, len(args))
        args[i] = rng.choice(VALUES)
    elif op == 2:
        del args[rng.randrange(1, len(args))]
    elif op == 3:
        args[1:2] = [rng.choice(PROGRAMS)]
    elif op == 4:
        args += ["--world", rng.choice(WORLDS)]
    else:
        args.insert(rng.randrange(1, len(args) + 1), rng.choice(OPTIONS))
    return _vector(args)


PATH_OPTIONS = {"--trace", "--view", "-o", "--output"}


def _confine(args: list[str], d: Path) -> list[str]:
    """Programs, worlds and output files only inside the project; the wall
    budget always at most WALL_SECONDS."""
    out = []
    for k, a in enumerate(args):
        prev = args[k - 1] if k else ""
        if prev in PATH_OPTIONS:
            a = str(d / "out" / (Path(a).name or "x"))
        elif prev == "--world" and a not in ("testbed", "corridor"):
            a = str(d / Path(a).name) if Path(a).name else a
        elif k == 1 or (a.endswith((".rmr", ".rmrb", ".toml")) and prev not in OPTIONS):
            a = str(d / Path(a).name) if Path(a).name else a
        elif prev == "--wall-limit":
            try:
                if not float(a) <= WALL_SECONDS:
                    a = str(WALL_SECONDS)
            except ValueError:
                pass
        out.append(a)
    return out


def one(data: bytes):
    d = _project()
    args = [a for a in data.decode("utf-8", "replace").split("\n")][:40]
    if not args or not args[0]:
        return None
    command = args[0]
    if command in ("--version", "--help", "-h"):
        r = cli("rmr", args[:3], allowed=(0, 2))
    elif command == "run":
        args = _confine(args, d)
        if "--wall-limit" not in args:
            args += ["--wall-limit", str(WALL_SECONDS)]
        r = cli("rmr", args, allowed=(0, 1, 2))
    elif os.environ.get("RMR_FUZZ_CLI_RMRC", "1") != "0" and ([command] + args[1:2] in RMRC
                                                         or [command] in RMRC):
        if command in ("check", "compile", "disasm"):
            args = _confine(args, d)
            if command == "compile":
                args = [a for a in args if a not in PATH_OPTIONS] + ["-o", str(d / "out" / "x.rmrb")]
        r = cli("rmrc", args, allowed=(0, 1, 2))
    else:
        return None
    if r.exit_code == 1 and "error[" not in r.output and "nothing was run" not in r.output:
        raise Finding("uncoded", f"`{' '.join(args)}` failed without a code:\n{r.output[-1500:]}",
                      f"{command}: an error without a code")
    if "error[E207]: invalid option value:" in r.output:
        line = r.output.split("error[E207]: invalid option value:", 1)[1].split("\n", 1)[0]
        if not line.strip().startswith(("-", "PROGRAM ")):
            raise Finding("unnamed", f"an option error that names no option:\n{r.output[-800:]}",
                          "option error without its option")
    return (command, r.exit_code, r.codes)
