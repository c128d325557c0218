"""`rmrc verify`, and `rmr run --replay-choices` (the replay of a checked run)."""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path

import click

from rmr.cli.base import FilePath
from rmr.cli.run_cmd import RunError, load_program, print_summary, robot_names
from rmr.diagnostics import Diagnostic
from rmr.diagnostics.render import Renderer
from rmr.source import Span


def _action_times(specs) -> dict:
    out = {}
    for spec in specs:
        m = re.fullmatch(r"\s*([a-z][A-Za-z0-9_]*)\s*=\s*(\d+(?:\.\d+)?)\s*(?:\.\.\s*(\d+(?:\.\d+)?))?\s*",
                         spec)
        try:
            lo = float(m.group(2)) if m else None
            hi = float(m.group(3)) if m and m.group(3) else lo
        except ValueError:
            lo = hi = None
        if m is None or lo is None or hi < lo or not math.isfinite(hi):
            raise RunError("E507", f"--action-time {spec!r}: write NAME=MIN..MAX in seconds, "
                           "MIN <= MAX (or NAME=SECONDS)")
        out[m.group(1)] = (round(lo * 1000), round(hi * 1000))
    return out


def _world(path):
    from rmr.fleet.world import DEFAULT_WORLD, WorldError, load_world
    if not path:
        return DEFAULT_WORLD
    try:
        return load_world(path)
    except WorldError as e:
        raise RunError("E207", str(e)) from None


def _fleet(program, robots) -> tuple[str, ...]:
    names = robot_names(robots)
    missing = [r for r in program.robots if r not in names]
    if missing:
        raise RunError("E206", f"the program names robot(s) {', '.join(missing)} but the "
                       f"fleet is {', '.join(names)}; check with more robots")
    return names


@click.command()
@click.argument("program", type=FilePath(dir_okay=False))
@click.option("--robots", "-n", type=int, default=2, show_default=True,
              help="Fleet size; robots are r1..rN.")
@click.option("--world", default=None, help="Logical world TOML (areas, moveto travel times).")
@click.option("--max-states", type=int, default=200_000, show_default=True,
              help="Stop after storing this many states.")
@click.option("--max-depth", type=int, default=None, help="Do not expand states deeper than this.")
@click.option("--action-time", multiple=True, metavar="NAME=MIN..MAX",
              help="Duration range of an action in seconds (repeatable).")
@click.option("--always", multiple=True, metavar="BODY",
              help="A property every reachable state has, e.g. 'not p(r1, X)'.")
@click.option("--eventually", multiple=True, metavar="BODY",
              help="A property every maximal run reaches, e.g. 'done(R)'.")
@click.option("--no-symmetry", is_flag=True, help="Switch robot-id symmetry reduction off.")
@click.option("--no-por", is_flag=True, help="Switch partial-order reduction off.")
@click.option("--clone", type=click.Choice(["snapshot", "pickle", "deepcopy", "replay"]),
              default="snapshot",
              show_default=True, help="How a state is copied for its successors.")
@click.option("--capacity", type=int, default=None, help="Fact-store capacity per robot [pibot].")
@click.option("--choices", "choices_path", type=FilePath(dir_okay=False), default=None,
              help="Where to save the counterexample's choice file [PROGRAM-stem.choices.json].")
@click.option("--trace", "trace_path", type=FilePath(dir_okay=False), default=None,
              help="Write the counterexample as `rmr run --trace` JSON lines to this file.")
@click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text",
              show_default=True)
def verify(program, robots, world, max_states, max_depth, action_time, always, eventually,
           no_symmetry, no_por, clone, capacity, choices_path, trace_path, fmt):
    """Check PROGRAM over every run of a fleet of N robots (within bounds).

    Explores every rule choice, message delivery order and action completion
    order. Exit status: 0 when every property holds (within the bounds),
    1 when one fails or the program has errors, 2 on usage errors."""
    renderer = Renderer(color=fmt == "text" and sys.stderr.isatty())
    try:
        code = _verify(program, robots, world, max_states, max_depth, action_time, always,
                       eventually, no_symmetry, no_por, clone, capacity, choices_path,
                       trace_path, fmt, renderer)
    except RunError as e:
        click.echo(f"error[{e.code}]: {e.message}" if e.code else e.message, err=True)
        sys.exit(1)
    sys.exit(code)


