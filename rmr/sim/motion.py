"""Motion: what a `moveto` action does on a simulated robot.

`Navigator` holds each robot's planned path (planning.py), follows it
waypoint by waypoint and turns the next waypoint into wheel commands
through the avoidance controller (avoidance.py). It replans on events,
not every tick: when a robot has been pushed off its path by detours, and
when it has stalled in front of a waypoint a neighbour stands on. A robot
that has arrived stays parked, and gives way (`GiveWay`): it steps aside
for a neighbour pressing to get past it, then returns.

A robot-side part: the navigator is given the robots' bodies (`Body`),
the map's planning grid and each control tick's `SensorReadings`, never
the world; it plans, follows and checks arrival from the sensed poses
(`pose`, the last sweep's). The loop that steps a world and a navigator
together is rmr/sim/loop.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rmr.sim import _kernels
from rmr.sim.avoidance import Avoidance, AvoidanceParams
from rmr.sim.planning import (Grid, PathPlan, direct_or_plan, follower_plan, plan_path,
                              polyline_length, segment_free)
from rmr.sim.sensing import SensorReadings


# states of a robot that has arrived (Navigator.park)
NOT_PARKED, PARKED, ASIDE, HOLDING, RETURNING = 0, 1, 2, 3, 4


@dataclass(frozen=True, slots=True)
class GiveWay:
    """A parked robot steps aside for a neighbour that is trying to get
    past it, then returns to the point it parked at. All of it from the
    parked robot's own sensing: a neighbour whose centre stays within
    `close` of its own while moving (its distance changes by `agitation`
    in all) for `press_time` seconds."""
    enabled: bool = True
    close_gap: float = 0.05       # m beyond 2R: "close"
    press_time: float = 1.0       # s of a close neighbour before giving way
    agitation: float = 0.02       # m the close neighbour's distance must change meanwhile
    step: float = 0.30            # m, how far the parked robot steps aside at most
    aside_time: float = 3.0       # s to get there at most
    hold: float = 3.0             # s it waits aside at least ...
    hold_max: float = 6.0         # ... and at most, before it returns even if home is taken
    return_time: float = 10.0     # s to get home before it holds and tries again
    drift: float = 0.05           # m a parked robot may be pushed off home before it drives back


@dataclass(frozen=True, slots=True)
class Body:
    """What a robot knows of its own body (the profile), fleet-wide."""
    n: int
    radius: float
    max_speed: float
    max_turn_rate: float
    control_rate: float

    @staticmethod
    def of(world) -> "Body":
        b = world.scenario.body
        return Body(world.n, world.radius, world.max_speed, world.max_turn_rate,
                    b.control_rate)


class Navigator:
    """moveto's motion for a whole fleet. `body` is a `Body` (or a world, of
    which only its bodies and the poses it places the robots at are read:
    a robot knows where it starts); after that a robot's pose is what it
    senses (`observe`)."""

    def __init__(self, body, grid: Grid | None, params: AvoidanceParams = AvoidanceParams(),
                 *, seed: int = 0, arrive_tol: float = 0.02, waypoint_tol: float = 0.05,
                 replan_dist: float = 0.15, stall_time: float = 3.0,
                 give_way: GiveWay = GiveWay(), memory: float = 0.0,
                 around_range: float = 0.3, detour_factor: float = math.inf):
        if not isinstance(body, Body):              # a world: its bodies and start poses
            start = np.array(body.pose, dtype=float)
            body = Body.of(body)
        else:
            start = np.zeros((body.n, 3))
        self.body = body
        self.radius = body.radius
        self.grid = grid
        n = self.n_robots = body.n
        # each robot's own pose estimate: its last sensed pose (observe)
        self.pose = start
        self.now = 0.0                          # the robots' clock, s
        self.avoidance = Avoidance(n, body.radius, body.max_speed, body.max_turn_rate,
                                   params, seed, body.control_rate)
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
        # replans within `memory` s of a stall replan keep planning around
        # the neighbours the robot senses
        self.memory = memory
        self.around_range = around_range
        self.detour_factor = detour_factor
        self.around_until = np.full(n, -math.inf)
        # giving way (GiveWay): the state of each robot that has arrived
        self.gw = give_way
        self.park = np.zeros(n, dtype=np.int8)
        self.home = np.zeros((n, 2))            # where it parked
        self.park_goal = np.zeros((n, 2))       # where it steps aside to
        self.park_until = np.zeros(n)
        self.hold_until = np.zeros(n)
        self.press_t = np.zeros(n)
        self.press_agit = np.zeros(n)
        self.last_near = np.full(n, np.inf)
        self.give_ways = 0
        # where a parked robot must stay while giving way (the area its
        # moveto went to; a map the robot has, not the world's state): None, anywhere
        self.keep_in: list = [None] * n

    def _start(self, i: int, plan: PathPlan) -> PathPlan:
        self.plans[i] = plan
        if not plan.found:
            self.active[i] = False
            self.events.append((self.now, i, "unreachable"))
            return plan
        self.next_wp[i] = 1 if len(plan.waypoints) > 1 else 0
        self.n_wp[i] = len(plan.waypoints)
        self.from_pt[i] = plan.waypoints[0]
        self.target[i] = plan.waypoints[self.next_wp[i]]
        self.final[i] = plan.waypoints[-1]
        self.active[i] = True
        self.park[i] = NOT_PARKED
        self.arrived_at[i] = math.nan
        self.best_left[i] = math.dist(plan.waypoints[0], plan.waypoints[-1])
        self.progress_at[i] = self.now
        return plan

    def observe(self, r: SensorReadings) -> None:
        """A sensing sweep: the robots' pose estimates and clock."""
        self.pose = r.pose
        self.now = float(r.time)

    def start(self, i: int, plan: PathPlan) -> PathPlan:
        """Follow a plan made elsewhere (moveto's, a native's goal)."""
        return self._start(i, plan)

    def goto(self, i: int, target, start=None) -> PathPlan:
        """Plan robot i's path to target (A* on the grid, or a straight line
        when there is no grid) and start following it."""
        start = tuple(self.pose[i, :2].tolist()) if start is None else start
        target = (float(target[0]), float(target[1]))
        if self.grid is None:
            plan = PathPlan(True, (start, target), (), math.dist(start, target))
        else:
            plan = direct_or_plan(self.grid, start, target)
        return self._start(i, plan)

    def follow(self, i: int, leader: PathPlan, target) -> PathPlan:
        """Follower: reuse the leader's grid path (§3.4.4)."""
        start = tuple(self.pose[i, :2].tolist())
        return self._start(i, follower_plan(self.grid, leader, start, tuple(target)))

    def stop(self, i: int) -> None:
        self.active[i] = False
        self.park[i] = NOT_PARKED

    def parked_busy(self) -> bool:
        """Some parked robot is stepping aside, waiting aside or returning."""
        return bool((self.park >= ASIDE).any())

    def control(self, r: SensorReadings, dt: float):
        self.observe(r)
        pos = r.pose[:, :2]
        # the per-robot tests in one compiled pass (_kernels.navigate), then
        # plain Python for the few robots with an event this tick
        last = self.next_wp >= self.n_wp - 1
        code, cap = _kernels.navigate(pos, self.target, self.from_pt, self.final, self.active,
                                      last, self.best_left, self.progress_at, float(r.time),
                                      self.waypoint_tol, self.arrive_tol, self.replan_dist,
                                      self.grid is not None)
        events = np.nonzero(code)[0]
        for i in events[code[events] == 1]:          # waypoint reached -> next one
            wps = self.plans[i].waypoints
            self.from_pt[i] = self.target[i]
            self.next_wp[i] += 1
            self.target[i] = wps[self.next_wp[i]]
        for i in events[code[events] == 2]:          # arrived: parked there
            self.active[i] = False
            self.arrived_at[i] = r.time
            self.events.append((r.time, int(i), "arrived"))
            self._park(int(i), self.final[i])
        # event: pushed off the path by detours -> replan from here
        for i in events[code[events] == 3]:
            if r.time < self.around_until[i]:
                self._replan_around(int(i), r)
                continue
            self.replans += 1
            self.goto(int(i), tuple(self.final[i]), start=tuple(pos[i]))
        # event: no progress for stall_time -> replan around the neighbours
        # the robot senses (off by default: see docs/simulation.md)
        if self.grid is not None and math.isfinite(self.stall_time):
            for i in np.nonzero(self.active & (r.time - self.progress_at > self.stall_time))[0]:
                if self._waypoint_taken(int(i), r):
                    self._skip_waypoint(int(i), r)
                self.progress_at[i] = r.time
        if not self.gw.enabled or not self.park.any():
            return self.avoidance.control(r, self.target, self.active, cap, dt)
        target, drive = self._give_way(r, dt)
        if drive is None:
            return self.avoidance.control(r, self.target, self.active, cap, dt)
        cap[drive] = np.maximum(0.02, 1.5 * np.hypot(*(target[drive] - pos[drive]).T))
        return self.avoidance.control(r, target, self.active | drive, cap, dt)

    # ------------------------------------------------------------ giving way

    def _park(self, i: int, at) -> None:
        self.park[i] = PARKED
        self.home[i] = at
        self.press_t[i] = 0.0
        self.press_agit[i] = 0.0
        self.last_near[i] = np.inf

    def _give_way(self, r: SensorReadings, dt: float):
        """Parked robots: step aside for a neighbour pressing to get past,
        wait, return. Returns (targets, robots driving) for the avoidance
        controller; (None, None) when no parked robot drives."""
        gw, R, now = self.gw, self.radius, r.time
        n = self.n_robots
        park = self.park
        pos = r.pose[:, :2]
        # parked but pushed off its home (by contact): drive back, so a robot
        # that arrived in an area stays in it (its location fact stays true)
        rows = np.nonzero(park == PARKED)[0]
        if len(rows):
            off = np.hypot(*(self.home[rows] - pos[rows]).T) > gw.drift
            for i in rows[off]:
                park[i] = RETURNING
                self.park_goal[i] = self.home[i]
                self.park_until[i] = now + gw.return_time
        # parked, or holding aside: a neighbour pressing again moves it on
        parked = (park == PARKED) | (park == HOLDING)
        if parked.any():
            trigger = _kernels.press(parked, r.nb_robot, r.nb_fwd, r.nb_left, self.last_near,
                                     self.press_t, self.press_agit, dt, 2 * R + gw.close_gap,
                                     gw.press_time, gw.agitation)
            for i in np.nonzero(trigger)[0]:
                self._step_aside(int(i), r)
        # stepping aside: until there, or out of time
        rows = np.nonzero(park == ASIDE)[0]
        if len(rows):
            there = np.hypot(*(self.park_goal[rows] - pos[rows]).T) < 0.03
            for i in rows[there | (now >= self.park_until[rows])]:
                park[i] = HOLDING
                self.hold_until[i] = now + gw.hold
                self.park_until[i] = now + gw.hold_max
        # holding aside: return once home is clear (or after hold_max)
        for i in np.nonzero((park == HOLDING) & (now >= self.hold_until))[0]:
            hx, hy = self.home[i]
            clear = all(math.hypot(x - hx, y - hy) > 2 * R + 0.01
                        for _, x, y in r.neighbour_positions(int(i)))
            if clear or now >= self.park_until[i]:
                park[i] = RETURNING
                self.park_goal[i] = self.home[i]
                self.park_until[i] = now + gw.return_time
        # returning: parked again at home; held up too long: wait and retry
        rows = np.nonzero(park == RETURNING)[0]
        if len(rows):
            home = np.hypot(*(self.home[rows] - pos[rows]).T) < self.arrive_tol
            for i in rows[home]:
                self._park(int(i), self.home[i])
            for i in rows[~home & (now >= self.park_until[rows])]:
                park[i] = HOLDING
                self.hold_until[i] = now + gw.hold
                self.park_until[i] = now + gw.hold_max
        drive = (park == ASIDE) | (park == RETURNING)
        if not drive.any():
            return None, None
        target = self.target.copy()
        target[drive] = self.park_goal[drive]
        return target, drive

    def _step_aside(self, i: int, r: SensorReadings) -> None:
        """Robot i steps aside from the close neighbours pressing on it:
        sideways rather than straight away (the one pressing most likely
        wants to go where i stands), towards free space, right first."""
        gw, R = self.gw, self.radius
        sel = r.nb_robot == i
        f, l = r.nb_fwd[sel], r.nb_left[sel]
        d = np.hypot(f, l)
        c = d < 2 * R + gw.close_gap + 0.02
        away = math.atan2(-float((l[c] / d[c]).sum()), -float((f[c] / d[c]).sum()))
        offs = np.radians(np.arange(-120.0, 121.0, 15.0))
        rel = (away + offs)[None, :]
        free = self.avoidance.free_distance(r, np.array([i]), rel, gw.step + 0.05)[0]
        score = np.minimum(free, gw.step) * (0.4 + 0.6 * np.abs(np.sin(offs))) + 0.005 * (offs < 0)
        dists = np.minimum(free - 0.01, gw.step)
        x, y, th = r.pose[i]
        inside = self.keep_in[i]
        if inside is not None:               # never step out of the area it was sent to
            for k in range(len(offs)):
                a = th + float(rel[0, k])
                if not inside(x + dists[k] * math.cos(a), y + dists[k] * math.sin(a)):
                    score[k] = -np.inf
        k = int(np.argmax(score))
        self.press_t[i] = 0.0
        self.press_agit[i] = 0.0
        dist = float(dists[k])
        if dist < 0.04 or not np.isfinite(score[k]):
            return                          # nowhere to go: stay, try again later
        a = th + float(rel[0, k])
        self.park[i] = ASIDE
        self.park_goal[i] = (x + dist * math.cos(a), y + dist * math.sin(a))
        self.park_until[i] = r.time + gw.aside_time
        self.give_ways += 1

    def _waypoint_taken(self, i: int, r: SensorReadings) -> bool:
        """A sensed neighbour stands on the waypoint robot i steers to (a
        robot parked or waiting there): the plan must go round it."""
        if self.next_wp[i] >= self.n_wp[i] - 1:
            return False                  # the goal itself: wait (or it gives way)
        tx, ty = self.target[i]
        keep = 2 * self.radius + 0.02
        return any(math.hypot(x - tx, y - ty) < keep for _, x, y in r.neighbour_positions(i))

    def _skip_waypoint(self, i: int, r: SensorReadings) -> None:
        """Steer past a taken waypoint: straight to the next one when the way
        there is free of obstacles, else plan around the neighbours."""
        wps = self.plans[i].waypoints
        nxt = wps[self.next_wp[i] + 1]
        if segment_free(self.grid, tuple(r.pose[i, :2]), nxt):
            self.from_pt[i] = r.pose[i, :2]
            self.next_wp[i] += 1
            self.target[i] = nxt
            self.replans += 1
        else:
            self._replan_around(i, r)

    def _replan_around(self, i: int, r: SensorReadings) -> None:
        g = self.grid
        blocked = g.blocked.copy()
        keep_out = 2 * self.radius + 0.02
        cx = (np.arange(g.nx) + 0.5) * g.cell_w
        cy = (np.arange(g.ny) + 0.5) * g.cell_h
        px, py = r.pose[i, 0], r.pose[i, 1]
        for _, x, y in r.neighbour_positions(i):
            if math.hypot(x - px, y - py) > self.around_range:
                continue                  # only the neighbours that hem it in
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
        self.around_until[i] = r.time + self.memory
        if plan.found and plan.cost > self.detour_factor * self.remaining(i) + 0.3:
            plan = PathPlan(False)        # a long way round: better wait for the way to clear
        if plan.found:
            self._start(i, plan)
        # either way, wait a while before the next stall replan
        self.progress_at[i] = r.time + self.rng.uniform(0.0, 1.0)

    def remaining(self, i: int) -> float:
        p = self.plans[i]
        if p is None or not p.found:
            return math.inf
        pts = [tuple(self.pose[i, :2].tolist())] + list(p.waypoints[self.next_wp[i]:])
        return polyline_length(pts)
