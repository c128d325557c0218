"""Simulation throughput benchmark (issue 6).

For 10, 100, 1,000 and 10,000 PiBots (arena grown to keep one robot per
0.25 m^2) this measures, in the same run:

  physics   pymunk only: wheel commands held, 60 Hz steps (the baseline)
  +sensing  physics and every robot's sensing sweep at its control rate
  native    physics, sensing and every robot's controller without a VM:
            path following with field-of-view avoidance, each robot
            driving to random goals one after another
  full      the sample program samples/s_to_t_moveto.rmr (Fig. 3.4) on the
            physical host (rmr/sim/host.py): one RMR VM per robot, started
            at t = 0, its `moveto` actions run by the native moveto (slot,
            A*/straight path, avoidance), completions back into the VM;
            areas s (the arena), middle (the centre half), t (the upper
            right quarter)

Reported: robot-steps per second (robots x physics steps / wall second),
the real-time factor (simulated seconds / wall second) and its ratio to the
physics-only factor of the same arena (`x physics`); for `full` also the
start-up (VM creation, first activation, first plans), which is not in the
rate. PiBot's control rate is 60 Hz, so sensing and control run on every
physics step.

    .venv/bin/python bench/bench_sim_throughput.py [--seconds 2] [--sizes 10,100,1000,10000] [--markdown]

`--markdown` prints only the table of docs/simulation.md: the real-time
factor of each part and the robot-steps per second of `full`.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rmr.sim.motion import Navigator  # noqa: E402
from rmr.sim.loop import Simulation  # noqa: E402
from rmr.sim.scenario import PIBOT, Pose, parse_scenario  # noqa: E402
from rmr.sim.world import World  # noqa: E402

AREA_PER_ROBOT = 0.25


def fleet(n: int, seed: int = 1, control_rate: float | None = None):
    side = math.sqrt(n * AREA_PER_ROBOT)
    q = side / 4
    sc, diags = parse_scenario(f"seed = {seed}\n[arena]\nwidth = {side}\nheight = {side}\n"
                               f"[areas.s]\nrect = [0, 0, {side}, {side}]\n"
                               f"[areas.middle]\nrect = [{q}, {q}, {3 * q}, {3 * q}]\n"
                               f"[areas.t]\nrect = [{2 * q}, {2 * q}, {side}, {side}]\n"
                               "[robots]\npositions = [[0.5, 0.5]]\n"
                               + (f"control_rate = {control_rate}\n" if control_rate else ""))
    assert not diags
    g = math.ceil(math.sqrt(n))
    sp = side / g
    rng = np.random.default_rng(seed)
    poses = tuple(Pose((k % g + 0.5) * sp + rng.uniform(-0.05, 0.05),
                       (k // g + 0.5) * sp + rng.uniform(-0.05, 0.05),
                       rng.uniform(-math.pi, math.pi)) for k in range(n))
    return dataclasses.replace(sc, initial_poses=poses), rng


def warm_up() -> None:
    """Load (or compile, on the first run) the numba kernels of the control
    step outside the measurements: a few control steps of a small fleet."""
    sc, rng = fleet(10)
    w = World(sc)
    nav = Navigator(w, None)
    for i in range(10):
        nav.goto(i, (1.0, 1.0))
    sim = Simulation(w, nav)
    for _ in range(3):
        sim.step()
    from rmr.cli.run_cmd import load_program
    from rmr.diagnostics.render import Renderer
    from rmr.sim.host import PhysicalConfig, PhysicalFleet
    program = load_program(str(ROOT / "samples" / "s_to_t_moveto.rmr"), Renderer(color=False))
    host = PhysicalFleet(program, PhysicalConfig(robots=tuple(f"r{i}" for i in range(1, 11)),
                                                 seed=1, scenario=sc))
    host.start()
    host.advance(100)


def measure(n: int, seconds: float, control_rate: float | None = None):
    warm_up()
    steps = max(1, round(seconds * 60))
    out = {}
    sc, rng = fleet(n, control_rate=control_rate)
    # physics only
    w = World(sc)
    w.command(np.full(n, 0.1), rng.uniform(-1, 1, n))
    t0 = time.perf_counter()
    for _ in range(steps):
        w.step()
    out["physics"] = time.perf_counter() - t0
    # physics + sensing at the control rate
    w = World(sc)
    w.command(np.full(n, 0.1), rng.uniform(-1, 1, n))
    every = round(60 / sc.body.control_rate)
    t0 = time.perf_counter()
    for k in range(steps):
        if k % every == 0:
            w.sense()
        w.step()
    out["+sensing"] = time.perf_counter() - t0
    # full: sensing + controllers, robots driving to random goals
    w = World(sc)
    nav = Navigator(w, None)
    side = sc.width

    def new_goal(i):
        nav.goto(i, tuple(np.clip(w.pose[i, :2] + rng.uniform(-1.0, 1.0, 2), 0.2, side - 0.2)))

    for i in range(n):
        new_goal(i)
    sim = Simulation(w, nav)
    seen = 0
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step()
        for _, i, what in nav.events[seen:]:
            new_goal(i)
        seen = len(nav.events)
    out["native"] = time.perf_counter() - t0
    out["native_contacts"] = w.contacts_robot
    out["native_arrivals"] = sum(1 for e in nav.events if e[2] == "arrived")
    # full: the sample program, one VM per robot, on the physical host
    from rmr.cli.run_cmd import load_program
    from rmr.diagnostics.render import Renderer
    from rmr.sim.host import PhysicalConfig, PhysicalFleet
    program = load_program(str(ROOT / "samples" / "s_to_t_moveto.rmr"), Renderer(color=False))
    names = tuple(f"r{i}" for i in range(1, n + 1))
    t0 = time.perf_counter()
    host = PhysicalFleet(program, PhysicalConfig(robots=names, seed=1, scenario=sc))
    host.start()
    host.advance(0)                               # t = 0: VMs start, first movetos planned
    out["startup"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    host.advance(round(steps * 1000 / 60))
    out["full"] = time.perf_counter() - t0
    res = host._physical_result(host.queue.now, False)
    out["contacts"] = res.contacts
    out["completions"] = sum(len(r.actions) for r in res.robots) - n
    out["moving"] = int(host.navigator.active.sum())
    return steps / 60, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated seconds per measurement")
    ap.add_argument("--sizes", default="10,100,1000,10000")
    ap.add_argument("--control-rates", default="60,10",
                    help="control rates (Hz) to measure; 60 is PiBot's, 10 ARGoS' default tick")
    ap.add_argument("--markdown", action="store_true",
                    help="print only the Markdown table of docs/simulation.md")
    args = ap.parse_args(argv)
    if args.markdown:
        return markdown(args)
    print(f"PiBot: radius {PIBOT.radius} m, profile control rate {PIBOT.control_rate:.0f} Hz, "
          f"physics 60 Hz; {AREA_PER_ROBOT} m^2 per robot\n")
    print(f"{'robots':>7} {'control':>8} {'part':>9} {'robot-steps/s':>14} {'x real time':>12} "
          f"{'x physics':>10}")
    for n in [int(s) for s in args.sizes.split(",")]:
        for rate in [float(r) for r in args.control_rates.split(",")]:
            sim_s, out = measure(n, args.seconds if n <= 1000 else max(1.0, args.seconds / 2),
                                 control_rate=rate)
            for part in ("physics", "+sensing", "native", "full"):
                wall = out[part]
                print(f"{n:>7} {rate:>6g}Hz {part:>9} {n * sim_s * 60 / wall:>14,.0f} "
                      f"{sim_s / wall:>12.2f} {out['physics'] / wall:>10.2f}")
            print(f"{'':>7} {'':>8} {'':>9} (native: {out['native_arrivals']} arrivals, "
                  f"{out['native_contacts']} contacts; full: start-up {out['startup']:.2f} s, "
                  f"{out['completions']} moveto completions, {out['moving']} robots moving, "
                  f"{out['contacts']} robot-robot contacts)", flush=True)


def _factor(x: float) -> str:
    return f"{x:,.0f}" if x >= 100 else f"{x:.3g}"


def markdown(args) -> None:
    print("| robots | control | physics | +sensing | native | **full** | full robot-steps/s |")
    print("| ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for rate in [float(r) for r in args.control_rates.split(",")]:
        for n in [int(s) for s in args.sizes.split(",")]:
            sim_s, out = measure(n, args.seconds if n <= 1000 else max(1.0, args.seconds / 2),
                                 control_rate=rate)
            parts = [_factor(sim_s / out[part]) for part in ("physics", "+sensing", "native")]
            print(f"| {n:,} | {rate:g} Hz | {' | '.join(parts)} | **{_factor(sim_s / out['full'])}** "
                  f"| {n * sim_s * 60 / out['full']:,.0f} |", flush=True)


if __name__ == "__main__":
    main()
