"""VM throughput: rule firings per second and microseconds per firing on
one-robot and fleet workloads, for every engine (rmr.vm.engine: the C VM
and the Python reference VM), and the same programs in CLIPS 6.3 when the
`clips` command is installed (Debian package `clips`), with the ratio.

    python bench/bench_vm.py                 # full sizes, every available engine
    python bench/bench_vm.py --quick         # small sizes (CI smoke run)
    python bench/bench_vm.py --engine py     # one engine (py, c, or py,c)

Workloads:
  countdown N     one robot, `count(R, N), N > 0, M = N - 1 -o count(R, M).`;
                  at 10^4, 10^5 and 10^6 firings: the per-firing cost is flat
  countdown+idle  the same with 100,000 more facts in the store, of a
                  predicate another rule reads (its guard never holds)
  jobs K          pending jobs: K facts `job(r1, I)` from the host, then
                  `job(R, I) -o done(R, I).` until none is left (each firing
                  picks one of the K' jobs still pending at random); the
                  per-firing cost is flat in K
  ring            a token passed around a ring of robots, one hop per firing,
                  through the logical fleet (reliable network, 1 ms latency)
  closure         transitive closure of a chain of persistent edge facts
                  (`:-` rules, once per match), on one robot

`us/firing` is microseconds per firing; `x countdown` divides it by the
same engine's countdown cost per firing (the first countdown row). A run
shorter than a second is repeated (up to 5 runs, until they add up to a
second) and the fastest counts.

RMR time is process CPU time of start, host inserts and the run to
quiescence (compilation and loading excluded; for countdown+idle the idle
facts are inserted before the clock starts); CLIPS time is measured inside
CLIPS with `(time)` around `(run)` (the jobs are asserted by a first rule,
so inside it), so its start-up, parsing and `(reset)` are excluded.
CLIPS runs with `(set-fact-duplication TRUE)`, so that two equal facts are
two facts, as in RMR, and both do the same work.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rmr.codegen.encode import encode  # noqa: E402
from rmr.codegen.lower import lower  # noqa: E402
from rmr.fleet.fleet import FleetConfig, run_fleet  # noqa: E402
from rmr.fleet.network import NetworkConfig  # noqa: E402
from rmr.typecheck import check_source  # noqa: E402
from rmr.vm import engine  # noqa: E402


def load(text: str, eng: str):
    checked = check_source(text, "bench.rmr")
    errors = [d for d in checked.diagnostics if d.is_error]
    if errors:
        raise SystemExit(f"bench program does not compile: {errors[0].message}")
    return engine.load_program(eng, encode(lower(checked)))


@dataclass
class Workload:
    name: str
    run: Callable[[str], tuple[int, float]]     # engine -> (firings, CPU seconds)
    clips: str
    expected: int | None = None                  # RMR's firings, when known
    clips_extra: int = 0                         # CLIPS fires its `fill` rule once more
    clips_setup: str = ""                        # CLIPS commands after (reset), untimed


# ------------------------------------------------------------------ workloads

def on_one_robot(rmr: str, host: Callable | None = None, setup: Callable | None = None):
    """A runner for a one-robot workload: firings and CPU seconds of start,
    the host's inserts (`host(vm)`) and the run to quiescence; `setup(vm)`
    runs after start, untimed."""
    def run(eng: str):
        program = load(rmr, eng)
        vm = engine.new_vm(eng, program, "r1", 0, work_budget=10**12, capacity=10**7)
        if setup is not None:
            vm.start(0)
            setup(vm)
            t = time.process_time()
        else:
            t = time.process_time()
            vm.start(0)
        if host is not None:
            host(vm)
        vm.compute_predicate()
        return vm.firings, time.process_time() - t
    return run


def countdown(n: int, idle: int = 0) -> Workload:
    rmr = f"count(r1, {n}).\ncount(R, N), N > 0, M = N - 1 -o count(R, M).\n"
    clips = (f"(deffacts start (count {n}))\n"
             "(defrule dec ?f <- (count ?n&:(> ?n 0)) => (retract ?f) (assert (count (- ?n 1))))\n")
    if not idle:
        return Workload(f"countdown {n:,}", on_one_robot(rmr), clips, n)
    # the idle facts are inserted before the clock starts, in both
    rmr = ("type idle(robot, int).\n" + rmr.replace(f"count(r1, {n}).", "")
           + "idle(R, I), I < 0 -o never(R).\n")
    clips = (clips.replace(f"(deffacts start (count {n}))", "")
             + "(defrule never ?f <- (idle ?i&:(< ?i 0)) => (retract ?f) (assert (never)))\n")
    setup_clips = f"(loop-for-count (?i 1 {idle}) (assert (idle ?i)))"

    def setup(vm):
        for i in range(1, idle + 1):
            vm.insert_fact("idle", ("r1", i))
        vm.compute_predicate()

    def host(vm):
        vm.insert_fact("count", ("r1", n))
    return Workload(f"countdown {n:,}+{idle:,} idle", on_one_robot(rmr, host, setup),
                    clips, n, 0, f"{setup_clips} (assert (count {n}))")


def jobs(k: int) -> Workload:
    rmr = "type job(robot, int).\njob(R, I) -o done(R, I).\n"
    clips = ("(defrule fill (declare (salience 10)) => "
             f"(loop-for-count (?i 1 {k}) (assert (job ?i))))\n"
             "(defrule work ?f <- (job ?i) => (retract ?f) (assert (done ?i)))\n")

    def host(vm):
        for i in range(1, k + 1):
            vm.insert_fact("job", ("r1", i))
    return Workload(f"jobs {k:,}", on_one_robot(rmr, host), clips, k, 1)


def ring(robots: int, hops: int) -> Workload:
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

    def run(eng: str):
        program = load(rmr, eng)
        config = FleetConfig(robots=tuple(names), seed=1, network=NetworkConfig(latency_ms=1),
                             work_budget=10**12, capacity=10**7)
        t = time.process_time()
        result = run_fleet(program, config)
        elapsed = time.process_time() - t
        return sum(r.firings for r in result.robots), elapsed
    return Workload(f"ring {robots} x {hops:,} hops", run, clips, hops + 1)


def closure(nodes: int) -> Workload:
    edges = " ".join(f"!edge(r1, {i}, {i + 1})." for i in range(nodes - 1))
    rmr = (f"{edges}\n!edge(R, X, Y) :- !path(R, X, Y).\n"
           "!path(R, X, Y), !edge(R, Y, Z) :- !path(R, X, Z).\n")
    clips_edges = " ".join(f"(edge {i} {i + 1})" for i in range(nodes - 1))
    clips = (f"(deffacts start {clips_edges})\n"
             "(defrule base (edge ?x ?y) => (assert (path ?x ?y)))\n"
             "(defrule step (path ?x ?y) (edge ?y ?z) => (assert (path ?x ?z)))\n")
    # RMR's second rule fires once per match, so on every (path, edge) pair
    return Workload(f"closure {nodes} nodes", on_one_robot(rmr), clips)


def workloads(quick: bool) -> list[Workload]:
    if quick:
        return [countdown(2_000), countdown(10_000), countdown(2_000, idle=5_000),
                jobs(500), jobs(2_000), ring(8, 400), closure(25)]
    return [countdown(50_000), countdown(10_000), countdown(100_000), countdown(1_000_000),
            countdown(100_000, idle=100_000), jobs(1_000), jobs(4_000), jobs(16_000),
            ring(8, 5_000), closure(60)]


# ------------------------------------------------------------------ CLIPS

def run_clips(program: str, setup: str = "") -> tuple[int, float] | None:
    exe = shutil.which("clips")
    if exe is None:
        return None
    script = ("(set-fact-duplication TRUE)\n" + program
              + f"(deffunction bench () (reset) {setup} (bind ?start (time)) (run)\n"
              "  (printout t \"SECONDS \" (- (time) ?start) crlf))\n"
              "(watch statistics)\n(bench)\n(exit)\n")
    with tempfile.NamedTemporaryFile("w", suffix=".clp", delete=False) as f:
        f.write(script)
        path = f.name
    try:
        out = subprocess.run([exe, "-f2", path], capture_output=True, text=True,
                             timeout=1200).stdout
    finally:
        Path(path).unlink(missing_ok=True)
    fired = re.search(r"(\d+) rules? fired", out)
    seconds = re.search(r"SECONDS ([0-9.eE+-]+)", out)
    return (int(fired.group(1)), float(seconds.group(1))) if fired and seconds else None


# ------------------------------------------------------------------ the table

@dataclass
class Row:
    workload: str
    engine: str
    firings: int
    seconds: float

    @property
    def us_per_firing(self) -> float:
        return 1e6 * self.seconds / max(self.firings, 1)


def _print(line: str) -> None:
    print(line, flush=True)


def measure(loads: list[Workload], engines: list[str], clips: bool, out=_print) -> list[Row]:
    """Run every workload on every engine (and CLIPS), printing one line each."""
    rows: list[Row] = []
    baseline: dict[str, float] = {}
    out(f"{'workload':<30}{'engine':>7}{'firings':>10}{'firings/s':>13}{'us/firing':>11}"
        f"{'x countdown':>12}" + (f"{'CLIPS f/s':>13}{'vs CLIPS':>10}" if clips else ""))
    for w in loads:
        measured = run_clips(w.clips, w.clips_setup) if clips else None
        for eng in engines:
            firings, seconds = w.run(eng)
            total, runs = seconds, 1
            while total < 1.0 and runs < 5:
                again, more = w.run(eng)
                assert again == firings, (w.name, eng, again, firings)
                seconds = min(seconds, more)
                total += more
                runs += 1
            if w.expected is not None and firings != w.expected:
                raise SystemExit(f"{w.name} on {eng}: {firings} firings, expected {w.expected}")
            row = Row(w.name, eng, firings, seconds)
            rows.append(row)
            if w.name.startswith("countdown") and eng not in baseline:
                baseline[eng] = row.us_per_firing
            rate = firings / seconds if seconds > 0 else float("inf")
            line = (f"{w.name:<30}{eng:>7}{firings:>10,}{rate:>13,.0f}{row.us_per_firing:>11.2f}"
                    f"{row.us_per_firing / baseline[eng]:>12.2f}")
            if clips:
                if measured is None:
                    line += f"{'(failed)':>13}"
                else:
                    cf, cs = measured
                    crate = cf / cs if cs > 0 else float("inf")
                    line += f"{crate:>13,.0f}{rate / crate:>10.3f}"
                    if cf != firings + w.clips_extra:
                        line += f"  (CLIPS fired {cf:,})"
            out(line)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small sizes")
    parser.add_argument("--engine", default=",".join(e for e in engine.ENGINES
                                                     if engine.available(e)),
                        help="comma-separated engines (default: every available one)")
    parser.add_argument("--no-clips", action="store_true", help="do not run CLIPS")
    args = parser.parse_args()
    engines = [e for e in args.engine.split(",") if e]
    for e in engines:
        if not engine.available(e):
            raise SystemExit(f"bench_vm: {engine.unavailable_reason(e)}")
    have_clips = shutil.which("clips") is not None and not args.no_clips
    measure(workloads(args.quick), engines, have_clips)
    if shutil.which("clips") is None:
        print("CLIPS not installed (Debian: apt-get install clips); no ratio measured")


if __name__ == "__main__":
    main()
