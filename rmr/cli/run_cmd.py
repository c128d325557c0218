"""`rmr run`: run a program on a logical fleet and report what happened."""

from __future__ import annotations

import contextlib
import json
import os
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import click

from rmr.cli.base import FilePath
from rmr.diagnostics import Diagnostic
from rmr.diagnostics.render import Renderer, visible
from rmr.diagnostics.render import console as terminal
from rmr.parser.ast import Span


class RunError(Exception):
    """A user-facing error with a registered code; exit status 1. When
    `diagnostics` are given they are printed (located) before the message."""

    def __init__(self, code: str, message: str, diagnostics=()) -> None:
        super().__init__(message)
        self.code = code
        self.message = message
        self.diagnostics = list(diagnostics)


class OptionError(click.UsageError):
    """A command-line option value its field refuses: E207, exit status 1, as
    for the same value in a scenario file (a malformed command line, such as
    an unknown option, stays click's usage error, status 2)."""

    exit_code = 1

    def __init__(self, option: str, message: str) -> None:
        super().__init__(f"{option} {message}")

    def show(self, file=None) -> None:
        click.echo(f"error[E207]: invalid option value: {visible(self.message)}", file=file,
                   err=file is None)


class FieldType(click.ParamType):
    """A click option type checking its value with a field of rmr.fleet.schema
    (the same field a scenario file's key is checked with)."""

    def __init__(self, field, name: str) -> None:
        self.field = field
        self.name = name

    def convert(self, value, param, ctx):
        from rmr.fleet.schema import Invalid
        if not isinstance(value, str):
            return value
        try:
            return self.field.parse(value)
        except Invalid as e:
            raise OptionError(param.opts[0] if param is not None else self.name, str(e)) from None


def _errors(n: int) -> str:
    return f"{n} error{'s' if n != 1 else ''}"


# ------------------------------------------------------------------ loading

def load_program(path: str, renderer: Renderer, engine: str | None = None, include_paths=()):
    """An .rmr (checked, lowered, encoded, then decoded and verified) or an
    .rmrb (decoded and verified): the VM only ever sees verified bytecode.
    `engine`: "c" or "py" (rmr.vm.engine), None for the default."""
    from rmr.codegen.decode import decode
    from rmr.codegen.verify import BytecodeError
    from rmr.vm import engine as engines
    from rmr.vm.errors import LoadError

    engine = engine or engines.default_engine()
    if not engines.available(engine):
        raise RunError("E230", engines.unavailable_reason(engine))

    if path.endswith(".rmrb"):
        try:
            data = Path(path).read_bytes()
        except OSError as e:
            raise RunError("E207", f"cannot read {path}: {e.strerror}") from None
    else:
        data = compile_source(path, renderer, include_paths)
    try:
        program = decode(data)
    except BytecodeError as e:
        raise RunError(e.code, f"{path}: invalid bytecode: {e}") from None
    try:
        return engines.load_program(engine, data, program)
    except BytecodeError as e:
        raise RunError(e.code, f"{path}: invalid bytecode: {e}") from None
    except LoadError as e:
        raise RunError("E201", f"{path}: {e}") from None


# warnings `rmr run` shows: those saying the run will do nothing (others are rmrc check's)
RUN_WARNINGS = {"W006"}


def compile_source(path: str, renderer: Renderer, include_paths=()) -> bytes:
    from rmr.codegen.encode import EncodeError, encode
    from rmr.codegen.lower import LoweringError, lower
    from rmr.typecheck import check_file

    if not Path(path).is_file():
        raise RunError("E207", f"no such program: {path}")
    checked = check_file(path, include_paths=include_paths)
    for d in checked.diagnostics:
        if d.code in RUN_WARNINGS:
            click.echo(renderer.render(d), err=True)
    errors = [d for d in checked.diagnostics if d.is_error]
    if errors:
        for d in errors:
            click.echo(renderer.render(d), err=True)
        raise RunError("", f"{path}: {len(errors)} error{'s' if len(errors) != 1 else ''}; "
                       "nothing was run")
    try:
        return encode(lower(checked))
    except LoweringError as e:
        click.echo(renderer.render(e.diagnostic), err=True)
        raise RunError("", f"{path}: 1 error; nothing was run") from None
    except EncodeError as e:
        raise RunError("E113", f"{path}: {e}") from None


