"""The native actions running on the robots (natives.py's contract).

One place builds each tick's `RobotIO` from the robot's own sensing, in
the arena frame (its sensed pose composed with the relative readings of
its neighbours and of the obstacles), ticks the natives, puts what they
send on the radio, turns their exceptions into E405 failures and their
motion requests into navigator plans or direct commands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from rmr.sim.motion import Navigator
from rmr.sim.natives import DONE, FAILED, NativeEnv, Outcomes, RobotIO, native_fault
from rmr.sim.planning import Grid, direct_or_plan
from rmr.sim.radio import MessagePool
from rmr.sim.scenario import Scenario
from rmr.sim.sensing import SensorReadings


@dataclass
class Running:
    """A native action in progress at one robot."""
    pred: int
    args: tuple
    name: str
    impl: Any
    inbox: list = field(default_factory=list)


class NativeRunner:
    def __init__(self, sc: Scenario, names: list[str], natives: dict, pool: MessagePool,
                 nav: Navigator, grid: Grid, seed: int, outcomes: Outcomes) -> None:
        self.sc = sc
        self.names = names
        self.index = {rid: i for i, rid in enumerate(names)}
        self.natives = natives
        self.pool = pool
        self.nav = nav
        self.grid = grid
        self.seed = seed
        self.outcomes = outcomes
        self.running: dict[int, list[Running]] = {}

    def start(self, i: int, pred: int, args: tuple, name: str) -> None:
        sc = self.sc
        body = sc.body
        settings = sc.actions.get(name)
        env = NativeEnv(self.names[i], i, body.radius, body.max_speed, body.control_rate,
                        sc.radio.range, sc.sensing.range,
                        (self.seed * 1_000_003 + i) & 0x7FFFFFFF,
                        {name: dict(settings)} if settings else {},
                        map_clearance=sc.clearance, map_bounds=(0.0, 0.0, sc.width, sc.height))
        try:
            impl = self.natives[name](args, env)
        except Exception as e:          # a native that cannot start fails its action
            self.outcomes.fail(i, pred, args, native_fault(name, e))
            return
        self.running.setdefault(i, []).append(Running(pred, args, name, impl))

    def heard(self, i: int, src: int, name: str, payload) -> None:
        for run in self.running.get(i, ()):
            if run.name == name:
                run.inbox.append((self.names[src], payload))
                break

    def tick(self, now: float, r: SensorReadings) -> dict:
        """Tick every running native; returns {robot: (v, omega)} for the
        natives that drive their robot directly."""
        overrides = {}
        nav = self.nav
        for i in sorted(self.running):
            runs = self.running[i]
            x, y, th = (float(v) for v in r.pose[i])
            neighbours = [(self.names[j], float(px), float(py))
                          for j, px, py in r.neighbour_positions(i)]
            c, s = math.cos(th), math.sin(th)
            obstacles = [(x + f * c - l * s, y + f * s + l * c) for f, l in r.obstacles(i)]
            for run in list(runs):
                io = RobotIO(now, (x, y, th), neighbours, obstacles, run.inbox)
                run.inbox = []
                try:
                    status = run.impl.tick(io)
                except Exception as e:
                    status, io.reason = FAILED, native_fault(run.name, e)
                    io.velocity, io.goal = (0.0, 0.0), None
                for dst, payload, size in io.outbox:
                    j = None if dst is None else self.index.get(dst)
                    if dst is not None and j is None:
                        continue
                    self.pool.send(now, i, j, ("native", run.name, payload), max(1, int(size)))
                if io.velocity is not None:
                    nav.stop(i)
                    overrides[i] = (float(io.velocity[0]), float(io.velocity[1]))
                elif io.goal is not None:
                    g = (float(io.goal[0]), float(io.goal[1]))
                    here = (x, y)
                    moved_goal = math.dist(g, tuple(nav.final[i])) > 0.01
                    if (nav.active[i] and moved_goal) or \
                            (not nav.active[i] and (moved_goal or math.dist(g, here) > 0.03)):
                        nav.start(i, direct_or_plan(self.grid, here, g))
                else:
                    nav.stop(i)
                if status in (DONE, FAILED):
                    runs.remove(run)
                    nav.stop(i)
                    if status == DONE:
                        self.outcomes.done(i, run.pred, run.args)
                    else:
                        self.outcomes.fail(i, run.pred, run.args, io.reason or "the native failed")
            if not runs:
                self.running.pop(i, None)
        return overrides
