"""`moveto(R, A)`, robot-side, driven for the whole fleet at once.

A's parking slot (parking.py: a free point inside A, distinct per robot), a
path (A*, or the straight line when it is free), field-of-view avoidance
(motion.Navigator). Every decision starts from the robot's own sensed pose
(the navigator's `pose`), never the world's.

Exclusive areas (thesis §3.4.3, Fig. 3.7): a `moveto` whose path enters
one waits where it starts, turned to face the area, until its robot holds
the grant of its scheduler agent (deadlines.py), and releases it once it
is out of the area again. The first robot through plans the path; it
broadcasts it and the others reuse it (§3.4.4): they join it at its
nearest visible cell, follow it through the area and plan only from its
end to their own slot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rmr.sim.deadlines import Deadlines, agent_busy
from rmr.sim.motion import Navigator
from rmr.sim.natives import Outcomes
from rmr.sim.planning import Grid, PathPlan, direct_or_plan, plan_path, polyline_length, segment_free
from rmr.sim.radio import MessagePool
from rmr.sim.scenario import Scenario


@dataclass
class Move:
    pred: int
    args: tuple
    area: str
    target: tuple[float, float]
    gate: str | None                 # the exclusive area its path goes through
    phase: str                       # "waiting" (for the grant) or "driving"
    face: float = 0.0                # heading to turn to while waiting
    inside: bool = False             # has entered the gate area
    anywhere: bool = False           # no free slot: done anywhere inside the area


class MoveTo:
    """The moveto actions in progress, one per robot at most."""

    def __init__(self, sc: Scenario, grid: Grid, nav: Navigator, parking, deadlines: Deadlines,
                 pool: MessagePool, outcomes: Outcomes) -> None:
        self.sc = sc                      # the map: arena, obstacles, areas
        self.grid = grid
        self.nav = nav
        self.parking = parking
        self.deadlines = deadlines
        self.pool = pool
        self.outcomes = outcomes
        self.exclusive = [a for a in sc.areas.values() if a.exclusive]
        self.moves: dict[int, Move] = {}
        self.special: set[int] = set()    # moves checked every control tick (gated, anywhere)
        self.known_paths: list[dict] = [{} for _ in range(nav.n_robots)]   # gate -> cells
        self.gate_entries: list[tuple[float, int, str]] = []   # (t, robot, area)
        self._nav_seen = 0

    def _here(self, i: int) -> tuple[float, float]:
        return float(self.nav.pose[i, 0]), float(self.nav.pose[i, 1])

    def _fail(self, i: int, m: Move, reason: str, now: float) -> None:
        self.moves.pop(i, None)
        self.parking.release(i, now)
        if m.gate is not None:
            self.deadlines.agents[i].finish(now)
        self.outcomes.fail(i, m.pred, m.args, reason)

    def gate_of(self, points, start) -> str | None:
        """The first exclusive area the polyline enters (not one it starts in)."""
        if not self.exclusive:
            return None
        inside0 = {a.name for a in self.exclusive if a.contains(*start)}
        for (ax, ay), (bx, by) in zip(points, points[1:]):
            steps = max(1, int(math.hypot(bx - ax, by - ay) / 0.02))
            for s in range(steps + 1):
                t = s / steps
                x, y = ax + t * (bx - ax), ay + t * (by - ay)
                for a in self.exclusive:
                    if a.name not in inside0 and a.contains(x, y):
                        return a.name
        return None

    def start(self, i: int, pred: int, args: tuple, now: float) -> None:
        area = args[1]
        sc = self.sc
        if area not in sc.areas:
            self.outcomes.fail(i, pred, args, f"area {area} is not in the scenario")
            return
        nav = self.nav
        nav.keep_in[i] = None
        pos = self._here(i)
        a = sc.areas[area]
        gate = None
        if self.exclusive:
            probe = direct_or_plan(self.grid, pos, a.anchor())
            gate = self.gate_of(probe.waypoints, pos) if probe.found else None
        if gate == area:
            gate = None if not a.exclusive else gate
        if gate is None:
            target = self.parking.claim(area, i, pos, now)
        else:                             # claimed when granted: in the order of passage
            self.parking.release(i, now)
            target = a.anchor()
        move = Move(pred, args, area, target or a.anchor(), gate, "driving",
                    anywhere=target is None)
        self.moves[i] = move
        if gate is not None or move.anywhere:
            self.special.add(i)
        if gate is None:
            self._drive(i, move, now)
            return
        gx, gy = sc.areas[gate].anchor()
        move.phase = "waiting"
        move.face = math.atan2(gy - pos[1], gx - pos[0])
        nav.stop(i)
        agent = self.deadlines.agents[i]
        if not (agent.granted or agent_busy(agent)):
            self.deadlines.ask_for_area(i, gate, now)

    def _drive(self, i: int, move: Move, now: float) -> None:
        pos = self._here(i)
        if move.gate is not None:
            slot = self.parking.claim(move.area, i, pos, now,
                                      away_from=self.sc.areas[move.gate].anchor())
            move.target, move.anywhere = slot or self.sc.areas[move.area].anchor(), slot is None
        if move.gate is None:
            plan = direct_or_plan(self.grid, pos, move.target)
        else:
            shared = self.known_paths[i].get(move.gate)
            if shared is None:
                plan = plan_path(self.grid, pos, move.target)
                if plan.found:
                    cells = self._shared_cells(plan, move.gate)
                    self.known_paths[i][move.gate] = cells
                    # the leader of the passage shares its path (u16 cells)
                    self.pool.send(now, i, None, ("path", move.gate, cells), 4 + 4 * len(cells))
            else:
                plan = self._join(pos, shared, move.target)
            self.gate_entries.append((now, i, move.gate))
        if not plan.found:
            self._fail(i, move, plan.reason or "no path", now)
            return
        move.phase = "driving"
        self.nav.start(i, plan)

    def retarget(self, i: int, target, now: float) -> None:
        """Robot i gave its slot up to a claim that ranks first: drive to its
        new one (None: the area is full; then anywhere inside it) from where
        it senses it is. A robot following a shared path through a gate
        keeps the path and changes only its end."""
        m = self.moves.get(i)
        if m is None or m.phase != "driving":
            return
        if target is None:
            m.anywhere = True
            self.special.add(i)
            target = self.sc.areas[m.area].anchor()
        m.target = target
        nav = self.nav
        plan = nav.plans[i]
        if m.gate is not None and plan is not None and plan.found:
            # the shared path up to its last waypoint, then the new slot
            wps = list(plan.waypoints[nav.next_wp[i]:-1])
            start = wps[-1] if wps else self._here(i)
            tail = direct_or_plan(self.grid, start, target)
            if tail.found:
                pts = [self._here(i)] + wps + list(tail.waypoints[1:])
                nav.start(i, PathPlan(True, tuple(pts), plan.cells, polyline_length(pts)))
                return
        plan = direct_or_plan(self.grid, self._here(i), target)
        if plan.found:
            nav.start(i, plan)

    def path_heard(self, i: int, gate: str, cells) -> None:
        self.known_paths[i].setdefault(gate, cells)

    def _shared_cells(self, plan: PathPlan, gate: str) -> tuple:
        """The leader's grid path up to its first cell 2R past the gate."""
        g = self.grid
        area = self.sc.areas[gate]
        clear = 2 * self.sc.body.radius + g.cell_w
        inside = False
        for k, c in enumerate(plan.cells):
            x, y = g.center(c)
            if area.contains(x, y):
                inside = True
            elif inside and area.distance(x, y) > clear:
                return plan.cells[:k + 1]
        return plan.cells

    def _join(self, pos, cells, target) -> PathPlan:
        """A follower's path: to the leader's path at its best visible cell,
        along it through the gate, then its own plan to its slot."""
        g = self.grid
        centres = [g.center(c) for c in cells]
        remaining = [0.0] * len(centres)
        for k in range(len(centres) - 2, -1, -1):
            remaining[k] = remaining[k + 1] + math.dist(centres[k], centres[k + 1])
        best, best_cost = None, math.inf
        for k, c in enumerate(centres):
            cost = math.dist(pos, c) + remaining[k]
            if cost < best_cost and segment_free(g, pos, c):
                best, best_cost = k, cost
        if best is None:
            return plan_path(g, pos, target)
        tail = direct_or_plan(g, centres[-1], target)
        if not tail.found:
            return tail
        pts = [pos] + centres[best:] + list(tail.waypoints[1:])
        pts = [p for k, p in enumerate(pts) if k == 0 or math.dist(p, pts[k - 1]) > 1e-9]
        return PathPlan(True, tuple(pts), tuple(cells[best:]) + tail.cells, polyline_length(pts))

    def update(self, now: float) -> None:
        """Every control tick: waiting moves ask for / take their grant,
        gated ones release it once through, arrivals anywhere in the area."""
        R = self.sc.body.radius
        pose = self.nav.pose
        for i in sorted(self.special):
            m = self.moves.get(i)
            if m is None or (m.gate is None and not m.anywhere):
                self.special.discard(i)
                continue
            if m.anywhere and m.phase == "driving" and m.gate is None \
                    and self.sc.areas[m.area].contains(*pose[i, :2]):
                del self.moves[i]
                self.nav.stop(i)
                self.outcomes.done(i, m.pred, m.args)
                continue
            if m.gate is None:
                continue
            agent = self.deadlines.agents[i]
            if m.phase == "waiting":
                if agent.granted:
                    self._drive(i, m, now)
                elif not agent_busy(agent):          # served another event since: ask again
                    self.deadlines.ask_for_area(i, m.gate, now)
            else:
                area = self.sc.areas[m.gate]
                x, y = float(pose[i, 0]), float(pose[i, 1])
                if area.contains(x, y):
                    m.inside = True
                elif m.inside and area.distance(x, y) > R:
                    m.gate = None
                    agent.finish(now)
        self.deadlines.settle(now, self.moves)

    def waiting(self) -> list[tuple[int, float]]:
        """(robot, heading to face) of the moves waiting for their grant."""
        return [(i, self.moves[i].face) for i in sorted(self.special)
                if i in self.moves and self.moves[i].phase == "waiting"]

    def nav_events(self, now: float) -> None:
        nav = self.nav
        events = nav.events
        while self._nav_seen < len(events):
            _, i, what = events[self._nav_seen]
            self._nav_seen += 1
            m = self.moves.get(i)
            if m is None or m.phase != "driving":
                continue
            if what == "arrived":
                del self.moves[i]
                nav.keep_in[i] = self.sc.areas[m.area].contains
                if m.gate is not None:
                    self.deadlines.agents[i].finish(now)
                self.parking.arrived(i, now)
                self.outcomes.done(i, m.pred, m.args)
            elif what == "unreachable":
                self._fail(i, m, "the target cannot be reached", now)