# ------------------------------------------------------------------ scenarios

def read_scenario(path: str, include_paths=()) -> dict:
    """A run scenario (`rmr run FILE.toml`): every key checked against
    `schema.RUN`, each problem located at its line (E207); `program` and
    `world` resolved relative to the file, and confined, as includes are:
    they must lie in the scenario's directory tree, an `--include-path`
    directory or the shipped samples (a scenario from elsewhere cannot
    make `rmr run` read /etc/passwd)."""
    from rmr.fleet.schema import RUN, KeyLines, check_file, read_text

    text, problem = read_text(path)
    if problem is not None:
        raise RunError("", f"{path}: cannot be run", [problem])
    checked = check_file(text, path, RUN)
    if not checked.ok:
        raise RunError("", f"{path}: {_errors(len(checked.diagnostics))}; nothing was run",
                       checked.diagnostics)
    data = checked.values
    base = Path(path).parent
    roots = [base, *map(Path, include_paths), _samples_dir()]
    problems = []
    for key in ("program", "world"):
        if key not in data:
            continue
        target = base / data[key]
        if key == "world" and not target.exists() and "/" not in data[key]:
            continue                    # a shipped scenario's name (corridor, testbed)
        if not any(_inside(target, r) for r in roots):
            line = KeyLines(text).line((key,))
            problems.append(Diagnostic(
                "E207", f"`{key} = {visible(str(data[key]))!s}` is outside the scenario's "
                "directory tree; move it beside the scenario or allow its directory with "
                "--include-path", Span(path, line, 1, line, 2)))
        data[key] = str(target)
    if problems:
        raise RunError("", f"{path}: {_errors(len(problems))}; nothing was run", problems)
    return data


def _samples_dir() -> Path:
    from importlib import resources
    return Path(str(resources.files("rmr.samples")))


def _inside(path: Path, root: Path) -> bool:
    real, top = os.path.realpath(path), os.path.realpath(root)
    return real == top or real.startswith(top.rstrip(os.sep) + os.sep)


def robot_names(robots) -> tuple[str, ...]:
    """The fleet's robot names from a checked `robots` value (count or names)."""
    if isinstance(robots, int):
        return tuple(f"r{i}" for i in range(1, robots + 1))
    return tuple(robots)


DEFAULT_PROFILE = "pibot"           # the thesis' robot


def profile_capacity(name: str) -> int:
    """The fact-store capacity a robot profile (robots/NAME.toml) gives the VM."""
    from rmr.profiles import ProfileError, load
    try:
        return load(name).fact_capacity
    except ProfileError as e:
        raise RunError("E207", str(e)) from None


# ------------------------------------------------------------------ physical scenarios

def physical_scenario_path(world: str) -> str | None:
    """The file of a physical scenario named by --world: a TOML file with an
    [arena] table, or a shipped scenario's name ("corridor", "testbed").
    None for a logical world file."""
    import re

    p = Path(world)
    if not p.exists() and "/" not in world and "\\" not in world:
        from rmr.sim.scenario import shipped_scenario
        name = world[:-5] if world.endswith(".toml") else world
        shipped = shipped_scenario(name)
        if shipped.is_file():
            return str(shipped)
        if not world.endswith(".toml"):
            raise RunError("E300", f"no scenario file or shipped scenario named {world!r} "
                           "(shipped: corridor, testbed)")
    from rmr.fleet.schema import read_text
    text, problem = read_text(world)
    if problem is not None:
        return None                 # the logical world reader reports it
    return str(p) if re.search(r"(?m)^\s*\[\s*arena\s*\]", text) else None