def _verify(path, robots, world, max_states, max_depth, action_time, always, eventually,
            no_symmetry, no_por, clone, capacity, choices_path, trace_path, fmt,
            renderer) -> int:
    from rmr.cli.run_cmd import DEFAULT_PROFILE, profile_capacity
    from rmr.verify import ModelConfig, Options, PropertyError, parse_property, verify
    from rmr.verify.replay import replay, write_choices

    if max_states < 1 or (max_depth is not None and max_depth < 0) or robots < 1:
        raise RunError("E507", "--max-states and --robots are positive, --max-depth >= 0")
    times = _action_times(action_time)
    try:
        props_a = [parse_property("always", p) for p in always]
        props_e = [parse_property("eventually", p) for p in eventually]
    except PropertyError as e:
        raise RunError("E506", str(e)) from None
    loaded = load_program(path, renderer, "py")      # the checker drives the reference VM
    names = _fleet(loaded, robots)
    config = ModelConfig(robots=names, world=_world(world),
                         capacity=capacity or profile_capacity(DEFAULT_PROFILE),
                         action_time=times)
    options = Options(max_states=max_states, max_depth=max_depth, symmetry=not no_symmetry,
                      por=not no_por, clone=clone)
    report = verify(loaded, config, options, props_a, props_e)
    failing = [v for v in report.verdicts if v.holds is False and v.counterexample]
    first = failing[0] if failing else None
    saved = None
    if first is not None:
        saved = choices_path or f"{Path(path).stem}.choices.json"
        try:
            write_choices(saved, path, config, first.counterexample.steps,
                          {"property": first.name, "code": first.code,
                           "message": first.message}, world)
        except OSError as e:
            raise RunError("E207", f"cannot write choice file {saved}: {e.strerror}") from None
        if trace_path:
            try:
                with open(trace_path, "w", encoding="utf-8") as f:
                    replay(loaded, config, first.counterexample.labels,
                           trace=lambda rec: f.write(json.dumps(rec, ensure_ascii=False) + "\n"))
            except OSError as e:
                raise RunError("E207", f"cannot write trace {trace_path}: {e.strerror}") from None
    if fmt == "json":
        data = report.as_json()
        data["program"] = path
        data["choices"] = saved
        click.echo(json.dumps(data, ensure_ascii=False))
        return 1 if report.failed else 0
    _print_report(report, path, loaded, config, renderer, first, saved)
    return 1 if report.failed else 0


def _print_report(report, path, program, config, renderer, first, saved) -> None:
    from rmr.verify.replay import replay

    g = report.graph
    rate = f", {len(g.keys) / g.seconds:,.0f} states/s" if g.seconds > 0 else ""
    click.echo(f"{path}: {len(report.robots)} robot(s), {len(g.keys)} states, "
               f"{g.transitions} transitions, {len(g.terminal)} quiescent, depth "
               f"{max(g.depth, default=0)}, {g.seconds:.2f} s{rate}")
    sym = (f"symmetry over {', '.join(report.symmetric_robots)} ({g.folded} successors folded)"
           if report.symmetric_robots else
           "symmetry off" if not report.options.symmetry else "no symmetric robots")
    por = (f"partial order ({g.pruned} transitions pruned)" if report.options.por
           else "partial order off")
    click.echo(f"reductions: {sym}; {por}")
    if not report.complete:
        click.echo(f"warning[W501]: the bounds cut the exploration (--max-states "
                   f"{report.options.max_states}, --max-depth {report.options.max_depth}): "
                   "a pass holds only within them", err=True)
    for v in report.verdicts:
        state = "holds" if v.holds else ("FAILS" if v.holds is False else "undecided")
        extra = (f" (counterexample: {v.counterexample.length} steps)"
                 if v.counterexample else "")
        click.echo(f"  {v.name:<16} {state}{extra}")
        if v.holds is False:
            if v.line:
                d = Diagnostic(v.code, v.message,
                               Span(v.file or path, v.line, v.col or 1, v.line, (v.col or 1) + 1))
                click.echo(renderer.render(d), err=True)
            else:
                click.echo(f"error[{v.code}]: {v.message}", err=True)
    for goal in report.goals:
        where = f"line {goal.line}: " if goal.line else ""
        bound = "" if goal.complete else " (within bounds)"
        how = {"every": "every run", "some": "some runs", "none": "no run"}[goal.reached]
        click.echo(f"  goal {goal.text}  {where}reached on {how}{bound}"
                   + (f" (a run without it: {goal.counterexample.length} steps)"
                      if goal.counterexample else ""))
        if len(set(goal.per_robot.values())) > 1:
            click.echo("    per robot: " + ", ".join(f"{r} {v}" for r, v in goal.per_robot.items()))
        if goal.reached in ("none", "some"):
            click.echo(renderer.render(Diagnostic(
                "W500" if goal.reached == "none" else "W502",
                f"goal {goal.text} is reached on "
                + ("no run" if goal.reached == "none" else
                   f"some runs only (one without it: {goal.counterexample.length} steps)"),
                Span(goal.file or path, goal.line or 1, goal.col or 1, goal.line or 1,
                     (goal.col or 1) + 1))), err=True)
    if first is not None:
        cex = first.counterexample
        loop = (f"; steps {cex.loop_from + 1}.. repeat forever" if cex.loop_from is not None
                else "")
        click.echo(f"shortest counterexample for {first.name}: {cex.length} steps{loop}")
        for rec in replay(program, config, cex.labels).records:
            click.echo("  " + json.dumps(rec, ensure_ascii=False))
        click.echo(f"choices saved to {saved}; replay: rmr run {path} --robots "
                   f"{len(report.robots)} --replay-choices {saved}")


# ------------------------------------------------------------------ rmr run --replay-choices

