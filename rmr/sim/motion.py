"""Motion: what a `moveto` action does on a simulated robot.

`Navigator` holds each robot's planned path (planning.py), follows it
waypoint by waypoint and turns the next waypoint into wheel commands
through the avoidance controller (avoidance.py). It replans on events,
not every tick: when a robot has been pushed off its path by detours.

`Simulation` is the loop a host runs: physics at the world's rate (60 Hz),
sensing and control at the profile's control rate.
"""

from __future__ import annotations

import math

import numpy as np

from rmr.sim.avoidance import Avoidance, AvoidanceParams
from rmr.sim.planning import (Grid, PathPlan, direct_or_plan, follower_plan, plan_path,
                              polyline_length)
from rmr.sim.world import SensorReadings, World


class Navigator:
    def __init__(self, world: World, grid: Grid | None, params: AvoidanceParams = AvoidanceParams(),
                 *, seed: int = 0, arrive_tol: float = 0.02, waypoint_tol: float = 0.05,
                 replan_dist: float = 0.15, stall_time: float = 3.0):
        self.world = world
        self.grid = grid
        n = world.n
        self.avoidance = Avoidance(n, world.radius, world.max_speed, world.max_turn_rate,
                                   params, seed, world.scenario.body.control_rate)
        self.arrive_tol = arrive_tol
        self.waypoint_tol = waypoint_tol
        self.replan_dist = replan_dist
        self.plans: list[PathPlan | None] = [None] * n
        self.next_wp = np.zeros(n, dtype=np.int64)
        self.n_wp = np.zeros(n, dtype=np.int64)
        self.target = np.zeros((n, 2))         # the waypoint steered to
        self.from_pt = np.zeros((n, 2))        # start of the current path segment
        self.final = np.zeros((n, 2))
        self.active = np.zeros(n, dtype=bool)
        self.arrived_at = np.full(n, math.nan)
        self.replans = 0
        self.stall_time = stall_time
        self.best_left = np.full(n, np.inf)     # closest approach to the final target so far
        self.progress_at = np.zeros(n)          # when best_left last improved by 2 cm
        self.rng = np.random.default_rng(seed + 1)
        self.events: list[tuple[float, int, str]] = []   # (time, robot, "arrived" | "unreachable")

    def _start(self, i: int, plan: PathPlan) -> PathPlan:
        self.plans[i] = plan
        if not plan.found:
            self.active[i] = False
            self.events.append((self.world.time, i, "unreachable"))
            return plan
        self.next_wp[i] = 1 if len(plan.waypoints) > 1 else 0
        self.n_wp[i] = len(plan.waypoints)
        self.from_pt[i] = plan.waypoints[0]
        self.target[i] = plan.waypoints[self.next_wp[i]]
        self.final[i] = plan.waypoints[-1]
        self.active[i] = True
        self.arrived_at[i] = math.nan
        self.best_left[i] = math.dist(plan.waypoints[0], plan.waypoints[-1])
        self.progress_at[i] = self.world.time
        return plan

    def goto(self, i: int, target, start=None) -> PathPlan:
        """Plan robot i's path to target (A* on the grid, or a straight line
        when there is no grid) and start following it."""
        start = tuple(self.world.pose[i, :2]) if start is None else start
        target = (float(target[0]), float(target[1]))
        if self.grid is None:
            plan = PathPlan(True, (start, target), (), math.dist(start, target))
        else:
            plan = direct_or_plan(self.grid, start, target)
        return self._start(i, plan)

    def follow(self, i: int, leader: PathPlan, target) -> PathPlan:
        """Follower: reuse the leader's grid path (§3.4.4)."""
        start = tuple(self.world.pose[i, :2])
        return self._start(i, follower_plan(self.grid, leader, start, tuple(target)))

    def stop(self, i: int) -> None:
        self.active[i] = False

    def control(self, r: SensorReadings, dt: float):
        pos = r.pose[:, :2]
        act = self.active
        # waypoint reached -> next one (few robots per tick: plain Python)
        d = np.hypot(*(self.target - pos).T)
        last = self.next_wp >= self.n_wp - 1
        for i in np.nonzero(act & ~last & (d < self.waypoint_tol))[0]:
            wps = self.plans[i].waypoints
            self.from_pt[i] = self.target[i]
            self.next_wp[i] += 1
            self.target[i] = wps[self.next_wp[i]]
        dfinal = np.hypot(*(self.final - pos).T)
        for i in np.nonzero(act & (dfinal < self.arrive_tol))[0]:
            self.active[i] = False
            self.arrived_at[i] = r.time
            self.events.append((r.time, int(i), "arrived"))
        act = self.active
        # event: pushed off the path by detours -> replan from here
        if self.grid is not None and act.any():
            a, b = self.from_pt, self.target
            ab = b - a
            l2 = np.maximum((ab * ab).sum(axis=1), 1e-12)
            t = np.clip(((pos - a) * ab).sum(axis=1) / l2, 0, 1)
            off = np.hypot(*(pos - (a + t[:, None] * ab)).T)
            for i in np.nonzero(act & (off > self.replan_dist))[0]:
                self.replans += 1
                self.goto(int(i), tuple(self.final[i]), start=tuple(pos[i]))
        # event: no progress for stall_time -> replan around the neighbours
        # the robot senses (a parked robot or a standoff on the path)
        better = dfinal < self.best_left - 0.02
        self.best_left[better] = dfinal[better]
        self.progress_at[better] = r.time
        if self.grid is not None:
            for i in np.nonzero(act & (r.time - self.progress_at > self.stall_time))[0]:
                self._replan_around(int(i), r)
        cap = np.maximum(0.02, 1.5 * dfinal)
        return self.avoidance.control(r, self.target, self.active, cap, dt)

    def _replan_around(self, i: int, r: SensorReadings) -> None:
        g = self.grid
        blocked = g.blocked.copy()
        keep_out = 2 * self.world.radius + 0.02
        cx = (np.arange(g.nx) + 0.5) * g.cell_w
        cy = (np.arange(g.ny) + 0.5) * g.cell_h
        for _, x, y in r.neighbour_positions(i):
            near_x = np.abs(cx - x) < keep_out
            near_y = np.abs(cy - y) < keep_out
            if near_x.any() and near_y.any():
                sub = (cx[near_x][None, :] - x) ** 2 + (cy[near_y][:, None] - y) ** 2 < keep_out ** 2
                blocked[np.ix_(near_y, near_x)] |= sub
        start, final = tuple(r.pose[i, :2]), tuple(self.final[i])
        # the robot's own neighbourhood stays as free as it was: a close
        # neighbour must not wall in the start of the plan
        sx, sy = g.cell_of(start)
        ys, xs = slice(max(0, sy - 1), sy + 2), slice(max(0, sx - 1), sx + 2)
        blocked[ys, xs] = g.blocked[ys, xs]
        plan = plan_path(Grid(blocked, g.cell_w, g.cell_h), start, final)
        self.replans += 1
        if plan.found:
            self._start(i, plan)
        # either way, wait a while before the next stall replan
        self.progress_at[i] = r.time + self.rng.uniform(0.0, 1.0)

    def remaining(self, i: int) -> float:
        p = self.plans[i]
        if p is None or not p.found:
            return math.inf
        pts = [tuple(self.world.pose[i, :2])] + list(p.waypoints[self.next_wp[i]:])
        return polyline_length(pts)


class Simulation:
    """Physics at the world's rate; sensing and control at the control rate."""

    def __init__(self, world: World, navigator: Navigator, recorder=None):
        self.world = world
        self.navigator = navigator
        self.recorder = recorder
        self.control_period = 1.0 / world.scenario.body.control_rate
        self._next_control = 0.0
        self.readings: SensorReadings | None = None
        self.after_control = None       # (sim, v, w) -> (v, w): a host's own commands

    def step(self) -> None:
        w = self.world
        if w.time + 1e-9 >= self._next_control:
            self.readings = w.sense()
            v, om = self.navigator.control(self.readings, self.control_period)
            if self.after_control is not None:
                v, om = self.after_control(self, v, om)
            w.command(v, om)
            self._next_control += self.control_period
        w.step()
        if self.recorder is not None:
            self.recorder.frame(self)

    def run(self, until: float, stop_when=None) -> None:
        while self.world.time < until - 1e-9:
            self.step()
            if stop_when is not None and stop_when(self):
                break