def run_physical_cmd(scenario, scenario_path, robots, seed, until, loss, latency, profile,
                     capacity, work_budget, report, trace_path, view_path, renderer,
                     limits=None, engine=None, include_paths=()) -> int:
    import dataclasses

    from rmr.fleet.fleet import FleetError
    from rmr.sim.host import PhysicalFleet
    from rmr.sim.scenario import ScenarioError, load_scenario, with_count
    from rmr.sim.scene import physical_config

    try:
        sc = load_scenario(scenario_path)
    except ScenarioError as e:
        raise RunError("", f"{scenario_path}: {_errors(len(e.diagnostics))}; nothing was run",
                       e.diagnostics) from None
    the_seed = seed if seed is not None else scenario.get("seed", sc.seed)
    count = robots if robots is not None else scenario.get("robots")
    if isinstance(count, list):
        count = len(count)
    if count is not None or seed is not None:      # --seed also draws a random placement anew
        count = sc.count if count is None else count
        from rmr.sim.scenario import MAX_SCENE_ROBOTS
        if count > MAX_SCENE_ROBOTS:
            raise RunError("E309", f"{scenario_path}: {count} robots: a physical scenario "
                           f"holds at most {MAX_SCENE_ROBOTS} (docs/simulation.md, Limits)")
        placed = with_count(sc, count, the_seed)
        if placed is None:
            if sc.placement[0] == "explicit":
                raise RunError("E308", f"{scenario_path}: the scenario places {sc.count} "
                               f"robot(s) at explicit positions; --robots {count} cannot "
                               "change that (edit [robots] positions)")
            raise RunError("E306", f"{scenario_path}: cannot place {count} robots "
                           "collision-free and connected in the scenario's placement region")
        sc = placed
    radio = sc.radio
    if loss is not None:
        radio = dataclasses.replace(radio, loss=loss)
    if latency is not None:
        radio = dataclasses.replace(radio, latency=latency / 1000)
    sc = dataclasses.replace(sc, radio=radio)
    until_ms, cap, budget = _limits(scenario, until, capacity, work_budget,
                                    profile or scenario.get("profile") or sc.body.profile)

    loaded = load_program(scenario["program"], renderer, engine, include_paths)
    config = physical_config(sc, the_seed, until_ms, capacity=cap, work_budget=budget,
                             limits=limits, pose_trace=bool(trace_path))
    recorder = None
    if view_path:
        from rmr.sim.replay import Recorder
        recorder = Recorder(sc, every=3)
    progress = _Progress() if (not report.as_json and sys.stderr.isatty()) else None
    try:
        with _trace_to(trace_path) as trace:
            try:
                fleet = PhysicalFleet(loaded, config, recorder.tee(trace) if recorder else trace,
                                      recorder, progress.update if progress else None)
                if recorder is not None:
                    recorder.follow(fleet)
                result = fleet.run()
            except FleetError as e:
                raise RunError(e.code, e.message) from None
    finally:
        if progress:
            progress.close()
    if view_path:
        from rmr.sim.replay import write_replay
        rec = recorder.recording(robots=sc.count, makespan=round(result.makespan, 2),
                                 deadlines_met=result.deadlines_met,
                                 deadlines_missed=result.deadlines_missed,
                                 contacts=result.contacts,
                                 messages=result.radio.get("messages", 0))
        try:
            write_replay(view_path, rec)
        except OSError as e:
            raise RunError("E207", f"cannot write replay {view_path}: {e.strerror}") from None
    report_result(result, loaded, until_ms, report.as_json, report.show_all)
    if not report.as_json:
        print_physical_summary(result, sc, view_path)
    return report.status(result, until_ms, _report_faults(result, renderer))


class _Progress:
    """A rich progress bar on stderr, shown once a run has taken 2 s."""

    def __init__(self) -> None:
        import time
        self._t0 = time.perf_counter()
        self._bar = None
        self._task = None

    def update(self, sim_s: float, limit_s: float) -> None:
        import time
        if self._bar is None:
            if time.perf_counter() - self._t0 < 2.0:
                return
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
            self._bar = Progress(TextColumn("simulating"), BarColumn(),
                                 TextColumn("{task.fields[t]:.1f} s simulated"),
                                 TimeElapsedColumn(), console=terminal(stderr=True),
                                 transient=True)
            self._bar.start()
            self._task = self._bar.add_task("run", total=limit_s, t=0.0)
        self._bar.update(self._task, completed=min(sim_s, limit_s), t=sim_s)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()


