"""`rmrc verify` against Maude's `search` and SPIN, on the same models in one run.

    python bench/bench_verify.py            # token ring N = 3..8, s_to_t N = 2..6 (and 9, 10)
    python bench/bench_verify.py --quick    # N up to 4 (CI smoke run)
    python bench/bench_verify.py --markdown --table clones   # one table, nothing else

`--table tools|clones` measures and prints only that table; `--markdown`
leaves out the total wall time, so that the output is the table alone.

Models (generated here, one per N):
  token ring  `token(r1, 2N)` travels the ring `!next(ri, ri+1)`, one hop per
              firing; each hop is a message (a firing, then a delivery);
              `?holder(r1)`.
  s_to_t      the thesis' `s_to_t.rmr` on N robots: goal priority makes
              every robot go s -> middle -> t (rule 2 is never chosen while
              the goal is open, and it is open exactly while the robot is at s).

Each is checked by
  rmr full    `rmrc verify` with symmetry and partial-order reduction off:
              the state graph Maude explores, state for state;
  rmr         `rmrc verify` with both reductions (the default);
  maude       the same multiset rewrite theory (facts, messages as terms,
              one rule per RMR rule plus a delivery rule), `search =>!`
              (all states), Maude's own state count and cpu time;
  spin        a Promela model (a process per robot, a channel per link for
              the ring), `pan` with SPIN's default partial-order reduction;
              states stored and pan's elapsed time.

A second table compares the ways a state is copied (--clone).

RMR time is the CPU time of `verify` in process (exploration and every
verdict; compilation excluded), the measure Maude reports; "rmr full wall
s" is the same check's wall time (on a loaded machine, CPU time plus
waiting). Maude time is the `in N ms cpu` of its `search`; SPIN time is pan's elapsed time (compilation
of pan.c excluded). states/s = states / that time; "rmr/maude" is the ratio
of the two states/s (the goal: at least 0.5 where Maude's time is
measurable, i.e. not 0 ms). rmr and Maude check each small model 50
times in a batch (Maude: 50 searches in one session) and a throughput
model once, 3 batches; each tool's time is its mean per check. Maude's
`ms cpu` counts in steps of 4 ms on this machine (a small search reads 0
or 4 ms, so the fastest of a few reads 0), and only the mean of many
searches measures it; rmr's time is the same statistic.
SPIN shows the fastest of 3 runs of pan. The load average is printed
under the table.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rmr.verify import ModelConfig, Options, load_source, verify  # noqa: E402

# rmr and Maude check a small model SMALL_RUNS times in a batch (Maude: every
# search in one session) and a throughput model once, REPEAT batches; a tool's
# time is its mean per check. Maude's `ms cpu` counts in steps of 4 ms here
# (one small search reads 0 or 4 ms: the fastest of a few runs reads 0), so
# only the mean of many searches measures a small one, and rmr gets the same
# statistic. SPIN: the fastest of REPEAT runs of pan.
REPEAT = 3
SMALL_RUNS = 50

# ------------------------------------------------------------------ RMR


def token_ring_rmr(n: int) -> str:
    nexts = " ".join(f"!next(r{i}, r{i % n + 1})." for i in range(1, n + 1))
    return (f"{nexts}\ntoken(r1, {2 * n}).\n"
            "token(A, K), !next(A, B), K > 0, J = K - 1 -o token(B, J).\n"
            "token(A, 0) -o !holder(A).\n?holder(r1).\n")


S_TO_T = (Path(__file__).resolve().parents[1] / "samples" / "s_to_t.rmr").read_text()


def run_rmr(source: str, n: int, workdir: Path, reductions: bool, runs: int) -> dict:
    """The check `runs` times, REPEAT times over: the mean per check."""
    path = workdir / f"model{n}.rmr"
    path.write_text(source)
    program, diags = load_source(str(path))
    assert program is not None, [d.message for d in diags]
    config = ModelConfig(robots=tuple(f"r{i}" for i in range(1, n + 1)))
    options = Options(symmetry=reductions, por=reductions)
    t0, w0 = time.process_time(), time.perf_counter()
    for _ in range(REPEAT * runs):
        report = verify(program, config, options)
        assert report.complete and not report.failed
    k = REPEAT * runs
    return {"states": len(report.graph.keys), "seconds": (time.process_time() - t0) / k,
            "wall": (time.perf_counter() - w0) / k}


# ------------------------------------------------------------------ Maude

def token_ring_maude(n: int) -> str:
    robots = " ".join(f"r{i}" for i in range(1, n + 1))
    nexts = " ".join(f"next(r{i}, r{i % n + 1})" for i in range(1, n + 1))
    return f"""
