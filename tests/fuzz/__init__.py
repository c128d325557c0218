"""The fuzzing framework: mutation engine, run loop, finding detection, corpus.

A fuzzer is a module `tests/fuzz/fuzz_<name>.py` defining

    NAME = "<name>"
    def seeds() -> list[bytes]          # the initial corpus
    def one(data: bytes) -> object      # run one input; raise Finding on a bug
                                        # (exit 3, traceback, crash...); may return
                                        # hashable features ("behaviour seen")
    optional: def mutate(data: bytes, rng: random.Random) -> bytes
    optional: TOKENS: list[bytes]       # dictionary for the token-level mutator
    optional: MAX_LEN: int              # inputs are cut to this many bytes
    optional: def prepare() -> None     # one-time warm-up (imports, JIT) run in
                                        # the parent before a worker is forked, so
                                        # that no input is charged for it

`campaign(module, seconds, seed)` runs the fuzzer in a forked worker
process, so that a hang (CPU time over HANG_SECONDS), a memory blow-up (RSS
over RSS_LIMIT) or a hard crash (the worker dies) is a finding too and the
campaign goes on with a fresh worker. Every finding with a new key is
written, minimised, to `tests/fuzz/crashes/<name>/<sha1>.bin` and kept
forever; `test_corpus.py` replays those files through `one()`.

The verdict does not depend on the machine's load: time is the CPU time of
the worker and all its descendants (live ones from /proc, reaped ones
through their parents' cutime/cstime), and memory their summed resident
size. Wall time only backs that up (WALL_LIMIT, 10x the CPU limit, catches
an input that blocks without using CPU). Every finding is confirmed by
running the input again, alone, in a fresh worker (`Worker.judge`): one that
does not recur with the same key is counted as `flaky`, not saved.

Guidance is behavioural, not coverage: an input whose features (what
`one` returns, e.g. exit status and diagnostic codes) were never seen joins
the corpus. Invariant: with the same seed, the same fuzzer and the same
number of inputs, the inputs tried are the same.
"""

from __future__ import annotations

import gc
import hashlib
import importlib
import multiprocessing
import os
import pkgutil
import random
import re
import resource
import signal
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

HERE = Path(__file__).resolve().parent
CRASHES = HERE / "crashes"
HANG_SECONDS = 5.0                 # CPU seconds one input may take (worker + children)
RSS_LIMIT = 1 << 30                # bytes of resident memory an input may add (worker + children)
WALL_LIMIT = 10 * HANG_SECONDS     # wall seconds: only a safety net for an input that blocks
MAX_LEN = 64 * 1024                # default cut of a mutated input
MINIMISE_SECONDS = 20.0


class Finding(Exception):
    """A bug found by one input. `key` identifies it for deduplication: two
    inputs with the same key are taken to be the same bug."""

    def __init__(self, kind: str, message: str, key: str | None = None):
        super().__init__(f"{kind}: {message}")
        self.kind = kind
        self.message = message
        self.key = key or f"{kind}: {message[:120]}"


def exception_key(e: BaseException) -> str:
    """`Type at file:line` of the innermost frame inside rmr/ (else the last frame)."""
    tb = traceback.extract_tb(e.__traceback__)
    frames = [f for f in tb if f"{os.sep}rmr{os.sep}" in f.filename] or tb
    where = f"{Path(frames[-1].filename).name}:{frames[-1].lineno}" if frames else "?"
    return f"{type(e).__name__} at {where}"


def finding_from_exception(e: BaseException, what: str = "") -> Finding:
    text = "".join(traceback.format_exception(type(e), e, e.__traceback__))[-4000:]
    return Finding("traceback", f"{what}{type(e).__name__}: {e}\n{text}", exception_key(e))


# ---------------------------------------------------------------- mutation

_TOKEN = re.compile(rb'"(?:[^"\\\n]|\\.)*"?|//[^\n]*|/\*|\*/|[0-9]+(?:\.[0-9]+)?(?:[eE][-+]?[0-9]+)?'
                    rb'|[A-Za-z_][A-Za-z0-9_]*|-o|:-|!=|<=|>=|\s+|.', re.S)