def print_physical_summary(result, sc, view_path) -> None:
    console = terminal()
    radio = result.radio
    console.print(f"scenario {shown(sc.name)}: makespan {result.makespan:g} s, deadlines "
                  f"{result.deadlines_met} met / {result.deadlines_missed} missed, "
                  f"contacts {result.contacts} robot-robot / {result.obstacle_contacts} "
                  f"robot-obstacle, radio {radio.get('messages', 0)} messages "
                  f"({radio.get('bytes', 0)} bytes in {radio.get('frames', 0)} frames); "
                  f"per receiver: {radio.get('delivered', 0)} delivered, "
                  f"{radio.get('lost', 0)} lost ({radio.get('contention', 0)} to contention, "
                  f"{radio.get('noise', 0)} to noise), {radio.get('out_of_range', 0)} out of range"
                  + (f"; parking: {radio['parking_messages']} claims, "
                     f"{radio.get('parking_yields', 0)} slots given up"
                     if radio.get("parking_messages") else ""))
    if view_path:
        console.print(f"replay: {shown(view_path)}")


# ------------------------------------------------------------------ reporting

def fault_diagnostic(fault) -> Diagnostic | None:
    w = fault.where
    if w is None or not w.line:
        return None
    span = Span(w.file, w.line, w.col or 1, w.end_line or w.line, w.end_col or (w.col or 1) + 1)
    return Diagnostic(fault.code, f"robot {fault.robot}, {w.name}, at t={fault.time_ms / 1000:g}s: "
                      f"{fault.message}", span)


SCREENFUL = 20          # robot rows shown before the rest are aggregated (--all: every robot)


def shown(text: str) -> str:
    """Program or user text as the tables print it: control characters
    escaped (never raw on a terminal), rich markup taken literally."""
    from rich.markup import escape
    return escape(visible(str(text)))


def print_summary(result, program, until, show_all: bool = False) -> None:
    from rich.table import Table

    console = terminal()
    limit = " (stopped at the time limit)" if getattr(result, "hit_limit", False) else ""
    robots = Table(title=f"fleet of {len(result.robots)} robot(s), seed {result.seed}, "
                         f"virtual time {result.time_ms / 1000:g} s{limit}")
    for col in ("robot", "goals", "actions", "final facts", "firings"):
        robots.add_column(col, justify="right" if col == "firings" else "left")
    if show_all and len(result.robots) > SCREENFUL:
        print_robot_lines(console, result)
        listed = []
    else:
        listed = result.robots[:SCREENFUL]
    for r in listed:
        actions = "\n".join(f"{a['t']:g}s {shown(a['action'])}" for a in r.actions) or "-"
        facts = "\n".join(shown(f) for f in r.facts) or "-"
        if r.fault:
            facts += f"\n[red]stopped: {r.fault.code} {shown(r.fault.message)}[/red]"
        robots.add_row(shown(r.id), _goal_cell(r.goals), actions, facts, str(r.firings))
    for row in aggregate_rows(result.robots[len(listed):] if not show_all else []):
        robots.add_row(*row, style="italic")
    if listed:
        console.print(robots)
    if not show_all and len(listed) < len(result.robots):
        console.print(f"{len(result.robots) - len(listed)} more robots aggregated by what they "
                      "ended with (R: the robot itself); --all lists every robot")
    if result.assertions:
        table = Table(title="time assertions")
        for col in ("assertion", "line", "met", "violated", "pending"):
            table.add_column(col, justify="right" if col in ("line", "met", "violated", "pending")
                             else "left")
        for a in result.assertions:
            table.add_row(shown(a["text"] or a["assertion"]), str(a["line"]), str(a["met"]),
                          str(a["violated"]), str(a["pending"]))
        console.print(table)
    n = result.network
    console.print(f"messages: {n['sent']} sent, {n['delivered']} delivered, "
                  f"{n['lost']} datagrams lost, {n['retransmitted']} retransmitted, "
                  f"{n['duplicated']} duplicated, {n['duplicates_dropped']} duplicates dropped")
    for w in result.warnings:
        console.print(f"[yellow]warning[/yellow]: {shown(w)}")


