"""Distributed deadline scheduler benchmark (issue 6): EDF against FCFS.

The corridor of Fig. 3.1 as a shared resource: n robots (2-20) reach the
corridor at random times within 3 s, each triggers the event "corridor"
with its own deadline (mixed: uniform in [1.5 s, 1.5 s + 1.2 s x n]) and
holds the corridor for 1.2 s when granted (0.2 m corridor plus a robot
diameter at 0.3 m/s). The schedulers run as agents over the radio message
pool (2 % loss, 5 ms latency). Reported: the share of deadlines met,
averaged over seeds, for the distributed EDF list and for first-come-
first-served.

    .venv/bin/python bench/bench_scheduler.py [--seeds 20] [--csv out.csv] [--markdown]

`--markdown` prints only the table of docs/simulation.md (robots across,
EDF and FCFS deadlines met and the share of members served down).

`--curve DIR` instead measures the execution time of the corridor program
(samples/corridor.rmr, VMs on the physical host) against the number of
robots, as thesis Fig. 3.14 (1-5 robots, extended to 50): the corridor
scene is stretched along y so that n robots line up; the execution time is
the makespan (start-up, lining up, passing one at a time, parking in t).
Writes DIR/execution_time.csv and DIR/execution_time.png.

    .venv/bin/python bench/bench_scheduler.py --curve out/ [--max 50]
"""

from __future__ import annotations

import argparse
import csv
import math
import random
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rmr.sim.radio import MessagePool  # noqa: E402
from rmr.sim.scenario import Radio  # noqa: E402
from rmr.sim.scheduler import SchedulerRun  # noqa: E402

SERVICE = 1.2


def trial(n: int, seed: int, policy: str):
    rng = random.Random(seed * 1000 + n)
    arrivals = [rng.uniform(0.0, 3.0) for _ in range(n)]
    deadlines = [rng.uniform(1.5, 1.5 + SERVICE * n) for _ in range(n)]
    pool = MessagePool(Radio(range=5.0, loss=0.02, bandwidth=31250, latency=0.005), n, seed=seed)
    positions = [(0.05 * k, 0.0) for k in range(n)]
    sr = SchedulerRun(pool, positions, policy, service_estimate=SERVICE)
    for i in range(n):
        sr.at(arrivals[i], "trigger", i, "corridor", arrivals[i] + deadlines[i], SERVICE)
    sr.run(3.0 + SERVICE * n * 2 + 10.0, dt=0.01)
    met = sum(1 for a in sr.agents
              if not math.isnan(a.finished_at) and a.finished_at <= arrivals[a.robot] + deadlines[a.robot] + 1e-9)
    served = sum(1 for a in sr.agents if not math.isnan(a.finished_at))
    return met, served


def corridor_scene(n: int) -> str:
    """The corridor of samples/corridor.toml, stretched to line up n robots."""
    h = max(1.5, round(0.2 * n + 0.3, 2))
    c = h / 2
    return f"""name = "corridor-{n}"
seed = 3
[arena]
width = 1.5
height = {h}
grid = {max(30, round(h / 0.05))}
[[obstacle]]
rect = [0.65, 0.00, 0.85, {c - 0.10:.3f}]
[[obstacle]]
rect = [0.65, {c + 0.10:.3f}, 0.85, {h}]
[areas.s]
rect = [0.05, 0.05, 0.28, {h - 0.05:.3f}]
[areas.line]
rect = [0.32, 0.05, 0.50, {h - 0.05:.3f}]
[areas.corridor]
exclusive = true
rect = [0.65, {c - 0.10:.3f}, 0.85, {c + 0.10:.3f}]
[areas.t]
rect = [0.95, 0.05, 1.45, {h - 0.05:.3f}]
[robots]
count = {n}
placement = "grid"
area = "s"
spacing = 0.2
[sensing]
range = 0.5
position_noise = 0.005
heading_noise = 0.02
[radio]
range = {2 * h}
loss = 0.05
latency = 0.005
"""


