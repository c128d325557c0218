"""`make demo`: check the shipped samples, then run a thesis program.

Stages that are not built yet are skipped with a note, so the demo always
shows what the toolchain can do today."""

from __future__ import annotations

import sys
from importlib import resources

from rmr.diagnostics.render import Renderer, summary
from rmr.typecheck import check_file


def samples() -> list[str]:
    base = resources.files("rmr.samples")
    return sorted(str(base / name) for name in (p.name for p in base.iterdir())
                  if name.endswith(".rmr"))


def check_samples() -> bool:
    print("== rmrc check samples/*.rmr")
    renderer = Renderer()
    ok = True
    for path in samples():
        program = check_file(path)
        for d in program.diagnostics:
            print(renderer.render(d))
        rules = len([r for r in program.rules if r.span.file == path])
        print(f"  {path.rsplit('/', 1)[-1]:<24} {rules:>3} rules   {summary(list(program.diagnostics))}")
        ok = ok and program.ok
    return ok


def run_thesis_sample(robots: int = 3, seed: int = 1) -> bool:
    """Fig. 3.4 (s_to_t_moveto.rmr) on a small logical fleet, as `rmr run` shows it."""
    from rmr.cli.run_cmd import RunError, load_program, print_summary
    from rmr.fleet.fleet import FleetConfig, run_fleet

    path = str(resources.files("rmr.samples") / "s_to_t_moveto.rmr")
    print(f"\n== rmr run samples/s_to_t_moveto.rmr --robots {robots} --seed {seed}")
    try:
        program = load_program(path, Renderer())
    except RunError as e:
        print(f"  skipped: {e.message}")
        return False
    names = tuple(f"r{i}" for i in range(1, robots + 1))
    result = run_fleet(program, FleetConfig(robots=names, seed=seed))
    print_summary(result, program, None)
    return not result.faults


def main() -> int:
    ok = check_samples()
    ok = run_thesis_sample() and ok
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