INTERESTING = [b"\x00", b"\xff", b"\r", b"\r\n", b"\x0c", b"\x1b[31m", b"\xe2\x80\xa8", b"\xc3",
               b"0", b"-1", b"2147483647", b"2147483648", b"1e-50", b"1e39", b"3.4e38", b"65536",
               b"\n", b"\t", b" ", b"(", b")", b"{", b"}", b"\"", b"\\", b"/*", b"//", b"*/"]


def tokens_of(data: bytes) -> list[bytes]:
    return _TOKEN.findall(data)


def mutate_bytes(data: bytes, rng: random.Random, corpus: list[bytes] = ()) -> bytes:
    """One random byte-level edit."""
    b = bytearray(data)
    op = rng.randrange(8)
    n = len(b)
    if n == 0 or op == 0:                                   # insert an interesting chunk
        pos = rng.randint(0, n)
        return bytes(b[:pos] + rng.choice(INTERESTING) + b[pos:])
    pos = rng.randrange(n)
    if op == 1:                                             # flip a bit
        b[pos] ^= 1 << rng.randrange(8)
    elif op == 2:                                           # random byte
        b[pos] = rng.randrange(256)
    elif op == 3:                                           # delete a range
        del b[pos:pos + rng.randint(1, max(1, min(64, n - pos)))]
    elif op == 4:                                           # duplicate a range
        end = min(n, pos + rng.randint(1, 64))
        b[pos:pos] = b[pos:end] * rng.randint(1, 4)
    elif op == 5 and corpus:                                # splice with another input
        other = rng.choice(corpus)
        if other:
            j = rng.randrange(len(other))
            b = b[:pos] + other[j:j + rng.randint(1, 256)] + b[pos + rng.randint(0, 16):]
    elif op == 6:                                           # truncate
        del b[pos:]
    else:                                                   # swap two ranges
        q = rng.randrange(n)
        k = rng.randint(1, 16)
        x, y = bytes(b[pos:pos + k]), bytes(b[q:q + k])
        if pos + k <= q or q + k <= pos:
            b[pos:pos + len(x)], b[q:q + len(y)] = y, x
    return bytes(b)


def mutate_tokens(data: bytes, rng: random.Random, dictionary: list[bytes],
                  corpus: list[bytes] = ()) -> bytes:
    """One token-level edit: delete, duplicate, swap, replace, insert from the
    dictionary, repeat a run many times (deep nesting, long lists)."""
    toks = tokens_of(data)
    n = len(toks)
    op = rng.randrange(8)
    if n == 0 or op == 0:
        pos = rng.randint(0, n)
        toks[pos:pos] = [rng.choice(dictionary)]
        return b"".join(toks)
    i = rng.randrange(n)
    j = min(n, i + rng.randint(1, 8))
    if op == 1:
        del toks[i:j]
    elif op == 2:
        toks[i:i] = toks[i:j]
    elif op == 3:
        k = rng.randrange(n)
        toks[i], toks[k] = toks[k], toks[i]
    elif op == 4:
        toks[i] = rng.choice(dictionary)
    elif op == 5:                                           # amplify: repeat a run
        reps = rng.choice([2, 8, 50, 200, 1000, 5000])
        toks[i:i] = toks[i:j] * reps
    elif op == 6 and corpus:                                # splice tokens of another input
        other = tokens_of(rng.choice(corpus))
        if other:
            a = rng.randrange(len(other))
            toks[i:i] = other[a:a + rng.randint(1, 32)]
    else:
        toks[i:i] = [rng.choice(dictionary), b" "]
    return b"".join(toks)


def default_mutate(data: bytes, rng: random.Random, dictionary: list[bytes],
                   corpus: list[bytes] = ()) -> bytes:
    for _ in range(rng.choice([1, 1, 1, 2, 3, 5])):
        if dictionary and rng.random() < 0.6:
            data = mutate_tokens(data, rng, dictionary, corpus)
        else:
            data = mutate_bytes(data, rng, corpus)
    return data


# ---------------------------------------------------------------- worker

