"""Helpers: compile RMR text the way `rmr run` does (check, lower, encode,
decode + verify) and run it on a logical fleet."""

from __future__ import annotations

from pathlib import Path

from rmr.codegen.decode import decode
from rmr.codegen.encode import encode
from rmr.codegen.lower import lower
from rmr.fleet.fleet import FleetConfig, run_fleet
from rmr.fleet.network import NetworkConfig
from rmr.typecheck import check_source
from rmr.vm.machine import VM, LoadedProgram

SAMPLES = Path(__file__).resolve().parents[2] / "samples"


def checked(text: str, file: str = "test.rmr"):
    program = check_source(text, file)
    errors = [d for d in program.diagnostics if d.is_error]
    assert not errors, "\n".join(f"{d.code} {d.span}: {d.message}" for d in errors)
    return program


def compile_text(text: str, file: str = "test.rmr") -> LoadedProgram:
    return LoadedProgram(decode(encode(lower(checked(text, file)))))


def sample(name: str) -> str:
    return (SAMPLES / name).read_text(encoding="utf-8")


def run(text: str | LoadedProgram, robots=3, seed=0, trace=None, loss=0.0, latency=10,
        duplication=0.0, **config):
    program = compile_text(text) if isinstance(text, str) else text
    names = tuple(f"r{i}" for i in range(1, robots + 1)) if isinstance(robots, int) else robots
    return run_fleet(program, FleetConfig(
        robots=names, seed=seed,
        network=NetworkConfig(latency_ms=latency, loss=loss, duplication=duplication),
        **config), trace)


def single(text: str | LoadedProgram, robot="r1", seed=0, **kw) -> VM:
    """One VM, started (not yet run)."""
    program = compile_text(text) if isinstance(text, str) else text
    vm = VM(program, robot, seed, **kw)
    vm.start(0)
    return vm
