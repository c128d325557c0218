"""Collision-avoidance benchmark (issue 6).

Scenes on the thesis' 1.5 m x 1.5 m test-bed: random starts and goals for
10 and 30 robots (collision-free, connected starts; goals at least
2R + 4 cm apart), and an antipodal swap (robots on a circle each drive to
the opposite point, through the crowded centre). Every robot plans with A*
and drives with field-of-view avoidance in the pymunk world for at most
60 s. Reported: robot-robot and robot-obstacle contacts (robot-robot must
be 0), goals reached within 60 s (target >= 90 %; a goal counts when its
robot first arrives), makespan (when all arrived), the last arrival, how
many robots stand at their goals at the end (a parked robot that gave way
returns) and how often parked robots gave way.

    .venv/bin/python bench/bench_avoidance.py [--seeds 5] [--replay DIR] [--markdown]

`--markdown` prints only the per-scene table of docs/simulation.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rmr.sim.motion import Navigator  # noqa: E402
from rmr.sim.loop import Simulation  # noqa: E402
from rmr.sim.planning import scenario_grid  # noqa: E402
from rmr.sim.scenario import Pose, load_scenario, shipped_scenario  # noqa: E402
from rmr.sim.world import World  # noqa: E402

LIMIT = 60.0


def random_goals(sc, grid, n, rng, gap=0.04):
    R = sc.body.radius
    goals = []
    for _ in range(20000):
        if len(goals) == n:
            return goals
        x, y = rng.uniform(R, sc.width - R), rng.uniform(R, sc.height - R)
        if sc.clearance(x, y) < R + 0.03 or not grid.free(grid.cell_of((x, y))):
            continue
        if all(math.hypot(x - gx, y - gy) >= 2 * R + gap for gx, gy in goals):
            goals.append((x, y))
    raise RuntimeError("could not place goals")


def random_scene(n, seed):
    base = load_scenario(shipped_scenario("testbed"))
    rng = np.random.default_rng(seed)
    # re-place n robots over the whole arena with the scenario's own sampler
    from rmr.sim.scenario import _random_placement
    import random
    poses = _random_placement(base, n, (0, 0, base.width, base.height), None, random.Random(seed))
    sc = dataclasses.replace(base, initial_poses=tuple(poses), seed=seed)
    grid = scenario_grid(sc)
    return sc, grid, random_goals(sc, grid, n, rng)


def antipodal_scene(n, seed, radius=0.6):
    base = load_scenario(shipped_scenario("testbed"))
    c = base.width / 2
    angles = [2 * math.pi * k / n for k in range(n)]
    poses = tuple(Pose(c + radius * math.cos(a), c + radius * math.sin(a), a + math.pi)
                  for a in angles)
    sc = dataclasses.replace(base, obstacles=(), initial_poses=poses, seed=seed)
    goals = [(c - radius * math.cos(a), c - radius * math.sin(a)) for a in angles]
    return sc, scenario_grid(sc), goals


def run_scene(sc, grid, goals, seed, recorder=None):
    world = World(sc, seed=seed)
    nav = Navigator(world, grid, seed=seed)
    for i, g in enumerate(goals):
        nav.goto(i, g)
    sim = Simulation(world, nav, recorder)
    t0 = time.perf_counter()
    # until every robot has arrived and every parked robot that gave way is back
    sim.run(LIMIT, stop_when=lambda s: not (s.navigator.active.any()
                                            or s.navigator.parked_busy()))
    wall = time.perf_counter() - t0
    reached = int(np.isfinite(nav.arrived_at).sum())
    makespan = float(np.nanmax(nav.arrived_at)) if reached == len(goals) else math.nan
    last = float(np.nanmax(nav.arrived_at)) if reached else math.nan
    home = int((np.hypot(*(world.pose[:, :2] - np.array(goals)).T) < 0.05).sum())
    return dict(robots=len(goals), reached=reached, contacts=world.contacts_robot,
                last=last, home=home, give_ways=nav.give_ways,
                obstacle_contacts=world.contacts_obstacle, makespan=makespan,
                sim_time=world.time, wall=wall, stops=nav.avoidance.stops, replans=nav.replans,
                unreachable=sum(1 for p in nav.plans if p is not None and not p.found))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--replay", type=Path, default=None, help="write one replay per scene here")
    ap.add_argument("--markdown", action="store_true",
                    help="print only the per-scene Markdown table of docs/simulation.md")
    args = ap.parse_args(argv)
    say = (lambda *a, **k: None) if args.markdown else print
    scenes = [("random-10", lambda s: random_scene(10, s)),
              ("random-30", lambda s: random_scene(30, s)),
              ("antipodal-12", lambda s: antipodal_scene(12, s))]
    say(f"{'scene':14} {'seed':>4} {'reached':>9} {'contacts':>8} {'obst.':>5} "
          f"{'makespan s':>10} {'last s':>6} {'at goal':>7} {'give-way':>8} {'stops':>6} "
          f"{'replans':>7} {'wall s':>6}")
    total = {"reached": 0, "robots": 0, "contacts": 0}
    per = {}
    failed = False
    for name, make in scenes:
        for seed in range(1, args.seeds + 1):
            sc, grid, goals = make(seed)
            recorder = None
            if args.replay is not None:
                from rmr.sim.replay import Recorder
                recorder = Recorder(sc, every=4)
            res = run_scene(sc, grid, goals, seed, recorder)
            if recorder is not None:
                from rmr.sim.replay import write_replay
                args.replay.mkdir(parents=True, exist_ok=True)
                write_replay(args.replay / f"{name}-{seed}.html", recorder.recording())
            for k in total:
                total[k] += res[k]
            p = per.setdefault(name, {"reached": 0, "robots": 0, "contacts": 0,
                                      "obstacle_contacts": 0, "makespans": [],
                                      "lasts": [], "home": 0, "give_ways": []})
            for k in ("reached", "robots", "contacts", "obstacle_contacts"):
                p[k] += res[k]
            if not math.isnan(res["makespan"]):
                p["makespans"].append(res["makespan"])
            if not math.isnan(res["last"]):
                p["lasts"].append(res["last"])
            p["home"] += res["home"]
            p["give_ways"].append(res["give_ways"])
            failed |= res["contacts"] > 0
            ms = f"{res['makespan']:.1f}" if not math.isnan(res["makespan"]) else "-"
            last = f"{res['last']:.1f}" if not math.isnan(res["last"]) else "-"
            say(f"{name:14} {seed:>4} {res['reached']:>4}/{res['robots']:<4} "
                  f"{res['contacts']:>8} {res['obstacle_contacts']:>5} {ms:>10} {last:>6} "
                  f"{res['home']:>7} {res['give_ways']:>8} "
                  f"{res['stops']:>6} {res['replans']:>7} {res['wall']:>6.1f}", flush=True)
    rate = total["reached"] / total["robots"]
    if args.markdown:
        markdown(per, total, args.seeds)
        return 1 if failed or rate < 0.9 else 0
    print()
    for name, p in per.items():
        ms = p["makespans"]
        span = (f"makespan {min(ms):.1f}-{max(ms):.1f} s (median {float(np.median(ms)):.1f}) "
                f"in the {len(ms)} runs where all arrived" if ms else "no run where all arrived")
        print(f"{name:14} {p['reached']}/{p['robots']} goals "
              f"({100 * p['reached'] / p['robots']:.1f} %), contacts {p['contacts']} robot-robot, "
              f"{p['obstacle_contacts']} robot-obstacle; {span}")
    print(f"\ntotal: {total['reached']}/{total['robots']} goals reached within {LIMIT:.0f} s "
          f"({100 * rate:.1f} %), robot-robot contacts {total['contacts']}")
    return 1 if failed or rate < 0.9 else 0


def markdown(per: dict, total: dict, seeds: int) -> None:
    print(f"| scene | goals reached in {LIMIT:.0f} s | makespan (all arrived) | "
          f"at goal at {LIMIT:.0f} s / end | parked robots gave way | contacts robot / obstacle |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name, p in per.items():
        ms, last = p["makespans"], p["lasts"]
        if ms:
            span = (f"{min(ms):.1f}-{max(ms):.1f} s, median {float(np.median(ms)):.1f} s "
                    f"({len(ms)}/{seeds} runs)")
        else:
            span = (f"- (no run had all {p['robots'] // seeds} in {LIMIT:.0f} s); last arrival "
                    f"{min(last):.0f}-{max(last):.0f} s" if last else "- (no arrival)")
        print(f"| {name} | {p['reached']}/{p['robots']} ({100 * p['reached'] / p['robots']:.1f} %) "
              f"| {span} | {p['home']}/{p['robots']} | {min(p['give_ways'])}-{max(p['give_ways'])} "
              f"times a run | {p['contacts']} / {p['obstacle_contacts']} |")
    print(f"| all | **{total['reached']}/{total['robots']} "
          f"({100 * total['reached'] / total['robots']:.1f} %)** | | | | {total['contacts']} / "
          f"{sum(p['obstacle_contacts'] for p in per.values())} |")


if __name__ == "__main__":
    sys.exit(main())