def _rss_bytes(pid: int) -> int:
    try:
        with open(f"/proc/{pid}/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, IndexError, ValueError):
        return 0


def _children(pid: int) -> list[int]:
    out = []
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return out
    for tid in tasks:
        try:
            with open(f"/proc/{pid}/task/{tid}/children") as f:
                out.extend(int(c) for c in f.read().split())
        except (OSError, ValueError):
            pass
    return out


def process_tree(pid: int) -> list[int]:
    """`pid` and its live descendants."""
    tree, todo = [], [pid]
    while todo and len(tree) < 10_000:
        p = todo.pop()
        tree.append(p)
        todo.extend(_children(p))
    return tree


def _cpu_seconds(pid: int) -> float:
    """CPU time of `pid` and of its children it has waited for."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return sum(int(x) for x in fields[11:15]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return 0.0


def tree_cpu_seconds(pid: int) -> float:
    """CPU time of `pid` and all its descendants, live or reaped: a reaped
    process is in its parent's cutime, a live one counts itself."""
    return sum(_cpu_seconds(p) for p in process_tree(pid))


def _pss_bytes(pid: int) -> int:
    """Proportional resident size: a forked child's pages shared with its
    parent are not counted twice."""
    try:
        with open(f"/proc/{pid}/smaps_rollup") as f:
            for line in f:
                if line.startswith("Pss:"):
                    return int(line.split()[1]) * 1024
    except (OSError, IndexError, ValueError):
        pass
    return _rss_bytes(pid)


def tree_rss_bytes(pid: int) -> int:
    """Resident size of `pid` plus the proportional size of its descendants."""
    tree = process_tree(pid)
    return _rss_bytes(pid) + sum(_pss_bytes(p) for p in tree[1:])


def _worker(module_name: str, conn) -> None:
    module = importlib.import_module(module_name)
    sys.setrecursionlimit(max(sys.getrecursionlimit(), 1000))
    while True:
        try:
            data = conn.recv()
        except EOFError:
            return
        try:
            features = module.one(data)
            reply = ("ok", _hashable(features))
        except Finding as f:
            reply = ("finding", (f.kind, f.message, f.key))
        except BaseException as e:  # noqa: BLE001 - one() itself failed
            f = finding_from_exception(e, "one() raised ")
            reply = ("finding", (f.kind, f.message, f.key))
        # the next input starts without this one's cyclic garbage (a physical
        # run leaves ~100 MB of it): the memory verdict is about one input
        gc.collect()
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
        conn.send((reply, peak))


def _hashable(x):
    try:
        hash(x)
        return x
    except TypeError:
        return repr(x)


_PREPARED: set[str] = set()


def _prepare(module_name: str) -> None:
    """Run the fuzzer's `prepare()` once in this process: forked workers
    inherit what it loaded and compiled."""
    if module_name not in _PREPARED:
        _PREPARED.add(module_name)
        prepare = getattr(importlib.import_module(module_name), "prepare", None)
        if prepare is not None:
            prepare()


class Worker:
    """A forked process running `one()` on the inputs it is sent."""

    def __init__(self, module_name: str):
        self.module_name = module_name
        self.proc = None
        self.conn = None
        self.base = 0

    def start(self):
        _prepare(self.module_name)
        ctx = multiprocessing.get_context("fork")
        parent, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker, args=(self.module_name, child), daemon=True)
        self.proc.start()
        child.close()
        self.conn = parent
        # the forked worker starts with the parent's pages (a test run that has
        # imported everything is large): the limit is on what an input adds
        time.sleep(0.05)
        self.base = _rss_bytes(self.proc.pid)

    def stop(self):
        if self.proc is not None and self.proc.is_alive():
            for p in reversed(process_tree(self.proc.pid)[1:]):   # its children too
                try:
                    os.kill(p, signal.SIGKILL)
                except OSError:
                    pass
            self.proc.kill()
        if self.proc is not None:
            self.proc.join(5)
        self.proc = self.conn = None

    def judge(self, data: bytes):
        """`run`, with a finding confirmed by a re-run alone in a fresh
        worker: ('ok', features), ('finding', Finding) when the re-run gives
        the same key, else ('flaky', Finding) (the first run's)."""
        status, res = self.run(data)
        if status == "ok":
            return status, res
        self.stop()
        again, res2 = self.run(data)
        if again == "finding" and res2.key == res.key:
            return "finding", res2
        return "flaky", res

    def run(self, data: bytes):
        """('ok', features) or ('finding', Finding), on one run."""
        if self.proc is None:
            self.start()
        pid = self.proc.pid
        cpu0 = tree_cpu_seconds(pid)
        t0 = time.monotonic()
        try:
            self.conn.send(data)
        except (BrokenPipeError, OSError):
            self.stop()
            return "finding", Finding("crash", "the worker died before the input was sent", "crash: send")
        while True:
            if self.conn.poll(0.05):
                try:
                    reply, peak = self.conn.recv()
                except (EOFError, OSError):
                    break
                status, payload = reply
                # (ru_maxrss is not used: a forked worker inherits the parent's
                # high-water mark; the resident size is sampled while it runs)
                if status == "finding":
                    return "finding", Finding(*payload)
                return "ok", payload
            if not self.proc.is_alive():
                break
            cpu = tree_cpu_seconds(pid) - cpu0
            wall = time.monotonic() - t0
            if cpu > HANG_SECONDS:
                self.stop()
                return "finding", Finding("hang", f"one input took over {HANG_SECONDS:g} s of CPU "
                                          f"({wall:.1f} s wall)", "hang")
            if wall > WALL_LIMIT:
                self.stop()
                return "finding", Finding("stuck", f"one input took {wall:.0f} s of wall time "
                                          f"but only {cpu:.1f} s of CPU", "stuck")
            rss = tree_rss_bytes(pid)
            if rss > RSS_LIMIT + self.base:
                self.stop()
                return "finding", Finding("rss", f"resident memory reached {rss >> 20} MB", "rss")
        code = self.proc.exitcode
        self.stop()
        return "finding", Finding("crash", f"the worker died (exit code {code})", f"crash: {code}")


