"""The simulation benchmarks still run (tiny sizes; the figures are in docs/simulation.md)."""

from __future__ import annotations

import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "bench"
sys.path.insert(0, str(BENCH))


def test_throughput_bench_runs_the_vms_on_the_physical_host():
    import bench_sim_throughput as b
    sim_s, out = b.measure(10, 0.2, control_rate=60)
    assert sim_s > 0 and out["full"] > 0 and out["physics"] > 0
    assert out["contacts"] == 0 and out["moving"] + out["completions"] >= 10


def test_execution_time_curve_point():
    import bench_scheduler as b
    t, met, done, contacts = b.execution_time(2)
    assert done == 2 and contacts == 0 and met == 2 and 5 < t < 60
