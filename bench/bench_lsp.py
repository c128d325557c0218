"""Language-server latency, with `rmr lsp --debounce-ms 0` in a subprocess
(as an editor runs it) on generated documents of 1,000, 10,000 and 20,000
lines: the time from a `didChange` to the `publishDiagnostics` for that
version, and of a semantic-tokens delta request after it. The median of 10
edits in the middle of the document.

    .venv/bin/python bench/bench_lsp.py [--lines 1000 10000 20000] [--edits 10]
                                        [--baseline REV] [--quick]

Two kinds of edit are timed, with the targets of issue #13 for both:
- `layout`: insert a space at the start of the middle line, then remove it
  (what most keystrokes between tokens are): re-lexes and re-parses one
  chunk;
- `token`: change a number in the middle rule, then change it back: the
  chunk is re-parsed and only its statements are checked again
  (rmr.typecheck.incremental; the rest of the program's check is kept).
Hover is timed after each edit too (the server's live view: no rebuild of
the whole document). The same edits are also timed in process (edit,
analysis, diagnostics JSON; no pipe, no protocol library), which is less
noisy on a loaded machine.

`--baseline REV` also measures the server of git revision REV (extracted
with `git archive` into a temporary directory) in the same command, so the
before/after ratio is measured on the same machine at the same time.
Also printed: the line-length case of issue #11 (H3), semantic tokens of
one 70 KB line, in process.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


ROOT = Path(__file__).resolve().parents[1]
TARGETS = {(kind, what, n): ms for kind in ("layout", "token")
           for (what, n), ms in {("change", 1000): 30, ("change", 10000): 100,
                                 ("change", 20000): 100, ("tokens", 10000): 30}.items()}


def generate(lines: int, seed: int = 1) -> str:
    """A valid program of about `lines` lines: declarations with doc
    comments, facts, linear and persistent rules, comprehensions, assertions."""
    rnd = random.Random(seed)
    out = ["// Generated for bench_lsp.", "type action beep(robot).", "", "location(R, s).",
           "!edge(r1, r2). !edge(r2, r1).", "?location(R, middle).", ""]
    i = 0
    while len(out) < lines - 1:
        k = rnd.randrange(5)
        if k == 0:
            out += [f"// step {i}: count down", f"p{i}(R, N), N > {i % 7}, M = N - 1 -o p{i + 1}(R, M)."]
        elif k == 1:
            out.append(f"p{i}(R, N), !edge(R, B) -o p{i + 1}(R, N), q{i}(B, R).")
        elif k == 2:
            out.append(f"p{i}(A, N) :- {{B | !edge(A, B) | p{i + 1}(B, N)}}.")
        elif k == 3:
            out += [f"p{i}(R, N),", "  location(R, L),", "  L != t",
                    f"  -o moveto(R, t),", f"     p{i + 1}(R, N)."]
        else:
            out.append(f"assert(p{i}(R, N), p{i + 1}(R, N), 5, beep(R)).")
        i += 1
    out.append("p0(R, 10).")
    return "\n".join(out[:lines]) + "\n"


def _pos(text: str, offset: int) -> T.Position:
    line = text.count("\n", 0, offset)
    return T.Position(line, offset - (text.rfind("\n", 0, offset) + 1))     # ASCII text


class Client:
    """A bare JSON-RPC client on the server's pipes: the time measured is the
    server's (and the pipe's), not a client library's parsing."""

    def __init__(self, proc):
        self.proc = proc
        self.ids = 0
        self.waiting: dict[int, asyncio.Future] = {}
        self.published: dict[int, asyncio.Future] = {}     # version -> when it arrived
        self.task = asyncio.ensure_future(self._read())

    @classmethod
    async def start(cls, cmd, env, cwd=None):
        proc = await asyncio.create_subprocess_exec(*cmd, env=env, cwd=cwd, stdin=asyncio.subprocess.PIPE,
                                                    stdout=asyncio.subprocess.PIPE,
                                                    limit=1 << 26)
        return cls(proc)

    async def _read(self):
        out = self.proc.stdout
        while True:
            length = None
            while True:
                line = await out.readline()
                if not line:
                    return
                if line.lower().startswith(b"content-length:"):
                    length = int(line.split(b":")[1])
                elif line.strip() == b"" and length is not None:
                    break
            msg = json.loads(await out.readexactly(length))
            now = time.perf_counter()
            if msg.get("method") == "textDocument/publishDiagnostics":
                fut = self.published.get(msg["params"].get("version"))
                if fut is not None and not fut.done():
                    fut.set_result(now)
            elif "id" in msg and "method" not in msg:
                fut = self.waiting.pop(msg["id"], None)
                if fut is not None:
                    fut.set_result(msg)

    def send(self, msg):
        body = json.dumps(msg).encode()
        self.proc.stdin.write(b"Content-Length: %d\r\n\r\n" % len(body) + body)

    def notify(self, method, params):
        self.send({"jsonrpc": "2.0", "method": method, "params": params})

    async def request(self, method, params):
        self.ids += 1
        fut = self.waiting[self.ids] = asyncio.get_running_loop().create_future()
        self.send({"jsonrpc": "2.0", "id": self.ids, "method": method, "params": params})
        return await asyncio.wait_for(fut, 300)

    def expect(self, version: int) -> asyncio.Future:
        fut = self.published[version] = asyncio.get_running_loop().create_future()
        return fut

    async def stop(self):
        try:
            await self.request("shutdown", None)
            self.notify("exit", None)
            await asyncio.wait_for(self.proc.wait(), 10)
        except (asyncio.TimeoutError, ConnectionError):
            self.proc.kill()
        self.task.cancel()