mod RING is
  protecting NAT .
  sorts Robot Conf .
  subsort Robot < Conf .
  ops {robots} : -> Robot [ctor] .
  op none : -> Conf [ctor] .
  op __ : Conf Conf -> Conf [ctor assoc comm id: none] .
  op token : Robot Nat -> Conf [ctor] .
  op msg : Robot Robot Nat -> Conf [ctor] .
  op next : Robot Robot -> Conf [ctor] .
  op holder : Robot -> Conf [ctor] .
  op goal : Robot -> Conf [ctor] .
  vars A B : Robot . var K : Nat .
  rl [hop] : token(A, s K) next(A, B) => next(A, B) msg(A, B, K) .
  rl [deliver] : msg(A, B, K) => token(B, K) .
  rl [hold] : token(A, 0) => holder(A) .
endm
search in RING : {nexts} token(r1, {2 * n}) =>! C:Conf .
quit
"""


def s_to_t_maude(n: int) -> str:
    robots = " ".join(f"r{i}" for i in range(1, n + 1))
    init = " ".join(f"loc(r{i}, s) open(r{i})" for i in range(1, n + 1))
    return f"""
mod STOT is
  sorts Robot Area Conf .
  ops {robots} : -> Robot [ctor] .
  ops s middle t : -> Area [ctor] .
  op none : -> Conf [ctor] .
  op __ : Conf Conf -> Conf [ctor assoc comm id: none] .
  op loc : Robot Area -> Conf [ctor] .
  op open : Robot -> Conf [ctor] .
  var R : Robot .
  *** rule 1 derives the open goal: high priority, the only one chosen at s
  rl [r1] : loc(R, s) open(R) => loc(R, middle) .
  rl [r3] : loc(R, middle) => loc(R, t) .
endm
search in STOT : {init} =>! C:Conf .
quit
"""


def run_maude(text: str, workdir: Path, runs: int) -> dict | None:
    """Maude's `search` `runs` times in one session, REPEAT sessions: its
    state count and the mean `ms cpu` per search."""
    if not shutil.which("maude"):
        return None
    body, command = text.rsplit("search", 1)
    command = "search" + command.replace("quit\n", "")
    path = workdir / "model.maude"
    path.write_text(body + command * runs + "quit\n")
    ms = 0
    for _ in range(REPEAT):
        out = subprocess.run(["maude", "-no-banner", "-no-advise", str(path)],
                             capture_output=True, text=True, timeout=600).stdout
        found = re.findall(r"No more solutions\.\s+states: (\d+)\s+rewrites: \d+ in "
                           r"(\d+)ms cpu", out)
        if len(found) != runs:
            raise RuntimeError(f"unexpected maude output:\n{out[-2000:]}")
        ms += sum(int(t) for _, t in found)
    return {"states": int(found[0][0]), "seconds": ms / (REPEAT * runs) / 1000}


# ------------------------------------------------------------------ SPIN

def token_ring_promela(n: int) -> str:
    return f"""
#define N {n}
chan link[N] = [1] of {{ byte }};
bool holder[N];
proctype robot(byte i) {{
  byte k;
  if
  :: i == 0 -> k = {2 * n}; goto fire
  :: else -> skip
  fi;
recv:
  link[i]?k;
fire:
  if
  :: k > 0 -> link[(i + 1) % N]!(k - 1); goto recv
  :: else -> holder[i] = true
  fi
}}
init {{ atomic {{ byte j = 0; do :: j < N -> run robot(j); j++ :: else -> break od }} }}
"""


def s_to_t_promela(n: int) -> str:
    return f"""
