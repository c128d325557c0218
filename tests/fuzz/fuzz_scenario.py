"""Fuzzer `scenario`: mutated TOML through `rmr run`, as a physical scenario
(`--world FILE`, a file with [arena]) or as a run scenario (`rmr run
FILE.toml`: program, robots, network, limits, world tables).

Oracles, beyond "no exit 3, no traceback, no raw control bytes":
* the exit status is 0 or 1, and a run that exits 1 says why with a code
  (`error[E...]`) — never a bare message;
* a refused file names itself with a line: `FILE:LINE:COL: error[...]`;
* the run is bounded: every run gets `--until` and `--wall-limit`, and a
  physical scene is only simulated when it is small (parsing and placement
  are exercised whatever the size).
"""

from __future__ import annotations

import random
import re
import tempfile
from pathlib import Path

from tests.fuzz import Finding, cli

NAME = "scenario"
MAX_LEN = 16 * 1024
ROOT = Path(__file__).resolve().parents[2]
RUN_SECONDS = "2"            # virtual
WALL_SECONDS = "2.5"         # --wall-limit of every run
SMALL_SCENE = 60             # robots up to which a physical scene is simulated

HEADERS = [t.encode() for t in (
    "[arena]", "[robots]", "[sensing]", "[radio]", "[network]", "[limits]", "[motion]",
    "[areas]", "[[obstacle]]", "[areas.s]", "[areas.t]", "[actions.moveto]", "[areas.x.y]")]
KEYS = [t.encode() for t in (
    "width", "height", "grid", "rect", "polygon", "center", "radius", "exclusive", "count",
    "placement", "positions", "region", "area", "spacing", "profile", "max_speed",
    "control_rate", "range", "loss", "bandwidth", "latency", "position_noise",
    "latency_ms", "duplication", "rto_ms", "in_flight_per_link", "in_flight",
    "firings_per_instant", "wall_seconds", "program", "robots", "seed", "until", "world",
    "capacity", "work_budget", "speed", "moveto_seconds", "neighbors", "name", "s", "t",
    "network.loss", '"quoted key"')]
VALUES = [t.encode() for t in (
    "0", "1", "-1", "0.0", "1.0", "1.5", "-0.5", "nan", "inf", "-inf", "+inf", "1e308",
    "1e-320", "4096", "4097", "20000", "20001", "100000", "2147483648", "9223372036854775808",
    "true", "false", '""', '"random"', '"grid"', '"explicit"', '"p.rmr"', '"none"', '"all"',
    '"pibot"', '"kilobot"', '"../p.rmr"', '"/etc/passwd"', '"s"', '"t"', "[]", "[[]]",
    "[0, 0, 1, 1]", "[[0.2, 0.2], [0.6, 0.2]]", "[[0, 0], [1, 0], [0, 1]]", "{ x = 1 }",
    "{ x = 1, y = 2 }", "{}", "[1]", '"\\u0000"', '["r1", "r1"]', '["a", "b"]', "1979-05-27")]
PUNCT = [t.encode() for t in (" = ", "\n", "[", "]", "{", "}", ",", '"', "'", ".", "#",
                              "\x00", "\r", "\x0c")]
TOKENS = HEADERS + KEYS + PUNCT + VALUES

PROGRAMS = {
    "p.rmr": "go(R).\ngo(R) -o done(R).\n",
    "ring.rmr": (ROOT / "samples" / "token_ring.rmr").read_text(encoding="utf-8"),
    "move.rmr": "type action moveto(robot, area).\ngo(R).\ngo(R) -o moveto(R, t).\n",
}

RUN_SEEDS = [
    'program = "p.rmr"\nrobots = 3\nseed = 1\nuntil = 2\n',
    'program = "ring.rmr"\nrobots = ["r1", "r2", "r3", "r4"]\nseed = 4\n'
    '[network]\nloss = 0.2\nlatency_ms = 20\nrto_ms = 40\nduplication = 0.1\n',
    'program = "move.rmr"\nrobots = 2\n[areas]\ns = { x = 0.0, y = 0.0 }\n'
    't = { x = 2.0, y = 0.0 }\n[motion]\nspeed = 0.5\nmoveto_seconds = 1.0\n'
    '[sensing]\nneighbors = "all"\n',
    'program = "p.rmr"\ncapacity = 100\nwork_budget = 1000\nprofile = "pibot"\n'
    '[limits]\nin_flight_per_link = 10\nin_flight = 100\nfirings_per_instant = 50\n'
    'wall_seconds = 2\n',
    'program = "p.rmr"\nworld = "testbed.toml"\nrobots = 2\n',
    # the reproducers of issue 11 (C4, H1, smaller)
    'program = "p.rmr"\nuntil = "abc"\n', 'program = "p.rmr"\nseed = "x"\n',
    'program = "p.rmr"\ncapacity = "x"\n', 'program = "p.rmr"\nwork_budget = [1]\n',
    "program = 5\n", 'program = "p.rmr"\nworld = 5\n', 'program = "p.rmr"\nnetwork = 5\n',
    'program = "p.rmr"\nprofile = 5\n', 'program = "p.rmr"\nareas = 5\n',
    'program = "p.rmr"\n[network]\nlatency_ms = 1.5\n',
    'program = "ring.rmr"\nrobots = 4\n[network]\nrto_ms = 0\nloss = 0.5\n',
]