def replay_cmd(program_path, choices_path, robots, world, as_json, trace_path, view_path,
               renderer) -> int:
    """`rmr run PROGRAM --replay-choices FILE`: the checked run, step for step."""
    from rmr.cli.run_cmd import DEFAULT_PROFILE, _report_faults, _trace_to, profile_capacity
    from rmr.verify import ModelConfig
    from rmr.verify.replay import ChoiceFileError, read_choices, replay, step_to_label

    try:
        data = read_choices(choices_path)
        labels = [step_to_label(s) for s in data["steps"]]
    except ChoiceFileError as e:
        raise RunError("E508", str(e)) from None
    loaded = load_program(program_path, renderer, "py")      # replays drive the reference VM
    names = robot_names(robots) if robots is not None else tuple(data["robots"])
    if list(names) != data["robots"]:
        raise RunError("E508", f"{choices_path} was checked with robots "
                       f"{', '.join(data['robots'])}, not {', '.join(names)}")
    _fleet(loaded, len(names))
    if list(names) != [f"r{i}" for i in range(1, len(names) + 1)]:
        raise RunError("E508", f"{choices_path}: the fleet's robots are r1..rN")
    world = world or data.get("world")
    config = ModelConfig(robots=names, world=_world(world),
                         capacity=data.get("capacity") or profile_capacity(DEFAULT_PROFILE),
                         action_time=data["action_time"])
    with _trace_to(trace_path) as trace:
        try:
            run = replay(loaded, config, labels, trace=trace)
        except ChoiceFileError as e:
            raise RunError("E508", f"{choices_path}: {e}") from None
    if view_path:
        _write_view(view_path, loaded, run, names, Path(program_path).name)
    if as_json:
        out = run.result.as_json()
        out["replayed"] = {"choices": choices_path, "steps": len(labels),
                           "violation": data.get("violation")}
        click.echo(json.dumps(out, ensure_ascii=False))
    else:
        print_summary(run.result, loaded, None)
        v = data.get("violation")
        click.echo(f"replayed {len(labels)} steps from {choices_path}"
                   + (f" (checked: {v.get('property')} fails)" if isinstance(v, dict) else ""))
        if view_path:
            click.echo(f"replay: {view_path}")
    return _report_faults(run.result, renderer)


def _write_view(path, program, run, names, title) -> None:
    """The logical run in the replay viewer: areas on a circle, each robot
    drawn in the area it is in (else at its home spot), one frame per step,
    messages as they travel."""
    from rmr.sim.replay import Recording, write_replay

    areas = sorted({a for a in program.areas})
    n = len(names)
    spot = {a: (5 + 3.5 * math.cos(2 * math.pi * k / max(1, len(areas))),
                5 + 3.5 * math.sin(2 * math.pi * k / max(1, len(areas))))
            for k, a in enumerate(areas)}
    home = {r: (5 + 1.2 * math.cos(2 * math.pi * k / n), 5 + 1.2 * math.sin(2 * math.pi * k / n))
            for k, r in enumerate(names)}
    rec = Recording(title, 10.0, 10.0, 0.15, 1.0, 0.5, [],
                    [{"name": a, "center": list(spot[a]), "radius": 0.6} for a in areas],
                    names=list(names))
    where = {r: None for r in names}
    frame = 0
    pending = []

    def sample():
        poses = []
        for k, r in enumerate(names):
            if where[r] in spot:
                x, y = spot[where[r]]
                a = 2 * math.pi * k / n
                poses.append([x + 0.3 * math.cos(a), y + 0.3 * math.sin(a), 0.0])
            else:
                poses.append([*home[r], 0.0])
        rec.times.append(float(frame))
        rec.poses.append(poses)

    sample()
    for r in run.records:
        ev = r.get("event")
        if ev == "insert" and r.get("fact", "").startswith("location("):
            inner = r["fact"][len("location("):-1].split(", ")
            if len(inner) == 2 and inner[0] in where:
                where[inner[0]] = inner[1]
        if ev in ("fire", "deliver", "action_done", "insert") and ev != "insert":
            frame += 1
            sample()
        if ev == "send" and r.get("to") in names:
            pending.append((frame, names.index(r["robot"]), names.index(r["to"]), r["fact"]))
        if ev == "deliver" and r.get("to") in names:
            src, dst = names.index(r["robot"]), names.index(r["to"])
            for i, (f0, s, d, _) in enumerate(pending):
                if (s, d) == (src, dst):
                    rec.messages.append((float(f0), float(frame), s, d))
                    del pending[i]
                    break
    frame += 1
    sample()
    rec.summary.update({"robots": n, "steps": len(run.records), "makespan": frame,
                        "deadlines_met": sum(a["met"] for a in run.result.assertions),
                        "deadlines_missed": sum(a["violated"] for a in run.result.assertions),
                        "contacts": 0, "messages": run.result.network["sent"]})
    try:
        write_replay(path, rec)
    except OSError as e:
        raise RunError("E207", f"cannot write replay {path}: {e.strerror}") from None