def print_robot_lines(console, result) -> None:
    """--all on a large fleet: one plain line per robot (a rich table of
    10,000 rows takes seconds to lay out)."""
    lines = [f"robot | goals | actions | final facts | firings  "
             f"({len(result.robots)} robots, seed {result.seed}, virtual time "
             f"{result.time_ms / 1000:g} s)"]
    for r in result.robots:
        goals = "; ".join(("reached " if g["reached"] else "open ") + g["goal"] for g in r.goals)
        actions = "; ".join(f"{a['t']:g}s {a['action']}" for a in r.actions)
        facts = "; ".join(r.facts)
        if r.fault:
            facts += f"; stopped: {r.fault.code} {r.fault.message}"
        lines.append(f"{r.id} | {goals or '-'} | {actions or '-'} | {facts or '-'} | {r.firings}")
    console.file.write("\n".join(visible(line) for line in lines) + "\n")   # nothing raw


def _goal_cell(goals: list[dict]) -> str:
    return "\n".join(("reached " if g["reached"] else "[red]open[/red] ") + shown(g["goal"])
                      for g in goals) or "-"


def _as_pattern(text: str, rid: str) -> str:
    """A robot's fact or action with its own name written R, so robots compare."""
    import re
    return re.sub(rf"(?<![\w']){re.escape(rid)}(?![\w'])", "R", text)


def aggregate_rows(reports) -> list[tuple[str, ...]]:
    """One row per group of robots that ended alike (goals, action names, final
    facts, error code, with each robot's own name as R), largest group first."""
    groups: dict[tuple, list] = {}
    for r in reports:
        key = (tuple((_as_pattern(g["goal"], r.id), g["reached"]) for g in r.goals),
               tuple(_as_pattern(a["action"], r.id) for a in r.actions),
               tuple(_as_pattern(f, r.id) for f in r.facts),
               r.fault.code if r.fault else None)
        groups.setdefault(key, []).append(r)
    rows = []
    for (goals, actions, facts, fault), members in sorted(groups.items(),
                                                          key=lambda kv: -len(kv[1])):
        firings = [m.firings for m in members]
        ids = ", ".join(m.id for m in members[:3]) + (", ..." if len(members) > 3 else "")
        lo, hi = min(firings), max(firings)
        rows.append((f"{len(members)} robots ({ids})",
                     _goal_cell([{"goal": g, "reached": ok} for g, ok in goals]),
                     "\n".join(shown(a) for a in actions) or "-",
                     "\n".join(shown(f) for f in facts)
                     + (f"\n[red]stopped: {shown(fault)}[/red]" if fault else "") or "-",
                     str(lo) if lo == hi else f"{lo}-{hi}"))
    return rows


def strict_failures(result, until_ms) -> list[str]:
    """Why `--strict` fails this run (empty: it passes): open goals, violated
    assertions, actions never completed (W200), the time limit reached."""
    out = []
    open_goals = [(r.id, g["goal"]) for r in result.robots for g in r.goals if not g["reached"]]
    if open_goals:
        listed = ", ".join(f"?{g} at {rid}" for rid, g in open_goals[:5])
        more = f" and {len(open_goals) - 5} more" if len(open_goals) > 5 else ""
        out.append(f"{len(open_goals)} goal(s) still open: {listed}{more}")
    for a in result.assertions:
        if a["violated"]:
            out.append(f"assertion at line {a['line']} violated {a['violated']} time(s): "
                       f"{a['text'] or a['assertion']}")
    for name in result.unimplemented:
        out.append(f"action {name} was never completed: the host does not implement it (W200)")
    if result.hit_limit:
        what = f"--until {until_ms / 1000:g} s" if until_ms is not None else \
            f"the physical run's limit of {result.time_ms / 1000:g} s"
        out.append(f"the run hit its time limit ({what}) with work still pending")
    return out


