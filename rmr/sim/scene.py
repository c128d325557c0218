"""One physical run of a scene: the configuration every command builds.

`rmr run --world`, `rmr experiment natives|formation` and the benchmarks
all run a program on a scenario through `physical_config` and the one
physical host (rmr/sim/host.py), so the result for a scene (program,
scenario, seed, limit) does not depend on which command ran it.
"""

from __future__ import annotations

from rmr.fleet.fleet import FleetLimits
from rmr.fleet.network import NetworkConfig
from rmr.sim.host import PhysicalConfig, PhysicalFleet, PhysicalRunResult
from rmr.sim.scenario import Scenario


def physical_config(sc: Scenario, seed: int, until_ms: int | None = None, *,
                    capacity: int | None = None, work_budget: int | None = None,
                    limits: FleetLimits | None = None, pose_trace: bool = False) -> PhysicalConfig:
    """The host's configuration for scenario `sc` (robots r1..rN)."""
    from rmr.vm.machine import DEFAULT_CAPACITY, DEFAULT_WORK_BUDGET
    names = tuple(f"r{i}" for i in range(1, sc.count + 1))
    lat_ms = round(sc.radio.latency * 1000)
    return PhysicalConfig(robots=names, seed=seed, until_ms=until_ms,
                          network=NetworkConfig(latency_ms=lat_ms, rto_ms=max(50, 4 * lat_ms)),
                          capacity=capacity or DEFAULT_CAPACITY,
                          work_budget=work_budget or DEFAULT_WORK_BUDGET, scenario=sc,
                          limits=limits or FleetLimits(),
                          pose_trace_s=0.1 if pose_trace else 0.0)


def run_scene(program, sc: Scenario, seed: int, until_ms: int | None = None, *,
              observer=None, trace=None) -> PhysicalRunResult:
    """Run `program` (a loaded program) on `sc`; `observer` gets the host's
    per-physics-step `frame(host)` and per-delivery `message(...)` calls."""
    return PhysicalFleet(program, physical_config(sc, seed, until_ms), trace, observer).run()
