"""Language-server latency: time from a `didChange` to the
`publishDiagnostics` for that version, on generated 1,000- and 10,000-line
documents, with `rmr lsp` in a subprocess (as an editor runs it).

    .venv/bin/python bench/bench_lsp.py [--lines 1000 10000] [--edits 20] [--debounce-ms 150]

The figure includes the server's debounce (the quiet time it waits after an
edit); the run with `--debounce-ms 0` is the analysis itself (parse, check,
diagnostics to LSP). Also timed: semantic tokens and a hover, per request.
"""

from __future__ import annotations

import argparse
import asyncio
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path

from lsprotocol import types as T
from pytest_lsp import ClientServerConfig, client_capabilities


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


async def measure(text: str, edits: int, debounce_ms: int) -> dict[str, list[float]]:
    server = [sys.executable, "-m", "rmr.cli.rmr", "lsp", "--debounce-ms", str(debounce_ms)]
    client = await ClientServerConfig(server_command=server).start()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.rmr"
        path.write_text(text)
        await client.initialize_session(T.InitializeParams(
            capabilities=client_capabilities("visual-studio-code"), root_uri=Path(tmp).as_uri()))
        uri = path.as_uri()

        async def published(waiter, version: int) -> float:
            """When the diagnostics of `version` arrived."""
            while True:
                params = await asyncio.wait_for(waiter, 120)
                if params.version == version:
                    return time.perf_counter()
                waiter = client.wait_for_notification(T.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)

        times: dict[str, list[float]] = {"open": [], "change": [], "tokens": [], "hover": []}
        waiter = client.wait_for_notification(T.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
        t0 = time.perf_counter()
        client.text_document_did_open(T.DidOpenTextDocumentParams(T.TextDocumentItem(uri, "rmr", 1, text)))
        times["open"].append(await published(waiter, 1) - t0)
        lines = text.count("\n")
        line = lines // 2
        version = 1
        for k in range(edits):
            version += 1
            # Alternately insert a space in the middle of the document and remove it.
            rng = (T.Range(T.Position(line, 0), T.Position(line, 0)) if k % 2 == 0
                   else T.Range(T.Position(line, 0), T.Position(line, 1)))
            change = T.TextDocumentContentChangePartial(rng, " " if k % 2 == 0 else "")
            waiter = client.wait_for_notification(T.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
            t0 = time.perf_counter()
            client.text_document_did_change(T.DidChangeTextDocumentParams(
                T.VersionedTextDocumentIdentifier(version, uri), [change]))
            times["change"].append(await published(waiter, version) - t0)
            t0 = time.perf_counter()
            await client.text_document_semantic_tokens_full_async(T.SemanticTokensParams(T.TextDocumentIdentifier(uri)))
            times["tokens"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            await client.text_document_hover_async(T.HoverParams(T.TextDocumentIdentifier(uri), T.Position(line + 1, 1)))
            times["hover"].append(time.perf_counter() - t0)
        await client.shutdown_session()
        await client.stop()
    return times


def analysis_cpu(text: str, repeat: int = 3) -> float:
    """CPU seconds, best of `repeat`, of what the server does per change:
    parse + check + diagnostics to LSP (insensitive to other load on the machine)."""
    import gc
    from rmr.lsp.analysis import analyze
    from rmr.lsp.features import diagnostics
    gc.set_threshold(100_000, 50, 100)        # as `rmr lsp` sets it
    path = str(Path(tempfile.gettempdir()) / "bench.rmr")
    best = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        diagnostics(analyze(text, path, Path(path).as_uri()))
        best = min(best, time.process_time() - t0)
    return best


def row(name: str, xs: list[float]) -> str:
    xs = sorted(xs)
    p90 = xs[min(len(xs) - 1, int(0.9 * len(xs)))]
    return f"{name:<8} median {1e3 * statistics.median(xs):8.1f} ms   p90 {1e3 * p90:8.1f} ms   max {1e3 * xs[-1]:8.1f} ms"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--lines", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--edits", type=int, default=20)
    ap.add_argument("--debounce-ms", type=int, nargs="+", default=[150, 0])
    args = ap.parse_args()
    for n in args.lines:
        text = generate(n)
        print(f"\n{text.count(chr(10))} lines: analysis per change, in process: "
              f"{1e3 * analysis_cpu(text):.0f} ms CPU")
        for debounce in args.debounce_ms:
            times = asyncio.run(measure(text, args.edits, debounce))
            print(f"\n{text.count(chr(10))} lines, debounce {debounce} ms, {args.edits} edits")
            print(row("open", times["open"]))
            print(row("change", times["change"]))
            print(row("tokens", times["tokens"]))
            print(row("hover", times["hover"]))


if __name__ == "__main__":
    main()