_DIR: Path | None = None


def seeds() -> list[bytes]:
    physical = [p.read_bytes() for p in sorted((ROOT / "samples").glob("*.toml"))]
    extra = [b"[arena]\nwidth = 1.5\nheight = 1.5\n[robots]\ncount = 2\n[radio]\nloss = 1.0\n",
             b"[arena]\nwidth = 1.5\nheight = 1.5\n[robots]\npositions = []\n",
             b"[arena]\nwidth = 10\nheight = 10\ngrid = 4096\n[robots]\ncount = 2\n"
             b'placement = "grid"\n',
             b"[arena]\nwidth = 50\nheight = 50\n[robots]\ncount = 8000\n",
             b"seed = -1\n[arena]\nwidth = 1.5\nheight = 1.5\n[robots]\ncount = 2\n"]
    return physical + extra + [s.encode() for s in RUN_SEEDS]


def prepare() -> None:
    """Load and compile the simulator once (numba compiles its kernels on
    the first physical run, over 5 s of CPU when the cache is cold): that
    cost is the process's, not an input's."""
    one((ROOT / "samples" / "testbed.toml").read_bytes())


def _project() -> Path:
    global _DIR
    if _DIR is None:
        _DIR = Path(tempfile.mkdtemp(prefix="rmr-fuzz-scenario-"))
        for name, text in PROGRAMS.items():
            (_DIR / name).write_text(text, encoding="utf-8")
        (_DIR / "testbed.toml").write_bytes((ROOT / "samples" / "testbed.toml").read_bytes())
    return _DIR


def mutate(data: bytes, rng: random.Random) -> bytes:
    """A value swapped for another of the dictionary, line-wise (keeps TOML
    mostly valid, so the checks after parsing are reached)."""
    lines = data.split(b"\n")
    i = rng.randrange(len(lines))
    line = lines[i]
    if b"=" in line and rng.random() < 0.7:
        key = line.split(b"=", 1)[0]
        lines[i] = key + b"= " + rng.choice(VALUES)
    elif rng.random() < 0.6:
        lines.insert(i, rng.choice(KEYS) + b" = " + rng.choice(VALUES))
    else:
        lines.insert(i, rng.choice(HEADERS))
    return b"\n".join(lines)


# codes of a field of the file itself: these must come with its line
_FIELD_CODES = re.compile(r"error\[(E207|E30[0-5])\]")


def _check(result, file: Path, what: str):
    out = result.output
    if result.exit_code not in (0, 1):
        raise Finding("exit", f"{what} exited {result.exit_code}:\n{out[-1500:]}",
                      f"{what} exit {result.exit_code}")
    if result.exit_code == 1 and "error[" not in out:
        raise Finding("uncoded", f"{what} failed without a code:\n{out[-1500:]}",
                      f"{what}: an error without a code")
    for line in out.splitlines():
        m = _FIELD_CODES.search(line)
        if m and str(file) in line and not re.match(re.escape(str(file)) + r":\d+:\d+: error",
                                                     line):
            raise Finding("unlocated", f"{what} reported {m.group(1)} on {file} without a "
                          f"line:\n{out[-1500:]}", f"{what}: {m.group(1)} without its line")


def one(data: bytes):
    d = _project()
    path = d / "s.toml"
    path.write_bytes(data)
    text = data.decode("utf-8", "replace")
    if re.search(r"(?m)^\s*\[\s*arena\s*\]", text):
        from rmr.sim.scenario import parse_scenario
        sc, diags = parse_scenario(text, str(path))
        small = sc is not None and sc.count <= SMALL_SCENE and sc.grid <= 512
        if sc is not None and not small:
            return ("physical", "large", tuple(sorted({x.code for x in diags})))
        prog = d / ("move.rmr" if sc is not None and "t" in sc.areas else "p.rmr")
        r = cli("rmr", ["run", str(prog), "--world", str(path), "--until", RUN_SECONDS,
                        "--wall-limit", WALL_SECONDS, "--json"], allowed=(0, 1))
        _check(r, path, "rmr run --world")
        return ("physical", r.exit_code, r.codes)
    r = cli("rmr", ["run", str(path), "--until", RUN_SECONDS, "--wall-limit", WALL_SECONDS,
                    "--json"], allowed=(0, 1))
    _check(r, path, "rmr run scenario")
    return ("run", r.exit_code, r.codes)
