"""Formation runs on the physical host, as `rmr run --world` runs them.

`run_natives(scenario, plan)` writes the RMR program in which every robot
works through the actions of `plan` in order (`start(R) -o A1(R, ...)`,
then `in_formation(R, S1) -o A2(R, ...)`, as samples/shapes.rmr), compiles
it as `rmr run` does and runs it through rmr.sim.scene (the one physical
host: VMs, sensing, the radio, moveto's avoidance, the natives). Nothing
here drives a robot: the referee (`Referee`) only watches, every physics
step: the closest approach of any two robots (true poses), the poses when
every robot finished a stage, and the native instances (for the
experiments' statistics). There is no second host.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from rmr.formation.circle import TAU
from rmr.sim.scenario import Scenario

ENSURES = {"form_circle": lambda args: "circle", "form_line": lambda args: "line",
           "form_shape": lambda args: str(args[0])}


def plan_program(plan: Sequence[tuple[str, tuple]]) -> str:
    """The RMR program in which every robot runs `plan`'s actions in order."""
    if not plan:
        raise ValueError("an empty plan")
    lines = ['include "formation.rmr".', "", "start(R).",
             f"?in_formation(R, {ENSURES[plan[-1][0]](plan[-1][1])}).", ""]
    before = "start(R)"
    outcomes = []
    for name, args in plan:
        if name not in ENSURES:
            raise ValueError(f"{name} is not a formation action")
        text = ", ".join(_literal(a) for a in args)
        lines.append(f"{before} -o {name}(R{', ' if text else ''}{text}).")
        outcome = ENSURES[name](args)
        if outcomes and outcomes[-1] == outcome:
            raise ValueError(f"two formations in a row end in in_formation(R, {outcome})")
        outcomes.append(outcome)
        before = f"in_formation(R, {outcome})"
    return "\n".join(lines) + "\n"


def _literal(v) -> str:
    if isinstance(v, str):
        return v
    return repr(float(v))


def compile_program(text: str, file: str = "plan.rmr"):
    """Check, lower, encode, decode and verify, then load on the default VM
    engine: what `rmr run` does with a program file."""
    from rmr.codegen.decode import decode
    from rmr.codegen.encode import encode
    from rmr.codegen.lower import lower
    from rmr.typecheck import check_source
    from rmr.vm import engine as engines
    checked = check_source(text, file)
    errors = [d for d in checked.diagnostics if d.is_error]
    if errors:
        raise ValueError("; ".join(f"{d.code}: {d.message}" for d in errors))
    data = encode(lower(checked))
    return engines.load_program(engines.default_engine(), data, decode(data))


@dataclass
class RobotLog:
    done: list[tuple[str, float]] = field(default_factory=list)   # (action, time)
    failed: str = ""
    running: str = ""


@dataclass
class NativeRun:
    n: int
    time: float
    finished: bool                      # every robot DONE with every action
    failures: list[str]
    poses: np.ndarray                   # final true poses (n, 3)
    closest: float                      # m, over the whole run
    contacts: int                       # robot-robot
    obstacle_contacts: int
    messages: int
    message_bytes: int
    lost: int
    logs: list[RobotLog]
    stage_poses: dict[str, np.ndarray]  # action label -> true poses when its last robot finished
    natives: list[list[object]]         # the instances, per robot (for inspection)
    result: object = None               # the host's PhysicalRunResult
    distance: float = math.nan          # m, driven by the whole fleet
    start: np.ndarray | None = None     # true positions at the start

    @property
    def distance_ratio(self) -> float:
        """Distance driven over the least total straight-line distance from
        the start to the final positions (any assignment)."""
        from rmr.formation.run import optimal_assignment_cost
        if self.start is None:
            return math.nan
        bound = optimal_assignment_cost(self.start, self.poses[:, :2])
        return self.distance / bound if bound > 1e-9 else math.nan

    @property
    def messages_per_robot(self) -> float:
        return self.messages / self.n


class Referee:
    """An observer of the physical host (its `recorder` hooks): closest
    approach every physics step, native instances, stage poses."""

    def __init__(self, n: int, labels: list[str]):
        self.closest = math.inf
        self.instances: list[list[object]] = [[] for _ in range(n)]
        self.labels = labels
        self.stage_poses: dict[str, np.ndarray] = {}
        self.names: list[list[str]] = [[] for _ in range(n)]
        self.ended: list[list[tuple[str, float]]] = [[] for _ in range(n)]
        self.start: np.ndarray | None = None    # true positions at the first step
        self.last: np.ndarray | None = None
        self.distance = 0.0                     # m, driven by the whole fleet

    def frame(self, host) -> None:
        xy = host.world.pose[:, :2]
        if self.start is None:
            self.start = xy.copy()
        else:
            self.distance += float(np.hypot(*(xy - self.last).T).sum())
        self.last = xy.copy()
        if len(xy) > 1:
            diff = xy[:, None, :] - xy[None, :, :]
            d = np.hypot(diff[..., 0], diff[..., 1])
            np.fill_diagonal(d, math.inf)
            self.closest = min(self.closest, float(d.min()))
        for i, runs in host.running.items():
            for run in runs:
                if not any(run.impl is x for x in self.instances[i]):
                    self.instances[i].append(run.impl)
                    self.names[i].append(run.name)
        for i, seen in enumerate(self.instances):          # ended since: when
            live = len(seen) - (1 if i in host.running else 0)
            while len(self.ended[i]) < live:
                self.ended[i].append((self.names[i][len(self.ended[i])], host.world.time))
        done = min(len(seen) - (1 if i in host.running else 0)
                   for i, seen in enumerate(self.instances))
        for k in range(min(done, len(self.labels))):
            if self.labels[k] not in self.stage_poses:
                self.stage_poses[self.labels[k]] = host.world.true_poses()

    def message(self, *args) -> None:
        pass