# ---------------------------------------------------------------- campaigns

@dataclass
class Stats:
    name: str
    inputs: int = 0
    seconds: float = 0.0
    corpus: int = 0
    findings: dict = field(default_factory=dict)      # key -> (Finding, saved path)
    flaky: int = 0                                    # findings a re-run did not confirm

    def line(self) -> str:
        rate = self.inputs / self.seconds if self.seconds else 0.0
        return (f"{self.name}: {self.inputs} inputs in {self.seconds:.0f} s ({rate:.1f}/s), "
                f"corpus {self.corpus}, {len(self.findings)} unique finding"
                f"{'s' if len(self.findings) != 1 else ''}"
                + (f", {self.flaky} unconfirmed" if self.flaky else ""))


def fuzzer_names() -> list[str]:
    return sorted(m.name[len("fuzz_"):] for m in pkgutil.iter_modules([str(HERE)])
                  if m.name.startswith("fuzz_"))


def load(name: str):
    return importlib.import_module(f"tests.fuzz.fuzz_{name}")


def crash_files(name: str) -> list[Path]:
    return sorted((CRASHES / name).glob("*.bin"))


def save_crash(name: str, data: bytes) -> Path:
    d = CRASHES / name
    d.mkdir(parents=True, exist_ok=True)
    path = d / (hashlib.sha1(data).hexdigest()[:16] + ".bin")
    path.write_bytes(data)
    return path


