"""Large scenes and runaway fleets stay bounded (issue 11, H2 and H5).

Measured in one command, each against a baseline measured by the same run:

  random placement   CPU seconds to place N robots at random (collision-free
                     and connected, one robot per 0.25 m^2), per robot, for
                     a small N (the baseline) and large ones; near-linear
                     means the per-robot cost stays flat (ratio ~1)
  grid placement     the same for a grid placement
  planning grid      peak memory (tracemalloc) of the occupancy grid of a
                     10 m arena with two obstacles at grid 512 (baseline)
                     and 4096: one band of rows (fixed, ~16 MB) plus one
                     bool per cell (16 MB at 4096), never cells x obstacle
                     edges x 8 bytes (1.6 GB before)
  refusal            wall seconds until a 100,000-robot physical scenario
                     is refused (E309) and until the 12-robot message
                     explosion of issue 11 ends with E208/E209

    .venv/bin/python bench/bench_scale.py [--quick]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import tracemalloc
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rmr.sim.planning import occupancy_grid  # noqa: E402
from rmr.sim.scenario import Polygon, parse_scenario  # noqa: E402


def place(n: int, how: str) -> tuple[float, int]:
    side = math.sqrt(n * 0.25) + 1
    text = (f"seed = 1\n[arena]\nwidth = {side}\nheight = {side}\n[robots]\ncount = {n}\n"
            f'placement = "{how}"\n[sensing]\nrange = 0.5\n[radio]\nrange = 1.0\n')
    t0 = time.process_time()
    sc, diags = parse_scenario(text)
    return time.process_time() - t0, (sc.count if sc else -1)


class _placement_limit_off:
    """Lift the physical-scenario robot limit while placement is measured
    (placement is measured up to the logical fleet's 100,000)."""

    def __enter__(self):
        import rmr.sim.scenario as S
        self.saved, S.MAX_SCENE_ROBOTS = S.MAX_SCENE_ROBOTS, 100_000

    def __exit__(self, *exc):
        import rmr.sim.scenario as S
        S.MAX_SCENE_ROBOTS = self.saved


def grid_peak_mb(n: int) -> tuple[float, float]:
    obstacles = (Polygon.rect(4, 0, 5, 9), Polygon.rect(6, 1, 7, 10))
    tracemalloc.start()
    t0 = time.process_time()
    g = occupancy_grid(10.0, 10.0, obstacles, n, 0.07)
    dt = time.process_time() - t0
    peak = tracemalloc.get_traced_memory()[1] / 2 ** 20
    tracemalloc.stop()
    assert g.blocked.shape == (n, n)
    return peak, dt


def refusals() -> dict:
    from click.testing import CliRunner
    from rmr.cli.rmr import rmr
    out = {}
    scene = ROOT / "bench" / "_big_scene.toml"
    scene.write_text("[arena]\nwidth = 100\nheight = 100\n[robots]\ncount = 100000\n"
                     'placement = "grid"\n', encoding="utf-8")
    try:
        t0 = time.perf_counter()
        r = CliRunner().invoke(rmr, ["run", str(ROOT / "samples" / "countdown.rmr"),
                                     "--world", str(scene)])
        out["100k physical"] = (time.perf_counter() - t0, "E309" in r.output)
    finally:
        scene.unlink()
    t0 = time.perf_counter()
    r = CliRunner().invoke(rmr, ["run", str(ROOT / "tests" / "fleet" / "programs" /
                                            "path_explosion.rmr"), "--robots", "12",
                                 "--until", "5"])
    out["12-robot explosion"] = (time.perf_counter() - t0,
                                 "E208" in r.output or "E209" in r.output)
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller sizes (CI)")
    args = ap.parse_args(argv)
    sizes = [1000, 4000] if args.quick else [2000, 8000, 32000, 100000]
    for how in ("random", "grid"):
        base = None
        for n in sizes:
            with _placement_limit_off():
                dt, placed = place(n, how)
            per = dt / n * 1e6
            base = base or per
            print(f"{how} placement {n:>7} robots: {dt:7.2f} s CPU, {per:6.1f} us/robot, "
                  f"ratio to {sizes[0]}: {per / base:4.2f}" + ("" if placed == n else
                                                            f"  (placed {placed})"))
    grids = [256, 1024] if args.quick else [512, 4096]
    base_mb, _ = grid_peak_mb(grids[0])
    for n in grids:
        mb, dt = grid_peak_mb(n)
        print(f"planning grid {n:>5}: peak {mb:7.1f} MB, {dt:5.2f} s CPU; memory ratio to "
              f"{grids[0]}: {mb / base_mb:5.1f} (cells ratio {(n / grids[0]) ** 2:.0f})")
    for what, (dt, ok) in refusals().items():
        print(f"{what}: ended with its code in {dt:.2f} s wall" + ("" if ok else " (NO CODE)"))


if __name__ == "__main__":
    main()