def _pos(text: str, offset: int) -> dict:
    line = text.count("\n", 0, offset)
    return {"line": line, "character": offset - (text.rfind("\n", 0, offset) + 1)}   # ASCII text


async def measure(server_cmd: list[str], env: dict, text: str, edits: int,
                  kind: str, cwd=None) -> dict[str, list[float]]:
    client = await Client.start(server_cmd, env, cwd)
    times: dict[str, list[float]] = {"open": [], "change": [], "tokens": [], "hover": []}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.rmr"
        path.write_text(text)
        await client.request("initialize", {"processId": None, "rootUri": Path(tmp).as_uri(),
                                            "capabilities": {"textDocument": {"semanticTokens": {
                                                "requests": {"full": {"delta": True}},
                                                "tokenTypes": [], "tokenModifiers": [],
                                                "formats": ["relative"]}}}})
        client.notify("initialized", {})
        uri = path.as_uri()
        ident = {"uri": uri}
        arrived = client.expect(1)
        t0 = time.perf_counter()
        client.notify("textDocument/didOpen", {"textDocument": {
            "uri": uri, "languageId": "rmr", "version": 1, "text": text}})
        times["open"].append(await asyncio.wait_for(arrived, 300) - t0)
        first = await client.request("textDocument/semanticTokens/full", {"textDocument": ident})
        result_id = first["result"].get("resultId")
        middle = text.index("\n", len(text) // 2) + 1
        number = text.index("N > ", middle) + 4          # a number in a rule after the middle
        version = 1
        for k in range(edits):
            version += 1
            if kind == "layout":
                p = _pos(text, middle)
                rng, new = (({"start": p, "end": p}, " ") if k % 2 == 0 else
                            ({"start": p, "end": {"line": p["line"], "character": 1}}, ""))
            else:
                p = _pos(text, number)
                rng = {"start": p, "end": {"line": p["line"], "character": p["character"] + 1}}
                new = "9" if k % 2 == 0 else text[number]
            arrived = client.expect(version)
            t0 = time.perf_counter()
            client.notify("textDocument/didChange", {
                "textDocument": {"uri": uri, "version": version},
                "contentChanges": [{"range": rng, "text": new}]})
            times["change"].append(await asyncio.wait_for(arrived, 300) - t0)
            t0 = time.perf_counter()
            if result_id is not None:
                got = await client.request("textDocument/semanticTokens/full/delta",
                                           {"textDocument": ident, "previousResultId": result_id})
                result_id = got["result"].get("resultId")
            else:                         # a server without delta support
                await client.request("textDocument/semanticTokens/full", {"textDocument": ident})
            times["tokens"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            await client.request("textDocument/hover", {"textDocument": ident, "position": {
                "line": p["line"] + 1, "character": 1}})
            times["hover"].append(time.perf_counter() - t0)
        await client.stop()
    return times


def long_line_tokens() -> tuple[float, float]:
    """H3: semantic tokens of 70 KB on one line and of the same statements
    one per line, in process (seconds, best of 3): equal when the time does
    not depend on line length."""
    from rmr.lsp.analysis import analyze
    from rmr.lsp.features import semantic_tokens
    facts = [f"p{i}(r1, {i})." for i in range(5000)]
    out = []
    for text in (" ".join(facts) + "\n", "\n".join(facts) + "\n"):
        an = analyze(text, "/tmp/long.rmr", "file:///tmp/long.rmr")
        an.tokens
        best = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            semantic_tokens(an)
            best = min(best, time.perf_counter() - t0)
        out.append(best)
    return out[0], out[1]


def in_process(n: int, kind: str, edits: int) -> float:
    """The server's own work for one didChange (the edit, the analysis, the
    diagnostics' JSON), in process, without the pipe and the protocol
    library: median seconds over `edits` edits made as `measure` makes them."""
    from rmr.lsp.incremental import IncrementalAnalysis
    from rmr.typecheck.incremental import check_program_state
    text = generate(n)
    inc = IncrementalAnalysis("/tmp/bench.rmr", text)

    def check(program, diags):
        return check_program_state(program, diags)
    inc.analyse(check)
    inc.diagnostics_json("utf-16", "file:///tmp/bench.rmr", lambda f: None)
    middle = text.index("\n", len(text) // 2) + 1
    number = text.index("N > ", middle) + 4
    times = []
    for k in range(edits):
        t0 = time.perf_counter()
        if kind == "layout":
            inc.edit(middle, middle, " ") if k % 2 == 0 else inc.edit(middle, middle + 1, "")
        else:
            inc.edit(number, number + 1, "9" if k % 2 == 0 else text[number])
        inc.analyse(check)
        inc.diagnostics_json("utf-16", "file:///tmp/bench.rmr", lambda f: None)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def baseline_server(rev: str, into: Path) -> Path:
    archive = subprocess.run(["git", "archive", rev, "rmr"], cwd=ROOT, capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive.stdout, check=True)
    return into


def row(label: str, xs: list[float], target: float | None = None) -> str:
    xs = sorted(xs)
    med = 1e3 * statistics.median(xs)
    p90 = 1e3 * xs[min(len(xs) - 1, int(0.9 * len(xs)))]
    mark = "" if target is None else f"   target <= {target} ms: {'met' if med <= target else 'NOT met'}"
    return f"  {label:<20} median {med:8.1f} ms   p90 {p90:8.1f} ms{mark}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--lines", type=int, nargs="+", default=[1000, 10000, 20000])
    ap.add_argument("--edits", type=int, default=10)
    ap.add_argument("--baseline", metavar="REV", help="also measure the server of this git revision")
    ap.add_argument("--quick", action="store_true", help="1,000 lines, 4 edits")
    ap.add_argument("--in-process", nargs=2, metavar=("LINES", "KIND"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.in_process:             # a worker: the `rmr` on PYTHONPATH, timed in process
        print(in_process(int(args.in_process[0]), args.in_process[1], args.edits))
        return
    if args.quick:
        args.lines, args.edits = [1000], 4
    servers = [("now", ROOT)]
    tmp = None
    if args.baseline:
        tmp = tempfile.TemporaryDirectory()
        servers.append((f"at {args.baseline}", baseline_server(args.baseline, Path(tmp.name))))
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    for name, root in servers:
        env = {**os.environ, "PYTHONPATH": str(root)}
        where = subprocess.run([sys.executable, "-c", "import rmr; print(rmr.__file__)"], cwd=root,
                               env=env, capture_output=True, text=True).stdout.strip()
        print(f"server {name}: {where}")
    one, many = long_line_tokens()
    print(f"H3, semantic tokens in process: 5,000 statements ({len(' '.join(f'p{i}(r1, {i}).' for i in range(5000))) // 1000} KB) "
          f"on one line {one * 1e3:.0f} ms, one per line {many * 1e3:.0f} ms (ratio {one / many:.2f})")
    for n in args.lines:
        text = generate(n)
        for name, root in servers:
            env = {**os.environ, "PYTHONPATH": str(root)}
            # `-m` puts the current directory first on sys.path: run in `root`
            # so that each server imports its own revision's `rmr`
            cmd = [sys.executable, "-m", "rmr.cli.rmr", "lsp", "--debounce-ms", "0"]
            for kind in ("layout", "token"):
                times = asyncio.run(measure(cmd, env, text, args.edits, kind, cwd=str(root)))
                print(f"\n{text.count(chr(10))} lines, server {name}, {args.edits} {kind} edits")
                print(row("open", times["open"]))
                print(row("change -> diagnostics", times["change"], TARGETS.get((kind, "change", n))))
                print(row("semantic tokens", times["tokens"], TARGETS.get((kind, "tokens", n))))
                print(row("hover", times["hover"]))
        # the same edits in process (no pipe, no protocol library): less noise
        for kind in ("layout", "token"):
            got = []
            for name, root in servers:
                env = {**os.environ, "PYTHONPATH": str(root)}
                out = subprocess.run([sys.executable, __file__, "--in-process", str(n), kind,
                                      "--edits", str(args.edits)], cwd=str(root), env=env,
                                     capture_output=True, text=True)
                got.append(f"{name} {1e3 * float(out.stdout.strip() or 'nan'):.1f} ms")
            print(f"\n{n} lines, {kind} edit -> diagnostics JSON, in process: " + ", ".join(got))
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
