"""`rmr run` reporting at fleet scale: the summary table against `--json`.

    .venv/bin/python bench/bench_run_summary.py [--robots N] [--repeat K]

Runs samples/s_to_t_moveto.rmr on N robots (default 10,000) through the real
CLI (a subprocess each time, stdout to a file) three ways: `--json`, the
default summary (a screenful of robots, the rest aggregated) and `--all`
(every robot). Prints the median wall time of each and the summary's ratio to
the `--json` run; the run itself is the same in all three, so the ratio says
what the reporting costs. Exit status 1 if the summary takes more than 1.5x
the `--json` run (issue #13: it took 4.5x, printing alone).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "samples" / "s_to_t_moveto.rmr"
LIMIT = 1.5


def timed(args: list[str], repeat: int) -> tuple[float, int]:
    times, size = [], 0
    with tempfile.TemporaryFile() as out:
        for _ in range(repeat):
            out.seek(0)
            out.truncate()
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "rmr.cli.rmr", "run", str(SAMPLE), *args],
                           stdout=out, stderr=subprocess.DEVNULL, check=True, cwd=ROOT)
            times.append(time.perf_counter() - t0)
            size = out.tell()
    return statistics.median(times), size


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robots", type=int, default=10_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    n = ["--robots", str(args.robots)]
    rows = {name: timed(n + extra, args.repeat)
            for name, extra in (("--json", ["--json"]), ("summary", []), ("--all", ["--all"]))}
    base = rows["--json"][0]
    print(f"rmr run {SAMPLE.name} --robots {args.robots}: median of {args.repeat}")
    print(f"  {'output':<10} {'wall s':>8} {'vs --json':>10} {'stdout bytes':>13}")
    for name, (t, size) in rows.items():
        print(f"  {name:<10} {t:8.2f} {t / base:9.2f}x {size:13,}")
    ratio = rows["summary"][0] / base
    ok = ratio <= LIMIT
    print(f"summary / --json = {ratio:.2f}x (limit {LIMIT}x): {'ok' if ok else 'TOO SLOW'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
