"""A stand-in host for native actions: run natives on the pymunk world.

Not robot code, and not the fleet host (rmr/sim/host.py runs whole RMR
programs). This drives native action instances the way the host's
contract in rmr/sim/natives.py says, without a VM: one instance per robot
and action, `tick(io)` at the control rate with the robot's own readings
(`World.sense`), radio messages through `MessagePool` (range, loss,
bandwidth, latency), `io.goal` followed by `Navigator` (straight line plus
field-of-view avoidance, as `moveto` without a grid) and `io.velocity`
applied as it is. Each robot works through its own list of actions (a
program like `in_formation(R, rectangle) -o form_shape(R, triangle, S).`
does the same: the next action starts when the previous one is DONE at
that robot).

The referee measures true poses: closest approach of any two robots at
every physics step, robot-robot contacts, and the final formation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from rmr.formation.circle import TAU
from rmr.sim.natives import DONE, FAILED, RUNNING, NativeEnv, RobotIO, load_natives
from rmr.sim.radio import MessagePool
from rmr.sim.scenario import Scenario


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
    messages: int
    message_bytes: int
    lost: int
    logs: list[RobotLog]
    stage_poses: dict[str, np.ndarray]  # action label -> true poses when its last robot finished
    natives: list[list[object]]         # the instances, per robot (for inspection)
    replay: Path | None = None

    @property
    def messages_per_robot(self) -> float:
        return self.messages / self.n


def run_natives(scenario: Scenario, plan: Sequence[tuple[str, tuple]], *,
                options: dict | None = None, until: float = 300.0, seed: int | None = None,
                replay: Path | None = None, physics_rate: float = 60.0) -> NativeRun:
    """Every robot of `scenario` runs the actions of `plan` in order."""
    from rmr.sim.motion import Navigator
    from rmr.sim.world import World
    natives = load_natives()
    seed = scenario.seed if seed is None else seed
    world = World(scenario, physics_rate=physics_rate, seed=seed)
    n = world.n
    body = scenario.body
    names = [f"r{i}" for i in range(n)]
    index = {name: i for i, name in enumerate(names)}
    nav = Navigator(world, None, seed=seed)
    pool = MessagePool(scenario.radio, n, seed + 17)
    pool.keep_log = False
    envs = [NativeEnv(names[i], i, body.radius, body.max_speed, body.control_rate,
                      scenario.radio.range, scenario.sensing.range, seed * 1000 + i,
                      dict(options or {})) for i in range(n)]
    stage = [0] * n
    current: list[object | None] = [None] * n
    instances: list[list[object]] = [[] for _ in range(n)]
    logs = [RobotLog() for _ in range(n)]
    inbox: list[list] = [[] for _ in range(n)]
    goals: list[tuple[float, float] | None] = [None] * n
    stage_poses: dict[str, np.ndarray] = {}
    recorder = None
    if replay is not None:
        from rmr.sim.replay import Recorder
        recorder = Recorder(scenario, every=6)
        recorder.rec.names = [f"r{i + 1}" for i in range(n)]
        recorder.natives = lambda: ((i, c) for i, c in enumerate(current) if c is not None)

    def label(k: int) -> str:
        name, args = plan[k]
        return f"{k}:{name}{tuple(args)}"

    def start(i: int) -> None:
        if stage[i] < len(plan):
            name, args = plan[stage[i]]
            try:
                current[i] = natives[name](tuple(args), envs[i])
            except (ValueError, TypeError) as e:
                logs[i].failed = f"{name}: {e}"
                current[i] = None
                return
            instances[i].append(current[i])
            logs[i].running = name
        else:
            current[i] = None
            logs[i].running = ""

    for i in range(n):
        start(i)
    control_period = 1.0 / body.control_rate
    next_control = 0.0
    closest = math.inf
    v = np.zeros(n)
    w = np.zeros(n)
    while world.time < until - 1e-9:
        if world.time + 1e-9 >= next_control:
            next_control += control_period
            now = world.time
            readings = world.sense()
            for d in pool.deliver(now, world.pose[:, :2]):
                inbox[d.receiver].append((names[d.message.src], d.message.payload))
            velocity = [None] * n
            for i in range(n):
                native_i = current[i]
                if native_i is None:
                    inbox[i].clear()
                    continue
                io = RobotIO(now, tuple(float(c) for c in readings.pose[i]),
                             [(names[j], x, y) for j, x, y in readings.neighbour_positions(i)],
                             readings.obstacles(i), inbox[i])
                inbox[i] = []
                result = native_i.tick(io)
                for dst, payload, size in io.outbox:
                    pool.send(now, i, None if dst is None else index[dst], payload, size)
                    if recorder is not None:
                        recorder.message(now, now + 0.05, i, -1 if dst is None else index[dst])
                if result == RUNNING:
                    velocity[i] = io.velocity
                    if io.velocity is None and io.goal is not None:
                        g = (float(io.goal[0]), float(io.goal[1]))
                        if goals[i] is None or math.dist(goals[i], g) > 0.01 or not nav.active[i]:
                            nav.goto(i, g)
                            goals[i] = g
                    else:
                        goals[i] = None
                        nav.stop(i)
                    continue
                goals[i] = None
                nav.stop(i)
                if result == DONE:
                    logs[i].done.append((plan[stage[i]][0], now))
                    k = stage[i]
                    stage[i] += 1
                    if all(s > k for s in stage):
                        stage_poses[label(k)] = world.true_poses()
                    start(i)
                elif result == FAILED:
                    logs[i].failed = f"{plan[stage[i]][0]}: {io.reason or 'failed'}"
                    current[i] = None
            nv, nw = nav.control(readings, control_period)
            for i in range(n):
                if velocity[i] is not None:
                    nv[i], nw[i] = velocity[i]
                elif not nav.active[i]:
                    nv[i], nw[i] = 0.0, 0.0
            v, w = nv, nw
            world.command(v, w)
            if all(c is None for c in current):
                break
        world.step()
        xy = world.pose[:, :2]
        diff = xy[:, None, :] - xy[None, :, :]
        d = np.hypot(diff[..., 0], diff[..., 1])
        np.fill_diagonal(d, math.inf)
        closest = min(closest, float(d.min()))
        if recorder is not None and world.steps % recorder.every == 0:
            recorder.sample(world.time, world.true_poses())
    failures = [f"{names[i]}: {logs[i].failed}" for i in range(n) if logs[i].failed]
    failures += [f"{names[i]}: still running {logs[i].running} at {world.time:.1f} s"
                 for i in range(n) if current[i] is not None]
    result = NativeRun(n, world.time, not failures and all(s == len(plan) for s in stage),
                       failures, world.true_poses(), closest, world.contacts_robot,
                       pool.stats.sent, pool.stats.bytes, pool.stats.lost, logs, stage_poses,
                       instances)
    if recorder is not None:
        from rmr.sim.replay import write_replay
        quality = circle_quality(result.poses, body.radius)
        result.replay = write_replay(replay, recorder.recording(
            robots=n, seconds=round(world.time, 2), finished=result.finished,
            closest=round(closest, 4), contacts=world.contacts_robot,
            messages=pool.stats.sent, **{k: (round(v, 4) if isinstance(v, float) else v)
                                         for k, v in quality.items()}))
    return result


# ---------------------------------------------------------------- referee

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
