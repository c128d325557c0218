"""Distributed deadline scheduler benchmark (issue 6): EDF against FCFS.

The corridor of Fig. 3.1 as a shared resource: n robots (2-20) reach the
corridor at random times within 3 s, each triggers the event "corridor"
with its own deadline (mixed: uniform in [1.5 s, 1.5 s + 1.2 s x n]) and
holds the corridor for 1.2 s when granted (0.2 m corridor plus a robot
diameter at 0.3 m/s). The schedulers run as agents over the radio message
pool (2 % loss, 5 ms latency). Reported: the share of deadlines met,
averaged over seeds, for the distributed EDF list and for first-come-
first-served.

    .venv/bin/python bench/bench_scheduler.py [--seeds 20] [--csv out.csv]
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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--csv", type=Path, default=None)
    args = ap.parse_args(argv)
    rows = []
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
        print(f"{n:>6} {res['edf']:>10.1f} {res['fcfs']:>11.1f} {served / (2 * n * args.seeds):>7.0%}",
              flush=True)
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["robots", "edf_met_percent", "fcfs_met_percent"])
            w.writerows(rows)


if __name__ == "__main__":
    main()
