"""Algorithms 5 and 6: move to the common circle, then spread uniformly.

Both are robot controllers: given the robot's position and the positions of
the robots it senses, `act` returns where to be after one Act phase of at
most `step`. Angles are counter-clockwise from the x axis; clockwise is
decreasing angle.

Algorithm 5. R^CIR is the circumradius of the regular n-hat-gon with side
one slot, so the circle holds m = floor(n-hat) robot positions, the vertices
of a regular m-gon at angles 2 pi j / m (a fleet-wide convention). The
target D_i is the position nearest to where the ray from O through p_i meets
the circle. A robot moves straight to its target while the way is clear: no
robot ahead within a disc's width (2R, plus 5 %) of the path, and no robot
within one slot of the target. When the way is blocked the target becomes
the next position clockwise whose way is clear, D_{i+1} ("the next position
that is clockwise available"), once. If that way is blocked too, or none is
clear, the robot takes a lane one slot and a disc clear of the circle
(outside if outside, inside if there is room), follows it clockwise and
turns in radially along the first position ray whose way is clear; blocked
again, it returns to the lane. The lane is a detour the thesis leaves out:
without it a robot boxed in beside the circle waits forever, and re-aiming
at every block makes robots dither between oblique ways in. A robot that
reaches its target has settled and stays. Settled robots occupy distinct positions, and with n-hat >= n there are at
least n of them. (Letting robots settle anywhere on the circle, as the
thesis' figure suggests, fragments it: free arcs shorter than two slots are
wasted, and the last robots find no room.)

Algorithm 6. With n known, d = 2 R^CIR sin(pi / n). A robot whose clockwise
successor r+ is farther than d (compared as the angle 2 pi / n, since a gap
of more than half the circle has a short chord again) moves clockwise along
the circle toward the point at distance d behind r+; a robot that senses no successor moves
clockwise (its gap is longer than the sensing range, hence than d). Robots
only ever close the gap ahead of them down to d >= one slot and never pass,
so the order on the circle and the separation are kept; excess gap is
handed backward until it meets a short gap, and the gaps tend to 2 pi / n.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from rmr.formation.consensus import CommonCircle

Position = tuple[float, float]
CORRIDOR = 1.05          # path clearance, in robot diameters
TAU = 2.0 * math.pi


def segment_distance(q: Position, a: Position, b: Position) -> float:
    abx, aby = b[0] - a[0], b[1] - a[1]
    length2 = abx * abx + aby * aby
    if length2 == 0.0:
        return math.dist(q, a)
    t = max(0.0, min(1.0, ((q[0] - a[0]) * abx + (q[1] - a[1]) * aby) / length2))
    return math.dist(q, (a[0] + t * abx, a[1] + t * aby))


def on_circle(circle: CommonCircle, angle: float) -> Position:
    return (circle.centre[0] + circle.radius * math.cos(angle),
            circle.centre[1] + circle.radius * math.sin(angle))


def bearing(circle: CommonCircle, p: Position) -> float:
    dx, dy = p[0] - circle.centre[0], p[1] - circle.centre[1]
    return math.atan2(dy, dx) if (dx or dy) else 0.0


def _motion_is_safe(start: Position, end: Position, sensed: Sequence[Position],
                    robot_radius: float) -> bool:
    """The move keeps 2R from every sensed robot, or at least never comes
    closer to one that is already nearer than that (robots that move at the
    same time can end up slightly too close; they may still back away)."""
    for q in sensed:
        closest = segment_distance(q, start, end)
        if closest >= 2.0 * robot_radius - 1e-9:
            continue
        if closest >= math.dist(q, start) - 1e-12:
            continue
        return False
    return True


@dataclass
class MoveToCircle:
    """Algorithm 5 at one robot."""
    circle: CommonCircle
    robot_radius: float
    target_angle: float | None = None
    settled: bool = False
    shifts: int = 0
    in_lane: bool = False
    lane_used: bool = False
    occupied_within: float | None = None   # a robot this close blocks a position (default: a slot)

    @property
    def positions(self) -> int:
        """m, the robot positions on the circle."""
        return max(1, math.floor(self.circle.n_estimate + 1e-9))

    def act(self, me: Position, sensed: Sequence[Position], step: float) -> Position:
        if self.settled:
            return me
        m = self.positions
        if self.target_angle is None:
            self.target_angle = TAU / m * round(bearing(self.circle, me) / (TAU / m))
        if not self.in_lane:
            target = on_circle(self.circle, self.target_angle)
            if self._way_is_clear(me, target, sensed):
                return self._advance(me, target, sensed, step)
            if not self.lane_used:
                for shift in range(1, m):
                    angle = self.target_angle - shift * TAU / m
                    target = on_circle(self.circle, angle)
                    if self._way_is_clear(me, target, sensed):
                        self.target_angle = angle
                        self.shifts += shift
                        self.lane_used = True      # one clockwise shift; next block: the lane
                        return self._advance(me, target, sensed, step)
            self.in_lane = self.lane_used = True
        return self._follow_lane(me, sensed, step)

    def _follow_lane(self, me: Position, sensed: Sequence[Position], step: float) -> Position:
        """No position is reachable in a straight line: keep one slot and a
        disc clear of the circle (outside if outside, inside if there is
        room), circle clockwise there, and turn in along the first ray of a
        position whose way is clear. From the lane the ways in are radial and
        pass no settled robot. When the preferred move is unsafe the robot
        circles where it is, or retreats further, so that two robots heading
        for the same lane do not hold each other up."""
        m = self.positions
        ox, oy = self.circle.centre
        dx, dy = me[0] - ox, me[1] - oy
        r = math.hypot(dx, dy)
        if r == 0.0:
            dx, dy, r = 1.0, 0.0, 1.0
        lane_gap = self.circle.slot + 2.0 * self.robot_radius * CORRIDOR
        inner = self.circle.radius - lane_gap
        outside = r >= self.circle.radius or inner < self.circle.slot
        lane = self.circle.radius + lane_gap if outside else inner
        here = math.atan2(dy, dx)
        ray = TAU / m * round(here / (TAU / m))
        if abs(here - ray) < 1e-9:
            target = on_circle(self.circle, ray)
            if self._way_is_clear(me, target, sensed):
                self.in_lane = False
                self.shifts += 1
                self.target_angle = ray
                return self._advance(me, target, sensed, step)
        previous_ray = TAU / m * math.floor((here - 1e-9) / (TAU / m))
        turn = min(step / r, here - previous_ray)
        orbit = (ox + r * math.cos(here - turn), oy + r * math.sin(here - turn))
        away = 1.0 if outside else -1.0
        reach = step if outside else min(step, max(0.0, r - self.circle.slot))
        retreat = (me[0] + away * reach * dx / r, me[1] + away * reach * dy / r)
        if abs(lane - r) > 1e-9 * lane:
            reach = min(step, abs(lane - r))
            sign = 1.0 if lane > r else -1.0
            choices = [(me[0] + sign * reach * dx / r, me[1] + sign * reach * dy / r), orbit, retreat]
        else:
            choices = [orbit, retreat]
        for end in choices:
            if _motion_is_safe(me, end, sensed, self.robot_radius):
                return end
        return me

    def _way_is_clear(self, me: Position, target: Position, sensed: Sequence[Position]) -> bool:
        """No robot within `occupied` (at most one slot) of the target, and
        none ahead within the corridor of the way there -- except where the
        way comes closest to it at the target itself: that is the slot's
        own business (a neighbour one slot away, on a circle of touching
        slots as the thesis' 2R, must not block the position between)."""
        corridor = 2.0 * self.robot_radius * CORRIDOR
        tx, ty = target[0] - me[0], target[1] - me[1]
        occupied = self.circle.slot if self.occupied_within is None else \
            min(self.occupied_within, self.circle.slot)
        for q in sensed:
            at_target = math.dist(q, target)
            if at_target < occupied * (1.0 - 1e-9):
                return False
            ahead = (q[0] - me[0]) * tx + (q[1] - me[1]) * ty > 0.0
            closest = segment_distance(q, me, target)
            if ahead and closest < corridor and closest < at_target - 1e-9:
                return False
        return True

    def _advance(self, me: Position, target: Position, sensed: Sequence[Position],
                 step: float) -> Position:
        remaining = math.dist(me, target)
        if remaining <= step:
            end, arrive = target, True
        else:
            f = step / remaining
            end, arrive = (me[0] + f * (target[0] - me[0]), me[1] + f * (target[1] - me[1])), False
        if not _motion_is_safe(me, end, sensed, self.robot_radius):
            return me
        self.settled = arrive
        return end


@dataclass
class UniformTransformation:
    """Algorithm 6 at one robot, on the circle, knowing n."""
    circle: CommonCircle
    robot_radius: float
    n: int
    tolerance: float = 1e-4
    on_circle_tolerance: float | None = None   # radial distance counted as on the circle
    balance: bool = False        # also even out a short gap behind (see `act`)

    @property
    def spacing(self) -> float:
        """d, the chord between neighbours on the uniform circle."""
        return 2.0 * self.circle.radius * math.sin(math.pi / self.n)

    def successor_gap(self, me: Position, sensed: Sequence[Position]) -> float | None:
        """Clockwise angle to the nearest sensed robot on the circle, if any."""
        mine = bearing(self.circle, me)
        on = (self.circle.radius * 1e-6 + 1e-12 if self.on_circle_tolerance is None
              else self.on_circle_tolerance)
        gaps = [(mine - bearing(self.circle, q)) % TAU for q in sensed
                if abs(math.dist(q, self.circle.centre) - self.circle.radius) <= on]
        gaps = [g for g in gaps if g > 0.0]
        return min(gaps) if gaps else None

    def predecessor_gap(self, me: Position, sensed: Sequence[Position]) -> float | None:
        """Counter-clockwise angle to the nearest sensed robot on the circle."""
        mine = bearing(self.circle, me)
        on = (self.circle.radius * 1e-6 + 1e-12 if self.on_circle_tolerance is None
              else self.on_circle_tolerance)
        gaps = [(bearing(self.circle, q) - mine) % TAU for q in sensed
                if abs(math.dist(q, self.circle.centre) - self.circle.radius) <= on]
        gaps = [g for g in gaps if g > 0.0]
        return min(gaps) if gaps else None

    def act(self, me: Position, sensed: Sequence[Position], step: float) -> Position:
        gap = self.successor_gap(me, sensed)
        per_step = step / self.circle.radius
        target = TAU / self.n
        if gap is None:
            turn = per_step
        else:
            # compare angles, not chords: a robot that senses only robots
            # behind it sees a "successor" almost a full turn ahead, whose
            # chord is short again
            if gap <= target * (1.0 + self.tolerance):
                # Algorithm 6 stops here. With a tolerance every gap may end
                # up to (1 + tol) 2 pi/n and the shortest gap takes the sum of
                # the excesses, (n - 1) tol in the worst case; with `balance`
                # a robot whose gap behind is short and shorter than the gap
                # ahead moves on (clockwise still) to split the difference
                if not self.balance:
                    return me
                back = self.predecessor_gap(me, sensed)
                if (back is None or back >= target * (1.0 - self.tolerance)
                        or gap - back <= target * self.tolerance):
                    return me
                turn = min((gap - back) / 2.0, per_step)
            else:
                turn = min(gap - target, per_step)
        end = on_circle(self.circle, bearing(self.circle, me) - turn)
        if not all(math.dist(q, end) >= min(2.0 * self.robot_radius, math.dist(q, me))
                   for q in sensed):
            return me
        return end
