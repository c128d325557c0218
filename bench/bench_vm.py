"""VM throughput: rule firings per second on three workloads, and the same
programs in CLIPS 6.3 when the `clips` command is installed (Debian package
`clips`), with the ratio.

    python bench/bench_vm.py            # full sizes
    python bench/bench_vm.py --quick    # small sizes (CI smoke run)

Workloads:
  countdown  one robot, `count(R, N), N > 0, M = N - 1 -o count(R, M).`
  ring       a token passed around a ring of robots, one hop per firing,
             through the logical fleet (reliable network, 1 ms latency)
  closure    transitive closure of a chain of persistent edge facts
             (`:-` rules, once per match), on one robot

RMR time is process CPU time of the run (compilation excluded); CLIPS time
is measured inside CLIPS with `(time)` around `(run)`, so its start-up and
parsing are excluded too.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rmr.codegen.decode import decode  # noqa: E402
from rmr.codegen.encode import encode  # noqa: E402
from rmr.codegen.lower import lower  # noqa: E402
from rmr.fleet.fleet import FleetConfig, run_fleet  # noqa: E402
from rmr.fleet.network import NetworkConfig  # noqa: E402
from rmr.typecheck import check_source  # noqa: E402
from rmr.vm.machine import VM, LoadedProgram  # noqa: E402


def load(text: str) -> LoadedProgram:
    checked = check_source(text, "bench.rmr")
    errors = [d for d in checked.diagnostics if d.is_error]
    if errors:
        raise SystemExit(f"bench program does not compile: {errors[0].message}")
    return LoadedProgram(decode(encode(lower(checked))))


# ------------------------------------------------------------------ workloads

def on_one_robot(rmr: str):
    """A runner for a one-robot workload: firings and CPU seconds to quiescence."""
    def run_rmr():
        vm = VM(load(rmr), "r1", 0, work_budget=10**9, capacity=10**7)
        vm.start(0)
        t = time.process_time()
        vm.compute_predicate()
        return vm.firings, time.process_time() - t
    return run_rmr


def countdown(n: int):
    rmr = f"count(r1, {n}).\ncount(R, N), N > 0, M = N - 1 -o count(R, M).\n"
    clips = (f"(deffacts start (count {n}))\n"
             "(defrule dec ?f <- (count ?n&:(> ?n 0)) => (retract ?f) (assert (count (- ?n 1))))\n")

    return on_one_robot(rmr), clips


def ring(robots: int, hops: int):
    names = [f"r{i}" for i in range(1, robots + 1)]
    links = " ".join(f"!next({a}, {b})." for a, b in zip(names, names[1:] + names[:1]))
    rmr = (f"{links}\ntoken(r1, {hops}).\n"
           "token(A, K), !next(A, B), K > 0, J = K - 1 -o token(B, J).\n"
           "token(A, 0) -o !holder(A).\n")
    clips_links = " ".join(f"(next {a} {b})" for a, b in zip(names, names[1:] + names[:1]))
    clips = (f"(deffacts start {clips_links} (token r1 {hops}))\n"
             "(defrule hop ?t <- (token ?a ?k&:(> ?k 0)) (next ?a ?b) => "
             "(retract ?t) (assert (token ?b (- ?k 1))))\n"
             "(defrule done ?t <- (token ?a 0) => (retract ?t) (assert (holder ?a)))\n")

    def run_rmr():
        program = load(rmr)
        config = FleetConfig(robots=tuple(names), seed=1, network=NetworkConfig(latency_ms=1),
                             work_budget=10**9, capacity=10**7)
        t = time.process_time()
        result = run_fleet(program, config)
        elapsed = time.process_time() - t
        return sum(r.firings for r in result.robots), elapsed
    return run_rmr, clips


def closure(nodes: int):
    edges = " ".join(f"!edge(r1, {i}, {i + 1})." for i in range(nodes - 1))
    rmr = (f"{edges}\n!edge(R, X, Y) :- !path(R, X, Y).\n"
           "!path(R, X, Y), !edge(R, Y, Z) :- !path(R, X, Z).\n")
    clips_edges = " ".join(f"(edge {i} {i + 1})" for i in range(nodes - 1))
    clips = (f"(deffacts start {clips_edges})\n"
             "(defrule base (edge ?x ?y) => (assert (path ?x ?y)))\n"
             "(defrule step (path ?x ?y) (edge ?y ?z) => (assert (path ?x ?z)))\n")

    return on_one_robot(rmr), clips


# ------------------------------------------------------------------ CLIPS

def run_clips(program: str) -> tuple[int, float] | None:
    exe = shutil.which("clips")
    if exe is None:
        return None
    script = (program + "(deffunction bench () (bind ?start (time)) (run)\n"
              "  (printout t \"SECONDS \" (- (time) ?start) crlf))\n"
              "(reset)\n(watch statistics)\n(bench)\n(exit)\n")
    with tempfile.NamedTemporaryFile("w", suffix=".clp", delete=False) as f:
        f.write(script)
        path = f.name
    try:
        out = subprocess.run([exe, "-f2", path], capture_output=True, text=True, timeout=600).stdout
    finally:
        Path(path).unlink(missing_ok=True)
    fired = re.search(r"(\d+) rules? fired", out)
    seconds = re.search(r"SECONDS ([0-9.eE+-]+)", out)
    return (int(fired.group(1)), float(seconds.group(1))) if fired and seconds else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small sizes")
    args = parser.parse_args()
    if args.quick:
        workloads = [("countdown 2000", countdown(2000)), ("ring 8 x 400 hops", ring(8, 400)),
                     ("closure 25 nodes", closure(25))]
    else:
        workloads = [("countdown 50000", countdown(50_000)), ("ring 8 x 5000 hops", ring(8, 5000)),
                     ("closure 60 nodes", closure(60))]
    have_clips = shutil.which("clips") is not None
    print(f"{'workload':<22}{'firings':>9}{'RMR firings/s':>16}"
          + (f"{'CLIPS firings/s':>18}{'RMR/CLIPS':>11}" if have_clips else ""))
    for name, (run_rmr, clips_program) in workloads:
        firings, seconds = run_rmr()
        rate = firings / seconds if seconds > 0 else float("inf")
        line = f"{name:<22}{firings:>9}{rate:>16,.0f}"
        if have_clips:
            measured = run_clips(clips_program)
            if measured is None:
                line += f"{'(failed)':>18}"
            else:
                cf, cs = measured
                crate = cf / cs if cs > 0 else float("inf")
                line += f"{crate:>18,.0f}{rate / crate:>11.3f}"
                if cf != firings:
                    line += f"  (CLIPS fired {cf})"
        print(line, flush=True)
    if not have_clips:
        print("CLIPS not installed (Debian: apt-get install clips); no ratio measured")


if __name__ == "__main__":
    main()