RUN_SCHEMA_VERSION = 1          # docs/run.schema.json; bump on an incompatible change


def run_json(result, until_ms) -> dict:
    """`rmr run --json`: the result, its schema version and the strict verdict."""
    return {"schema_version": RUN_SCHEMA_VERSION, **result.as_json(),
            "strict_failures": strict_failures(result, until_ms)}


def report_result(result, loaded, until_ms, as_json, show_all) -> None:
    if as_json:
        click.echo(json.dumps(run_json(result, until_ms)))   # ASCII: nothing raw on a terminal
    else:
        print_summary(result, loaded, until_ms, show_all)


@dataclass(frozen=True)
class Report:
    """How `rmr run` reports: JSON or tables (every robot, or a screenful),
    and whether --strict turns an incomplete run into exit status 1."""
    as_json: bool = False
    strict: bool = False
    show_all: bool = False

    def status(self, result, until_ms, status: int) -> int:
        if not self.strict:
            return status
        failures = strict_failures(result, until_ms)
        for f in failures:
            click.echo(f"strict: {f}", err=True)
        return 1 if failures else status


# ------------------------------------------------------------------ the command

def _opt(name: str, key: str, section: dict | None = None):
    """A FieldType for option `name`, from the field `key` of schema.RUN (or of `section`)."""
    from rmr.fleet import schema
    return FieldType((section or schema.RUN)[key], name)


def _options():
    from rmr.fleet import schema as S
    return [
        click.option("--robots", "-n", type=_opt("--robots", "robots"), default=None,
                     help="Fleet size; robots are r1..rN [3]."),
        click.option("--seed", "-s", type=_opt("--seed", "seed"), default=None,
                     help="Seed of every random choice [0]."),
        click.option("--until", type=_opt("--until", "until"), default=None,
                     help="Stop at this virtual time (seconds)."),
        click.option("--loss", type=_opt("--loss", "loss", S.NETWORK), default=None,
                     help="Datagram loss probability, 0 <= P < 1."),
        click.option("--latency", type=_opt("--latency", "latency_ms", S.NETWORK), default=None,
                     help="Mean radio latency in milliseconds [10]."),
        click.option("--duplication", type=_opt("--duplication", "duplication", S.NETWORK),
                     default=None, help="Datagram duplication probability, 0 <= P < 1."),
        click.option("--world", type=_opt("--world", "world"), default=None,
                     help="World TOML: a logical world, or a physical scenario (it has "
                          "[arena]); also a shipped scenario name (corridor, testbed)."),
        click.option("--profile", type=_opt("--profile", "profile"), default=None,
                     help="Robot profile (robots/*.toml) giving the fact-store capacity "
                          f"[{DEFAULT_PROFILE}]."),
        click.option("--capacity", type=_opt("--capacity", "capacity"), default=None,
                     help="Fact-store capacity per robot."),
        click.option("--work-budget", type=_opt("--work-budget", "work_budget"), default=None,
                     help="Matching/firing steps per event."),
        click.option("--max-in-flight-link", "max_link",
                     type=_opt("--max-in-flight-link", "in_flight_per_link", S.LIMITS),
                     default=None, help="Fact messages unacknowledged on one link [1024]."),
        click.option("--max-in-flight", "max_flight",
                     type=_opt("--max-in-flight", "in_flight", S.LIMITS), default=None,
                     help="Fact messages unacknowledged in the fleet [16384 + 64 per robot]."),
        click.option("--max-firings-per-instant", "max_instant",
                     type=_opt("--max-firings-per-instant", "firings_per_instant", S.LIMITS),
                     default=None,
                     help="Rule firings of the fleet at one virtual instant "
                          "[100000 + 1000 per robot]."),
        click.option("--wall-limit", "wall_limit",
                     type=_opt("--wall-limit", "wall_seconds", S.LIMITS), default=None,
                     help="Wall-clock seconds the run may take [600]."),
        click.option("--include-path", "-I", "include_paths", multiple=True,
                     type=FilePath(file_okay=False), metavar="DIR",
                     help="Also let `include` read files under DIR (repeatable); otherwise "
                          "includes stay in the program's directory tree and the stdlib."),
        click.option("--engine", type=click.Choice(["c", "py"]), default=None,
                     help="The VM: c (compiled; the default when built) or py (the reference)."),
        click.option("--json", "as_json", is_flag=True,
                     help="Print one JSON object instead of tables."),
        click.option("--trace", "trace_path", type=PathText("--trace"), default=None,
                     help="Write one JSON line per event to this file (physical runs: poses "
                          "too)."),
        click.option("--view", "view_path", type=PathText("--view"), default=None,
                     help="Physical runs: write a self-contained HTML replay to this file."),
    ]


