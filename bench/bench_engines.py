"""Where the time goes per engine (rmr.vm.engine: c, py) in the two fleet
hosts: the share of a run spent inside the VMs (every call a host makes on
a VM: start, inserts, retractions, completions, runs to quiescence,
outputs, timers) against the host's own work (events, network, physics).

    ring      a token passed around 8 robots on the logical fleet, one hop
              per firing (bench_vm.py's ring): VM calls vs the fleet's event
              queue and reliable network; for the C engine once in the
              fleet's C loop (rmr/fleet/native.py, the default for such a
              run: queue, network and VM calls all in C, so no share is
              metered) and once in the Python loop
    physical  samples/s_to_t_moveto.rmr on N PiBots on the physical host
              (bench_sim_throughput.py's `full` part): VM calls vs physics,
              sensing, planning and avoidance; with the physics-only
              real-time factor of the same arena for comparison

Times are process CPU seconds (ring) and wall seconds (physical, as
bench_sim_throughput.py measures; its warm-up of 10 robots is included in
the VM seconds). The VM share includes the binding's value
conversions (the C engine's Python layer, rmr/vm/cengine.py).

    .venv/bin/python bench/bench_engines.py [--robots 1000] [--seconds 2] [--hops 5000]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rmr.codegen.encode import encode  # noqa: E402
from rmr.codegen.lower import lower  # noqa: E402
from rmr.fleet.fleet import Fleet, FleetConfig  # noqa: E402
from rmr.fleet.network import NetworkConfig  # noqa: E402
from rmr.typecheck import check_source  # noqa: E402
from rmr.vm import engine  # noqa: E402

VM_CALLS = ("start", "compute_predicate", "insert_fact", "retract_fact", "complete_action",
            "take_outputs", "next_deadline", "fire_timers", "armed")


class Meter:
    """CPU seconds spent inside VM methods (the engine's VM class, patched)."""

    def __init__(self, kind: str, clock=time.process_time) -> None:
        from rmr.vm import cengine, machine
        self.cls = cengine.CVM if kind == "c" else machine.VM
        self.clock = clock
        self.spent = 0.0
        self._orig = {}

    def __enter__(self):
        for name in VM_CALLS:
            orig = self._orig[name] = getattr(self.cls, name)

            def timed(vm, *a, _orig=orig, **k):
                t = self.clock()
                try:
                    return _orig(vm, *a, **k)
                finally:
                    self.spent += self.clock() - t
            setattr(self.cls, name, timed)
        return self

    def __exit__(self, *exc):
        for name, orig in self._orig.items():
            setattr(self.cls, name, orig)


def ring(kind: str, hops: int, c_loop: bool = True):
    names = [f"r{i}" for i in range(1, 9)]
    links = " ".join(f"!next({a}, {b})." for a, b in zip(names, names[1:] + names[:1]))
    text = (f"{links}\ntoken(r1, {hops}).\n"
            "token(A, K), !next(A, B), K > 0, J = K - 1 -o token(B, J).\n"
            "token(A, 0) -o !holder(A).\n")
    program = engine.load_program(kind, encode(lower(check_source(text, "ring.rmr"))))
    config = FleetConfig(robots=tuple(names), seed=1, network=NetworkConfig(latency_ms=1),
                         work_budget=10**9, capacity=10**7)
    fleet = Fleet(program, config)
    fleet.native_loop = c_loop
    with Meter(kind) as m:
        t = time.process_time()
        result = fleet.run()
        total = time.process_time() - t
    return sum(r.firings for r in result.robots), total, None if c_loop and kind == "c" else m.spent


def physical(kind: str, robots: int, seconds: float):
    import bench_sim_throughput as sim
    import rmr.cli.run_cmd as run_cmd

    load = run_cmd.load_program
    run_cmd.load_program = lambda path, renderer, eng=None: load(path, renderer, kind)
    try:
        sim.warm_up()
        with Meter(kind, time.perf_counter) as m:     # the simulation's own clock
            t = time.perf_counter()
            sim_s, out = sim.measure(robots, seconds)
            total = time.perf_counter() - t
    finally:
        run_cmd.load_program = load
    return sim_s, out, total, m.spent


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=1000)
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated seconds (physical)")
    ap.add_argument("--hops", type=int, default=5000)
    ap.add_argument("--engine", default=",".join(e for e in engine.ENGINES if engine.available(e)))
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT / "bench"))
    kinds = args.engine.split(",")
    print(f"ring of 8 robots, {args.hops} hops (logical fleet)")
    print(f"{'engine':>7} {'loop':>7} {'firings/s':>11} {'total s':>8} {'VM s':>7} {'VM share':>9}")
    for kind in kinds:
        for c_loop in ((True, False) if kind == "c" else (False,)):
            firings, total, vm = ring(kind, args.hops, c_loop)
            share = (f"{'-':>7} {'-':>9}" if vm is None else f"{vm:>7.3f} {vm / total:>9.0%}")
            print(f"{kind:>7} {'C' if c_loop else 'Python':>7} {firings / total:>11,.0f} "
                  f"{total:>8.3f} {share}")
    print(f"\n{args.robots} PiBots, {args.seconds:g} simulated s of samples/s_to_t_moveto.rmr "
          "(physical host)")
    print(f"{'engine':>7} {'physics x rt':>13} {'full x rt':>10} {'full/physics':>13} "
          f"{'start-up s':>11} {'VM s':>7} {'VM share':>9}")
    for kind in kinds:
        sim_s, out, total, vm = physical(kind, args.robots, args.seconds)
        host = out["startup"] + out["full"]
        print(f"{kind:>7} {sim_s / out['physics']:>13.2f} {sim_s / out['full']:>10.2f} "
              f"{out['physics'] / out['full']:>13.2f} {out['startup']:>11.2f} {vm:>7.2f} "
              f"{vm / host:>9.0%}")


if __name__ == "__main__":
    main()
