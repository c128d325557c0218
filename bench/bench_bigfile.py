"""The front end on a huge file (issue #11, H4): N one-line facts
(`p(R).`, 6 bytes each; 2,000,000 of them are 12 MB, under the 16 MiB input
limit) through lex, lex+parse, check and compile, each stage in a fresh
process so that its peak RSS is its own.

Reported per stage: seconds, microseconds per fact, peak RSS and bytes per
fact, and the time as a multiple of lexing alone (the baseline, measured in
the same command), so the numbers compare across machines and loads.

    .venv/bin/python bench/bench_bigfile.py [--facts N] [--kind p|f] [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

STAGES = ("lex", "parse", "check", "compile")


def text_of(n: int, kind: str) -> str:
    if kind == "p":
        return "p(R).\n" * n
    return "".join(f"f(R, {i % 50000}).\n" for i in range(n))


def run_stage(stage: str, n: int, kind: str) -> dict:
    """In this process: one stage on a fresh text; returns seconds and peak RSS."""
    import resource
    import time
    text = text_of(n, kind)
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    t0 = time.perf_counter()
    if stage == "lex":
        from rmr.parser import lex
        lex(text, "big.rmr")
    elif stage == "parse":
        from rmr.parser import parse
        parse(text, "big.rmr")
    elif stage == "check":
        from rmr.typecheck import check_source
        check_source(text, "big.rmr")
    else:
        from rmr.codegen.driver import compile_checked
        from rmr.typecheck import check_source
        compile_checked(check_source(text, "big.rmr"))
    seconds = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    return {"seconds": seconds, "rss": peak, "text_rss": base}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--facts", type=int, default=2_000_000)
    ap.add_argument("--kind", choices=["p", "f"], default="p",
                    help="p: `p(R).`; f: `f(R, k).` with 50,000 distinct k")
    ap.add_argument("--quick", action="store_true", help="100,000 facts")
    ap.add_argument("--stage", choices=STAGES, help=argparse.SUPPRESS)
    args = ap.parse_args()
    n = 100_000 if args.quick else args.facts
    if args.stage:
        print(json.dumps(run_stage(args.stage, n, args.kind)))
        return
    size = len(text_of(n, args.kind))
    print(f"{n:,} facts (`{'p(R).' if args.kind == 'p' else 'f(R, k).'}`), {size / 1e6:.1f} MB")
    print(f"{'stage':<10}{'seconds':>9}{'us/fact':>9}{'x lex':>7}{'peak RSS MB':>13}{'B/fact':>8}")
    results = {}
    for stage in STAGES:
        out = subprocess.run([sys.executable, __file__, "--stage", stage, "--facts", str(n),
                              "--kind", args.kind], capture_output=True, text=True,
                             env={**os.environ, "PYTHONHASHSEED": "0"})
        if out.returncode != 0:
            print(f"{stage:<10} failed: {out.stderr.strip().splitlines()[-1:]}")
            continue
        r = results[stage] = json.loads(out.stdout)
        lex_t = results.get("lex", r)["seconds"]
        grown = r["rss"] - r["text_rss"]
        print(f"{stage:<10}{r['seconds']:>9.2f}{r['seconds'] / n * 1e6:>9.1f}"
              f"{r['seconds'] / lex_t:>7.1f}{r['rss'] / 2**20:>13.0f}{grown / n:>8.0f}")


if __name__ == "__main__":
    main()