#define N {n}
byte loc[N];   /* 0 s, 1 middle, 2 t */
active [N] proctype robot() {{
  atomic {{ loc[_pid] == 0 -> loc[_pid] = 1 }};
  atomic {{ loc[_pid] == 1 -> loc[_pid] = 2 }}
}}
"""


def run_spin(text: str, workdir: Path) -> dict | None:
    if not (shutil.which("spin") and shutil.which("gcc")):
        return None
    d = Path(tempfile.mkdtemp(dir=workdir))
    (d / "model.pml").write_text(text)
    subprocess.run(["spin", "-a", "model.pml"], cwd=d, check=True, capture_output=True)
    subprocess.run(["gcc", "-O2", "-DSAFETY", "-o", "pan", "pan.c"], cwd=d, check=True,
                   capture_output=True)
    best = None
    for _ in range(REPEAT):
        out = subprocess.run(["./pan", "-m100000"], cwd=d, capture_output=True, text=True,
                             timeout=600).stdout
        states = re.search(r"(\d+) states, stored", out)
        elapsed = re.search(r"elapsed time ([\d.e+-]+) seconds", out)
        if not states:
            raise RuntimeError(f"unexpected pan output:\n{out}")
        seconds = float(elapsed.group(1)) if elapsed else 0.0
        if best is None or seconds < best["seconds"]:
            best = {"states": int(states.group(1)), "seconds": seconds}
    return best


# ------------------------------------------------------------------ the table

def rate(r: dict | None) -> str:
    if r is None:
        return "-"
    return f"{r['states'] / r['seconds']:,.0f}" if r["seconds"] > 0 else ">1e6"


def ratio(ours: dict | None, theirs: dict | None) -> str:
    if ours is None or theirs is None or not theirs["seconds"] or not ours["seconds"]:
        return "-"
    return f"{(ours['states'] / ours['seconds']) / (theirs['states'] / theirs['seconds']):.2f}"


def cell(r: dict | None) -> str:
    return "-" if r is None else f"{r['states']}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="N up to 4")
    ap.add_argument("--table", choices=("tools", "clones"), default=None,
                    help="only this table: rmr/Maude/SPIN, or the ways a state is copied")
    ap.add_argument("--markdown", action="store_true",
                    help="the tables alone, without the total wall time")
    args = ap.parse_args()
    top = 4 if args.quick else None
    models = [("token ring", range(3, (top or 8) + 1), token_ring_rmr, token_ring_maude,
               token_ring_promela),
              ("s_to_t", range(2, (top or 6) + 1), lambda n: S_TO_T, s_to_t_maude,
               s_to_t_promela)]
    if not args.quick:          # one larger graph, so that every tool's rate is measurable
        models.append(("s_to_t (throughput)", (9, 10), lambda n: S_TO_T, s_to_t_maude,
                       s_to_t_promela))
    if args.table != "clones":
        print("| model | N | rmr full states | rmr states | maude states | spin states | "
              "rmr full s | rmr full wall s | rmr s | maude s | spin s | rmr full states/s | "
              "maude states/s | rmr/maude |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    else:
        models = []
    t_all = time.perf_counter()
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name, sizes, rmr_src, maude_src, pml_src in models:
            for n in sizes:
                runs = 1 if "throughput" in name else SMALL_RUNS
                full = run_rmr(rmr_src(n), n, work, reductions=False, runs=runs)
                reduced = run_rmr(rmr_src(n), n, work, reductions=True, runs=runs)
                maude = run_maude(maude_src(n), work, runs)
                spin = run_spin(pml_src(n), work)

                def secs(r):
                    return "-" if r is None else f"{r['seconds']:.3f}"
                print(f"| {name} | {n} | {cell(full)} | {cell(reduced)} | {cell(maude)} | "
                      f"{cell(spin)} | {secs(full)} | {full['wall']:.3f} | {secs(reduced)} | "
                      f"{secs(maude)} | "
                      f"{secs(spin)} | {rate(full)} | {rate(maude)} | {ratio(full, maude)} |",
                      flush=True)
        if models:
            print(f"\nLoad average (1 min) {load0:.2f} at the start, "
                  f"{os.getloadavg()[0]:.2f} at the end ({os.cpu_count()} cores).")
        if args.table != "tools":
            if args.table is None:
                print()
            clone_table(work, args.quick)
    if not args.markdown:
        print(f"\ntotal wall time {time.perf_counter() - t_all:.1f} s")


def clone_table(work: Path, quick: bool) -> None:
    """How a changed VM is copied: by a snapshot of its mutable state (the
    default), pickled without the program, deep-copied with the program in
    the memo, or the state rebuilt by replaying its path (pickle copies). No
    reductions, so every state is expanded."""
    root = Path(__file__).resolve().parents[1] / "samples"
    cases = [("s_to_t", root / "s_to_t.rmr", 4 if quick else 6),
             ("s_to_t_moveto", root / "s_to_t_moveto.rmr", 3 if quick else 4),
             ("countdown", root / "countdown.rmr", 2)]
    print("| model | N | states | snapshot states/s | pickle states/s | deepcopy states/s | "
          "replay states/s |")
    print("|---|---|---|---|---|---|---|")
    for name, path, n in cases:
        program, _ = load_source(str(path))
        config = ModelConfig(robots=tuple(f"r{i}" for i in range(1, n + 1)))
        rates, states = [], 0
        for clone in ("snapshot", "pickle", "deepcopy", "replay"):
            best = None
            for _ in range(REPEAT):
                t0 = time.process_time()
                report = verify(program, config, Options(symmetry=False, por=False, clone=clone))
                seconds = max(time.process_time() - t0, 1e-6)
                best = seconds if best is None else min(best, seconds)
            states = len(report.graph.keys)
            rates.append(f"{states / best:,.0f}")
        print(f"| {name} | {n} | {states} | {' | '.join(rates)} |", flush=True)


if __name__ == "__main__":
    main()