def execution_time(n: int, seed: int = 3):
    """Makespan and deadlines of the corridor program with n robots."""
    from rmr.codegen.decode import decode
    from rmr.codegen.encode import encode
    from rmr.codegen.lower import lower
    from rmr.sim.host import PhysicalConfig, run_physical
    from rmr.sim.scenario import parse_scenario
    from rmr.typecheck import check_source
    from rmr.vm.machine import LoadedProgram

    root = Path(__file__).resolve().parents[1]
    rules = [ln for ln in (root / "samples" / "corridor.rmr").read_text().splitlines()
             if not ln.startswith("!deadline(")]
    rng = random.Random(seed)
    order = list(range(n))
    rng.shuffle(order)
    facts = [f"!deadline(r{i + 1}, {20 + 4 * k})." for k, i in enumerate(order)]
    checked = check_source("\n".join(facts + rules) + "\n", "corridor-n.rmr")
    assert checked.ok, [d.message for d in checked.diagnostics]
    program = LoadedProgram(decode(encode(lower(checked))))
    sc, diags = parse_scenario(corridor_scene(n), f"corridor-{n}.toml")
    assert not diags, diags
    names = tuple(f"r{i}" for i in range(1, n + 1))
    res = run_physical(program, PhysicalConfig(robots=names, seed=seed, scenario=sc,
                                               limit_s=60.0 + 20.0 * n))
    done = sum(1 for r in res.robots if f"location({r.id}, t)" in r.facts)
    return res.makespan, res.deadlines_met, done, res.contacts


def curve(out: Path, largest: int) -> None:
    out.mkdir(parents=True, exist_ok=True)
    sizes = [n for n in (1, 2, 3, 4, 5, 10, 20, 30, 40, 50) if n <= largest]
    rows = []
    print(f"{'robots':>6} {'time s':>8} {'deadlines met':>14} {'in t':>5} {'contacts':>9}")
    for n in sizes:
        t, met, done, contacts = execution_time(n)
        rows.append((n, round(t, 2), met, done, contacts))
        print(f"{n:>6} {t:>8.1f} {met:>10}/{n:<3} {done:>5} {contacts:>9}", flush=True)
    with open(out / "execution_time.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["robots", "execution_time_s", "deadlines_met", "robots_in_t", "contacts"])
        w.writerows(rows)
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no PNG (the CSV is written)")
        return
    fig, ax = plt.subplots(figsize=(5, 3.5), dpi=120)
    ax.plot([r[0] for r in rows], [r[1] for r in rows], "o-")
    ax.set_xlabel("robots")
    ax.set_ylabel("execution time (s)")
    ax.set_title("Corridor: execution time vs robots (cf. thesis Fig. 3.14)")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "execution_time.png")
    print(f"wrote {out / 'execution_time.csv'} and {out / 'execution_time.png'}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--csv", type=Path, default=None)
    ap.add_argument("--curve", type=Path, default=None,
                    help="write the execution-time-versus-robots curve (Fig. 3.14) here")
    ap.add_argument("--max", type=int, default=50, help="largest fleet of the curve")
    ap.add_argument("--markdown", action="store_true",
                    help="print only the Markdown table of docs/simulation.md")
    args = ap.parse_args(argv)
    if args.curve:
        curve(args.curve, args.max)
        return
    rows = []
    served_share = []
    if not args.markdown:
        print(f"{'robots':>6} {'EDF met %':>10} {'FCFS met %':>11} {'served':>7}")
    for n in (2, 4, 6, 8, 10, 12, 14, 16, 18, 20):
        res = {}
        served = 0
        for policy in ("edf", "fcfs"):
            met = 0
            for seed in range(1, args.seeds + 1):
                m, s = trial(n, seed, policy)
                met += m
                served += s
            res[policy] = 100.0 * met / (n * args.seeds)
        rows.append((n, res["edf"], res["fcfs"]))
        served_share.append(served / (2 * n * args.seeds))
        if not args.markdown:
            print(f"{n:>6} {res['edf']:>10.1f} {res['fcfs']:>11.1f} "
                  f"{served / (2 * n * args.seeds):>7.0%}", flush=True)
    if args.markdown:
        print("| robots | " + " | ".join(str(r[0]) for r in rows) + " |")
        print("| --- |" + " --- |" * len(rows))
        print("| EDF % | " + " | ".join(f"{r[1]:.1f}" for r in rows) + " |")
        print("| FCFS % | " + " | ".join(f"{r[2]:.1f}" for r in rows) + " |")
        print("| served % | " + " | ".join(f"{100 * s:.0f}" for s in served_share) + " |")
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["robots", "edf_met_percent", "fcfs_met_percent"])
            w.writerows(rows)


if __name__ == "__main__":
    main()