def _with_options(f):
    for option in reversed(_options()):
        f = option(f)
    return f


class PathText(click.ParamType):
    """A path named on the command line: any text but NUL (click.Path would
    stat it and fail inside on a NUL byte); whether it exists is the
    command's to report."""
    name = "path"

    def __init__(self, option: str) -> None:
        self.option = option

    def convert(self, value, param, ctx):
        if isinstance(value, str) and "\x00" in value:
            raise OptionError(self.option, "must be a path without NUL bytes")
        return value


@click.command()
@click.argument("program", type=PathText("PROGRAM"))
@_with_options
@click.option("--transport", type=click.Choice(["logical", "zenoh"]), default="logical",
              show_default=True,
              help="zenoh: each robot its own process on Zenoh (rmr/net); --until is then "
                   "the wall-clock limit.")
@click.option("--replay-choices", "choices_path", type=FilePath(dir_okay=False), default=None,
              help="Replay the run a choice file of `rmrc verify` records, step for step.")
@click.option("--strict", is_flag=True,
              help="Exit 1 also when a goal stays open, an assertion is violated, an action "
                   "is never completed (W200) or the run hits its time limit.")
@click.option("--all", "show_all", is_flag=True,
              help=f"List every robot in the summary (default: {SCREENFUL}, then aggregated).")
def run(program, transport="logical", choices_path=None, strict=False, show_all=False,
        **options):
    """Run PROGRAM (.rmr, .rmrb, or a .toml scenario) on a logical fleet.

    Exit status: 0 when every robot ran without a runtime error, 1 otherwise
    (with --strict, also when the run did not do all it should)."""
    renderer = Renderer(color=not options["as_json"] and sys.stderr.isatty())
    report = Report(options.pop("as_json"), strict, show_all)
    try:
        if choices_path:
            from rmr.cli.verify_cmd import replay_cmd
            o = options
            sys.exit(replay_cmd(program, choices_path, o["robots"], o["world"], report.as_json,
                                o["trace_path"], o["view_path"], renderer))
        if transport == "zenoh":
            from rmr.cli.net_run import run_on_zenoh
            o = options
            code = run_on_zenoh(program, o["robots"], o["seed"], o["until"], o["loss"],
                                o["world"], report.as_json, renderer)
        else:
            code = _run(program, renderer, report=report, **options)
    except RunError as e:
        for d in e.diagnostics:
            click.echo(renderer.render(d), err=True)
        message = "\n".join(visible(line) for line in e.message.split("\n"))
        click.echo(f"error[{e.code}]: {message}" if e.code else message, err=True)
        sys.exit(1)
    sys.exit(code)