def minimise(worker: Worker, data: bytes, key: str, budget: float = MINIMISE_SECONDS) -> bytes:
    """Cut chunks out of `data` while the same finding key reproduces."""
    deadline = time.monotonic() + budget
    chunk = max(1, len(data) // 2)
    while chunk >= 1 and time.monotonic() < deadline:
        i, shrunk = 0, False
        while i < len(data) and time.monotonic() < deadline:
            cand = data[:i] + data[i + chunk:]
            status, res = worker.run(cand)
            if status == "finding" and res.key == key:
                data, shrunk = cand, True
            else:
                i += chunk
        if not shrunk:
            chunk //= 2
    return data


def campaign(module, seconds: float, seed: int = 0, *, max_inputs: int | None = None,
             save: bool = True, log=None) -> Stats:
    """Fuzz `module` for `seconds` (or `max_inputs`) from `seed`."""
    name = module.NAME
    rng = random.Random(seed)
    stats = Stats(name)
    dictionary = list(getattr(module, "TOKENS", []))
    cut = getattr(module, "MAX_LEN", MAX_LEN)
    mutate = getattr(module, "mutate", None)
    corpus: list[bytes] = list(module.seeds())
    seen: set = set()
    worker = Worker(module.__name__)
    start = time.monotonic()
    last_log = start
    queue = list(corpus)                          # seeds run first, as they are
    try:
        while time.monotonic() - start < seconds and (max_inputs is None or stats.inputs < max_inputs):
            if queue:
                data = queue.pop(0)
            else:
                parent = rng.choice(corpus) if corpus else b""
                if mutate is not None and rng.random() < 0.7:
                    data = mutate(parent, rng)
                else:
                    data = default_mutate(parent, rng, dictionary, corpus)
                data = data[:cut]
            stats.inputs += 1
            status, res = worker.judge(data)
            if status == "ok":
                if res is not None and res not in seen:
                    seen.add(res)
                    if data not in corpus:
                        corpus.append(data)
            elif status == "flaky":
                stats.flaky += 1
                if log:
                    log(f"{name}: not confirmed by a re-run (not saved): {res.key}\n"
                        f"  {res.message.splitlines()[0][:200]}\n  input {data[:300]!r}")
            elif res.key not in stats.findings:
                small = minimise(worker, data, res.key) if save else data
                if small != data and worker.judge(small)[0] != "finding":
                    small = data                # a cut that only reproduced by chance
                path = save_crash(name, small) if save else None
                stats.findings[res.key] = (res, path)
                if log:
                    log(f"{name}: FINDING {res.key}\n  {res.message.splitlines()[0][:300]}\n  -> {path}")
            if log and time.monotonic() - last_log > 60:
                last_log = time.monotonic()
                stats.seconds, stats.corpus = last_log - start, len(corpus)
                log(stats.line())
    finally:
        worker.stop()
    stats.seconds = time.monotonic() - start
    stats.corpus = len(corpus)
    return stats


# ---------------------------------------------------------------- helpers for fuzzers

# Bytes a terminal must never receive raw from a diagnostic: C0 controls but
# tab and newline, DEL, and C1 controls (ESC starts escape sequences).
RAW_CONTROL = re.compile("[\x00-\x08\x0b-\x1f\x7f\x80-\x9f]")
CODE_IN_OUTPUT = re.compile(r"\b(?:error|warning)\[([EW]\d{3})\]")


@dataclass(frozen=True)
class CliResult:
    exit_code: int
    output: str                 # stdout and stderr
    codes: frozenset


def cli(program: str, args: list[str], *, allowed=(0, 1, 2)) -> CliResult:
    """Run `rmrc` or `rmr` in this process (click's runner); a Finding when it
    raises, exits 3 or with a status outside `allowed`, says "internal
    error" or prints a raw control character."""
    from click.testing import CliRunner
    if program == "rmrc":
        from rmr.cli.rmrc import rmrc as group
    else:
        from rmr.cli.rmr import rmr as group
    result = CliRunner().invoke(group, args, catch_exceptions=True)
    what = f"`{program} {' '.join(args)}`"
    exc = result.exception
    if exc is not None and not isinstance(exc, SystemExit):
        raise finding_from_exception(exc, f"{what} raised ")
    out = result.output                 # click >= 8.2: stdout and stderr interleaved
    if "internal error" in out or "Traceback" in out:
        raise Finding("exit3", f"{what} reported an internal error:\n{out[-2000:]}",
                      f"internal error in {program} {args[0]}")
    if result.exit_code not in allowed:
        raise Finding("exit", f"{what} exited {result.exit_code}:\n{out[-2000:]}",
                      f"{program} {args[0]} exit {result.exit_code}")
    m = RAW_CONTROL.search(out)
    if m:
        raise Finding("raw-control", f"{what} printed the raw control character "
                      f"{m.group()!r}:\n{out[max(0, m.start() - 200):m.end() + 200]!r}",
                      f"{program} {args[0]} prints raw control characters")
    return CliResult(result.exit_code, out, frozenset(CODE_IN_OUTPUT.findall(out)))
