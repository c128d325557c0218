"""`make bench`: every benchmark under bench/, one after another.

Each benchmark is its own script (run it alone for its options); this runs
them with their default sizes, or small ones with `--quick`, prints each
one's report as it comes, and ends with a table of what passed. A failing
benchmark does not stop the others; the exit status is 1 if any failed.

    .venv/bin/python bench/run_all.py [--quick] [--only NAME ...]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

# name -> (script, default arguments, quick arguments)
BENCHES: dict[str, tuple[str, list[str], list[str]]] = {
    "frontend":   ("bench_frontend.py", [], ["--rules", "2000", "--repeat", "1"]),
    "compile":    ("bench_compile.py", [], ["--rules", "500", "--repeat", "1"]),
    "vm":         ("bench_vm.py", [], ["--quick"]),
    "lsp":        ("bench_lsp.py", [], ["--lines", "1000", "--edits", "5"]),
    "transport":  ("bench_transport.py", [], ["--hops", "100", "--facts", "200", "--robots", "4"]),
    "avoidance":  ("bench_avoidance.py", [], ["--seeds", "1"]),
    "scheduler":  ("bench_scheduler.py", [], ["--seeds", "3"]),
    "throughput": ("bench_sim_throughput.py", [], ["--seconds", "1", "--sizes", "10,100,1000"]),
    "scale":      ("bench_scale.py", [], ["--quick"]),
    "formation":  ("formation_experiments.py", ["all"], ["all", "--quick"]),
    "verify":     ("bench_verify.py", [], ["--quick"]),
    "run_summary": ("bench_run_summary.py", [], ["--robots", "1000", "--repeat", "1"]),
    "replay":     ("bench_replay.py", [], ["--robots", "200", "--seconds", "20", "--repeat", "1"]),
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="small sizes, for a smoke run")
    ap.add_argument("--only", nargs="+", choices=sorted(BENCHES), default=None)
    args = ap.parse_args(argv)
    results: list[tuple[str, int, float]] = []
    for name, (script, normal, quick) in BENCHES.items():
        if args.only and name not in args.only:
            continue
        command = [sys.executable, str(HERE / script), *(quick if args.quick else normal)]
        print(f"\n=== {name}: {' '.join(command[1:])}", flush=True)
        start = time.perf_counter()
        code = subprocess.run(command, cwd=HERE.parent).returncode
        results.append((name, code, time.perf_counter() - start))
    print("\n=== summary")
    for name, code, seconds in results:
        print(f"  {name:<11} {'ok' if code == 0 else f'FAILED (exit {code})':<16} {seconds:7.1f} s")
    return 0 if all(code == 0 for _, code, _ in results) else 1


if __name__ == "__main__":
    sys.exit(main())