def _run(program, renderer, *, robots=None, seed=None, until=None, loss=None, latency=None,
         duplication=None, world=None, profile=None, capacity=None, work_budget=None,
         max_link=None, max_flight=None, max_instant=None, wall_limit=None, report=None,
         trace_path=None, view_path=None, engine=None, include_paths=()) -> int:
    from rmr.fleet.fleet import Fleet, FleetConfig, FleetError
    from rmr.fleet.network import NetworkConfig
    from rmr.fleet.world import DEFAULT_WORLD, WorldError, load_world, world_from_values
    from rmr.vm.machine import DEFAULT_CAPACITY, DEFAULT_WORK_BUDGET

    scenario = (read_scenario(program, include_paths) if program.endswith(".toml")
                else {"program": program})
    net = dict(scenario.get("network") or {})
    for key, value in (("loss", loss), ("latency_ms", latency), ("duplication", duplication)):
        if value is not None:
            net[key] = value
    network = NetworkConfig(**net)
    limits = _fleet_limits(scenario, max_link, max_flight, max_instant, wall_limit)
    world_path = world or scenario.get("world")
    physical = physical_scenario_path(world_path) if world_path else None
    if physical is not None:
        return run_physical_cmd(scenario, physical, robots, seed, until, loss, latency,
                                profile, capacity, work_budget, report, trace_path, view_path,
                                renderer, limits, engine, include_paths)
    if view_path:
        raise RunError("E207", "--view replays a physical run: give --world a scenario with "
                       "an [arena] (e.g. --world corridor)")
    try:
        if world_path:
            the_world = load_world(world_path)
        elif any(k in scenario for k in ("areas", "motion", "sensing")):
            the_world = world_from_values(scenario, program)
        else:
            the_world = DEFAULT_WORLD
    except WorldError as e:
        raise RunError("", f"{world_path or program}: {_errors(len(e.diagnostics))}; "
                       "nothing was run", e.diagnostics) from None
    names = robot_names(robots if robots is not None else scenario.get("robots", 3))
    the_seed = seed if seed is not None else scenario.get("seed", 0)
    until_ms, cap, budget = _limits(scenario, until, capacity, work_budget,
                                    profile or scenario.get("profile") or DEFAULT_PROFILE)

    loaded = load_program(scenario["program"], renderer, engine, include_paths)
    config = FleetConfig(robots=names, seed=the_seed, until_ms=until_ms, network=network,
                         world=the_world, capacity=cap or DEFAULT_CAPACITY,
                         work_budget=budget or DEFAULT_WORK_BUDGET, limits=limits)
    with _trace_to(trace_path) as trace:
        try:
            result = Fleet(loaded, config, trace).run()
        except FleetError as e:
            raise RunError(e.code, e.message) from None

    report_result(result, loaded, until_ms, report.as_json, report.show_all)
    return report.status(result, until_ms, _report_faults(result, renderer))


# ---------------------------------------------------------------- shared by both hosts

def _fleet_limits(scenario: dict, max_link, max_flight, max_instant, wall_limit):
    """The fleet's growth limits: the options, else the scenario's [limits], else defaults."""
    from rmr.fleet.fleet import FleetLimits
    given = dict(scenario.get("limits") or {})
    for key, value in (("in_flight_per_link", max_link), ("in_flight", max_flight),
                       ("firings_per_instant", max_instant), ("wall_seconds", wall_limit)):
        if value is not None:
            given[key] = value
    return FleetLimits(**given)


def _limits(scenario: dict, until, capacity, work_budget, profile: str):
    """Virtual-time bound (ms), fact-store capacity and work budget from the
    options, else the scenario file, else the robot profile (all checked)."""
    until_s = until if until is not None else scenario.get("until")
    until_ms = None if until_s is None else round(until_s * 1000)
    cap = capacity if capacity is not None else scenario.get("capacity")
    if cap is None:
        cap = profile_capacity(profile)
    budget = work_budget if work_budget is not None else scenario.get("work_budget")
    return until_ms, cap, budget


@contextlib.contextmanager
def _trace_to(path):
    """A trace callback writing one JSON line per event to `path` (None: no trace)."""
    if not path:
        yield None
        return
    try:
        f = open(path, "w", encoding="utf-8")
    except OSError as e:
        raise RunError("E207", f"cannot write trace {path}: {e.strerror}") from None
    with f:
        yield lambda rec: f.write(json.dumps(rec, ensure_ascii=False) + "\n")


def _report_faults(result, renderer: Renderer) -> int:
    """Print every robot's runtime error like a compile error; exit status."""
    for fault in result.faults:
        d = fault_diagnostic(fault)
        if d is not None:
            click.echo(renderer.render(d), err=True)
        else:
            click.echo(f"error[{fault.code}]: {fault}", err=True)
    return 1 if result.faults else 0