def run_natives(scenario: Scenario, plan: Sequence[tuple[str, tuple]], *,
                options: dict | None = None, until: float = 300.0,
                seed: int | None = None) -> NativeRun:
    """Every robot of `scenario` runs the actions of `plan` in order, on the
    physical host; `options` become the scenario's [actions.NAME] tables."""
    from rmr.sim.scene import run_scene
    seed = scenario.seed if seed is None else seed
    if options:
        actions = dict(scenario.actions)
        for name, _ in plan:
            actions[name] = {**actions.get(name, {}), **options}
        scenario = dataclasses.replace(scenario, actions=actions)
    program = compile_program(plan_program(plan))
    labels = [f"{k}:{name}{tuple(args)}" for k, (name, args) in enumerate(plan)]
    referee = Referee(scenario.count, labels)
    res = run_scene(program, scenario, seed, round(until * 1000), observer=referee)
    n = scenario.count
    logs = [RobotLog() for _ in range(n)]
    failures = []
    for i, robot in enumerate(res.robots):
        for a in robot.actions:
            if "failed" in a:
                logs[i].failed = f"{a['action'].split('(')[0]}: {a['failed']}"
        ended = referee.ended[i]
        logs[i].done = ended[:-1] if logs[i].failed and ended else list(ended)
        if logs[i].failed:
            failures.append(f"{robot.id}: {logs[i].failed}")
    want = f"in_formation({{}}, {ENSURES[plan[-1][0]](plan[-1][1])})"
    finished = all(want.format(r.id) in r.facts for r in res.robots) and not failures
    if not finished and not failures:
        failures = [f"{r.id}: still running at {res.time_ms / 1000 if res.time_ms else until:.1f} s"
                    for r in res.robots if want.format(r.id) not in r.facts]
    radio = res.radio
    return NativeRun(n, (res.time_ms or 0) / 1000, finished, failures, np.array(res.poses),
                     referee.closest, res.contacts, res.obstacle_contacts,
                     radio["messages"], radio["bytes"], radio["lost"], logs,
                     referee.stage_poses, referee.instances, res, referee.distance,
                     referee.start)


# ---------------------------------------------------------------- referee's measures

def circle_quality(poses: np.ndarray, robot_radius: float) -> dict:
    """Fit a circle to the final positions (least squares) and measure it:
    radius, worst radial error, worst angular-gap error relative to 2 pi/n,
    closest pair."""
    xy = np.asarray(poses)[:, :2]
    n = len(xy)
    A = np.column_stack([2 * xy[:, 0], 2 * xy[:, 1], np.ones(n)])
    b = (xy ** 2).sum(axis=1)
    (cx, cy, c), *_ = np.linalg.lstsq(A, b, rcond=None)
    radius = math.sqrt(max(0.0, c + cx * cx + cy * cy))
    radial = np.hypot(xy[:, 0] - cx, xy[:, 1] - cy)
    angles = np.sort(np.arctan2(xy[:, 1] - cy, xy[:, 0] - cx))
    gaps = np.diff(np.concatenate([angles, angles[:1] + TAU]))
    diff = xy[:, None, :] - xy[None, :, :]
    d = np.hypot(diff[..., 0], diff[..., 1])
    np.fill_diagonal(d, math.inf)
    return dict(centre=(float(cx), float(cy)), radius=radius,
                radial_error=float(np.abs(radial - radius).max()),
                worst_gap_error=float(np.abs(gaps / (TAU / n) - 1.0).max()),
                min_separation=float(d.min()))


def shape_error(poses: np.ndarray, shape: str, side: float, theta: float = 0.0) -> float:
    """Largest distance from a robot to its slot, the shape being centred on
    the robots' centroid and robots matched to slots by least distance."""
    from rmr.formation.shapes import assignment, shape_slots
    xy = [tuple(p[:2]) for p in np.asarray(poses)]
    local = shape_slots(shape, len(xy), side, (0.0, 0.0), theta)
    centre = (sum(p[0] for p in xy) / len(xy) - sum(p[0] for p in local) / len(xy),
              sum(p[1] for p in xy) / len(xy) - sum(p[1] for p in local) / len(xy))
    slots = shape_slots(shape, len(xy), side, centre, theta)
    match = assignment(xy, slots)
    return max(math.dist(p, slots[match[i]]) for i, p in enumerate(xy))


def scenario_variant(path, count: int | None = None, seed: int | None = None) -> Scenario:
    """A scenario file with another robot count and/or seed (the seed drives
    the random placement, sensing noise and radio loss)."""
    import re
    from rmr.sim.scenario import ScenarioError, parse_scenario
    text = Path(path).read_text(encoding="utf-8")
    if seed is not None:
        text, k = re.subn(r"(?m)^seed\s*=\s*-?\d+", f"seed = {int(seed)}", text)
        if not k:
            text = f"seed = {int(seed)}\n" + text
    if count is not None:
        text = re.sub(r"(?m)^count\s*=\s*\d+", f"count = {int(count)}", text)
    sc, diags = parse_scenario(text, str(path))
    if sc is None:
        raise ScenarioError(diags)
    return sc
