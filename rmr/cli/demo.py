"""`make demo`: check the shipped samples, run Fig. 3.4 on a logical fleet,
then the corridor of Fig. 3.1/3.10 and the uniform circle of chapter 4 on
the physical simulation, writing their replays into ./demo-out/.
Exit status 1 if any step fails."""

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


def run_corridor_sample(out_dir, seed: int = 3) -> bool:
    """Fig. 3.1/3.10 (corridor.rmr) on the corridor scene, VMs on the physical
    host; writes the replay into out_dir and prints its path."""
    from pathlib import Path

    from rmr.cli.run_cmd import RunError, load_program, print_physical_summary
    from rmr.fleet.fleet import FleetError
    from rmr.sim.host import PhysicalConfig, PhysicalFleet
    from rmr.sim.replay import Recorder, write_replay
    from rmr.sim.scenario import ScenarioError, load_scenario, shipped_scenario

    path = str(resources.files("rmr.samples") / "corridor.rmr")
    out = Path(out_dir) / "corridor.html"
    print(f"\n== rmr run samples/corridor.rmr --world corridor --view {out}")
    try:
        program = load_program(path, Renderer())
        sc = load_scenario(shipped_scenario("corridor"))
    except (RunError, ScenarioError) as e:
        print(f"  skipped: {getattr(e, 'message', e)}")
        return False
    recorder = Recorder(sc, every=3)
    names = tuple(f"r{i}" for i in range(1, sc.count + 1))
    try:
        fleet = PhysicalFleet(program, PhysicalConfig(robots=names, seed=seed, scenario=sc),
                              recorder.tee(None), recorder)
        recorder.follow(fleet)
        result = fleet.run()
    except FleetError as e:
        print(f"  error[{e.code}]: {e.message}")
        return False
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    write_replay(out, recorder.recording(
        robots=sc.count, makespan=round(result.makespan, 2),
        deadlines_met=result.deadlines_met, deadlines_missed=result.deadlines_missed,
        contacts=result.contacts, messages=result.radio.get("messages", 0)))
    order = [f"r{i + 1}" for _, i, _ in result.corridor_order]
    print(f"  corridor order: {' '.join(order)} (earliest deadline first)")
    print_physical_summary(result, sc, str(out))
    return not result.faults and result.contacts == 0


def main() -> int:
    import os
    from pathlib import Path

    ok = check_samples()
    ok = run_thesis_sample() and ok
    out_dir = os.path.join(os.getcwd(), "demo-out")
    ok = run_corridor_sample(out_dir) and ok
    from rmr.formation.demo import run_circle_demo
    ok = run_circle_demo(Path(out_dir)) and ok
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
