"""bench/bench_vm.py still runs (its quick sizes, every available engine,
without CLIPS); the figures are in the bench's own output, not asserted."""

from __future__ import annotations

import sys
from pathlib import Path

from rmr.vm import engine

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))


def test_the_quick_vm_bench_runs_every_workload_on_every_engine():
    import bench_vm
    engines = [e for e in engine.ENGINES if engine.available(e)]
    lines: list[str] = []
    rows = bench_vm.measure(bench_vm.workloads(quick=True), engines, clips=False, out=lines.append)
    names = [w.name for w in bench_vm.workloads(quick=True)]
    assert [(r.workload, r.engine) for r in rows] == [(n, e) for n in names for e in engines]
    for name in names:                       # every engine fires the same number of times
        assert len({r.firings for r in rows if r.workload == name}) == 1
    assert all(r.firings > 0 and r.seconds >= 0 for r in rows)
    assert len(lines) == 1 + len(rows) and "us/firing" in lines[0]
