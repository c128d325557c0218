"""A kinematic formation run: the whole pipeline on n discs, and its referee.

Not robot code. The driver places robots (random, connected, collision-free,
§4.2.1), builds the network (Algorithm 1), runs the message phase
(Algorithms 2-3 with the leader piggybacked, then the echo count) on the
message network of rounds.py, lets every robot compute its circle
(Algorithm 4), then moves the robots in ticks: Algorithm 5 until every robot
has settled, then Algorithm 6 until no robot moves. The phases are separated
by barriers, standing in for the phase-termination detection the thesis
leaves implicit (each robot computes the same circle; the driver only decides
when the next phase starts).

Movement is scheduled ASYNC-style with atomic cycles: in each tick every
robot runs one Sense-Process-Act cycle, in a fresh random order, sensing the
positions as they are at that moment. The referee measures the separation
after every single move.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, replace
from typing import Mapping

import numpy as np

from rmr.formation.cardinality import Bitmaps
from rmr.formation.circle import MoveToCircle, UniformTransformation, bearing
from rmr.formation.consensus import (CircleParameters, CommonCircle, LeaderKnowledge,
                                     agree_on_circle, count_robots)
from rmr.formation.hull import HullKnowledge, Joint, run_gossip
from rmr.formation.network import build_network, is_connected
from rmr.formation.shapes import hungarian

Position = tuple[float, float]


@dataclass(frozen=True)
class FormationSettings:
    robot_radius: float = 0.07            # PiBot: 7 cm
    active_range: float = 1.0
    step: float = 0.01                    # largest move per tick
    tick: float = 0.1                     # seconds per tick
    l: int = 32
    k: int = 64
    hash_seed: int = 0
    circle: CircleParameters = CircleParameters(gamma=1.2, slot_radii=2.4, fm_margin=3.0,
                                                area_bound="dilated")
    asynchronous_messages: bool = False
    start_separation: float = 2.2         # initial centre distance, in robot radii, at least
    radius_tolerance: float = 1e-3        # in robot radii
    gap_tolerance: float = 0.05           # relative to 2 pi / n
    uniform_tolerance: float = 1e-4
    max_ticks: int = 20_000


THESIS_SETTINGS = FormationSettings(l=10, k=4, circle=CircleParameters())


@dataclass
class FormationReport:
    n: int
    seed: int
    success: bool
    reason: str
    n_estimate: float
    fm_estimate: float
    radius: float
    gossip_rounds: int
    messages_per_robot: float
    message_entries_per_robot: float
    ticks_to_circle: int
    ticks_to_uniform: int
    seconds: float
    radius_error: float                  # in robot radii
    worst_gap_error: float               # relative to 2 pi / n
    min_separation: float                # in robot radii
    distance: float
    distance_lower_bound: float
    shifts: int = 0
    wrong_first_returns: int = 0

    @property
    def distance_ratio(self) -> float:
        return self.distance / self.distance_lower_bound if self.distance_lower_bound else math.nan


def random_placement(n: int, seed: int, settings: FormationSettings = FormationSettings()
                     ) -> dict[int, Position]:
    """Grow a connected, collision-free placement: each robot lands within the
    active range of a random earlier one and clear of all of them."""
    rng = random.Random(seed)
    r = settings.robot_radius
    low = settings.start_separation * r
    high = settings.active_range
    placed: list[Position] = [(0.0, 0.0)]
    while len(placed) < n:
        ax, ay = placed[rng.randrange(len(placed))]
        distance = rng.uniform(low, high)
        angle = rng.uniform(0.0, 2.0 * math.pi)
        p = (ax + distance * math.cos(angle), ay + distance * math.sin(angle))
        if all(math.dist(p, q) >= low for q in placed):
            placed.append(p)
    ids = rng.sample(range(10 * n), n)           # identifiers are arbitrary
    return dict(zip(ids, placed))


def optimal_assignment_cost(start: np.ndarray, goal: np.ndarray) -> float:
    """Least total straight-line distance to bring the robots to the goal
    positions, over all assignments."""
    cost = np.linalg.norm(start[:, None, :] - goal[None, :, :], axis=2)
    try:
        from scipy.optimize import linear_sum_assignment
        rows, cols = linear_sum_assignment(cost)
        return float(cost[rows, cols].sum())
    except ImportError:
        return float(hungarian_cost(cost))


def hungarian_cost(cost: np.ndarray) -> float:
    """Cost of a minimum-cost perfect matching of a square matrix."""
    return float(sum(cost[row, col] for row, col in enumerate(hungarian(cost))))


@dataclass
class _Fleet:
    """The referee's view: positions, odometry, the closest approach."""
    ids: list[int]
    xy: np.ndarray
    sensing_range: float
    closest: float = math.inf
    travelled: float = 0.0
    moves: int = 0

    def sensed(self, i: int) -> list[Position]:
        d = np.hypot(self.xy[:, 0] - self.xy[i, 0], self.xy[:, 1] - self.xy[i, 1])
        d[i] = math.inf
        return [tuple(p) for p in self.xy[d <= self.sensing_range]]

    def move(self, i: int, p: Position) -> bool:
        old = self.xy[i].copy()
        if old[0] == p[0] and old[1] == p[1]:
            return False
        self.xy[i] = p
        self.travelled += math.dist(old, p)
        self.moves += 1
        d = np.hypot(self.xy[:, 0] - p[0], self.xy[:, 1] - p[1])
        d[i] = math.inf
        self.closest = min(self.closest, float(d.min()))
        return True

    def min_separation(self) -> float:
        diff = self.xy[:, None, :] - self.xy[None, :, :]
        d = np.hypot(diff[..., 0], diff[..., 1])
        np.fill_diagonal(d, math.inf)
        return float(d.min())


def form_circle(positions: Mapping[int, Position], settings: FormationSettings = FormationSettings(),
                seed: int = 0) -> FormationReport:
    """Run the pipeline and judge the result."""
    n = len(positions)
    R = settings.robot_radius
    links = build_network(positions, settings.active_range)
    if not is_connected(links):
        raise ValueError("the placement is not connected within the active range")

    initial = {i: Joint((HullKnowledge.of(i, *p),
                         Bitmaps.of(i, settings.hash_seed + seed, settings.k, settings.l),
                         LeaderKnowledge(i)))
               for i, p in positions.items()}
    gossip = run_gossip(initial, links, asynchronous=settings.asynchronous_messages, seed=seed)
    final_knowledge = set(gossip.knowledge.values())
    wrong_first = sum(1 for i in positions if gossip.first_return[i] != gossip.knowledge[i])
    circles: dict[int, CommonCircle] = {}
    for i, knowledge in gossip.knowledge.items():
        hull, bitmaps, _ = knowledge.parts
        circles[i] = agree_on_circle(hull.vertices, bitmaps, R, settings.circle)
    counts, count_ledger = count_robots({i: k.parts[2].robot for i, k in gossip.knowledge.items()},
                                        links, asynchronous=settings.asynchronous_messages, seed=seed)
    ledger = gossip.ledger.add(count_ledger)
    circle = circles[min(circles)]

    fleet = _Fleet(sorted(positions), np.array([positions[i] for i in sorted(positions)], float),
                   settings.active_range)
    start = fleet.xy.copy()
    fleet.closest = fleet.min_separation()
    rng = random.Random(seed)
    report = FormationReport(
        n=n, seed=seed, success=False, reason="", n_estimate=circle.n_estimate,
        fm_estimate=circle.fm_estimate, radius=circle.radius, gossip_rounds=gossip.rounds,
        messages_per_robot=ledger.transmissions / n,
        message_entries_per_robot=ledger.entries / n,
        ticks_to_circle=0, ticks_to_uniform=0, seconds=0.0, radius_error=math.nan,
        worst_gap_error=math.nan, min_separation=math.nan, distance=0.0,
        distance_lower_bound=math.nan, wrong_first_returns=wrong_first)

    def finish(reason: str) -> FormationReport:
        report.reason = reason
        report.min_separation = fleet.closest / R
        report.distance = fleet.travelled
        report.seconds = (report.ticks_to_circle + report.ticks_to_uniform) * settings.tick
        radial = np.hypot(fleet.xy[:, 0] - circle.centre[0], fleet.xy[:, 1] - circle.centre[1])
        report.radius_error = float(np.abs(radial - circle.radius).max()) / R
        angles = np.sort([bearing(circle, tuple(p)) for p in fleet.xy])
        gaps = np.diff(np.concatenate([angles, angles[:1] + 2 * math.pi]))
        report.worst_gap_error = float(np.abs(gaps / (2 * math.pi / n) - 1.0).max())
        report.distance_lower_bound = optimal_assignment_cost(start, fleet.xy)
        report.success = (reason == "formed"
                          and report.radius_error <= settings.radius_tolerance
                          and report.worst_gap_error <= settings.gap_tolerance
                          and report.min_separation >= 2.0)
        if reason == "formed" and not report.success:
            report.reason = "formed out of tolerance"
        return report

    if len(final_knowledge) != 1 or len({(c.centre, c.radius) for c in circles.values()}) != 1:
        return finish("no consensus on the circle")
    if set(counts.values()) != {n}:
        return finish("count failed")

    movers = {i: MoveToCircle(circle, R) for i in range(n)}
    ticks = 0
    while not all(m.settled for m in movers.values()):
        if ticks >= settings.max_ticks:
            report.ticks_to_circle = ticks
            report.shifts = sum(m.shifts for m in movers.values())
            return finish("circle formation did not finish")
        for i in rng.sample(range(n), n):
            fleet.move(i, movers[i].act(tuple(fleet.xy[i]), fleet.sensed(i), settings.step))
        ticks += 1
    report.ticks_to_circle = ticks
    report.shifts = sum(m.shifts for m in movers.values())

    spreaders = {i: UniformTransformation(circle, R, counts[fleet.ids[i]], settings.uniform_tolerance)
                 for i in range(n)}
    ticks = 0
    while True:
        if ticks >= settings.max_ticks:
            report.ticks_to_uniform = ticks
            return finish("uniform transformation did not finish")
        moved = False
        for i in rng.sample(range(n), n):
            moved |= fleet.move(i, spreaders[i].act(tuple(fleet.xy[i]), fleet.sensed(i),
                                                    settings.step))
        if not moved:
            break
        ticks += 1
    report.ticks_to_uniform = ticks
    return finish("formed")


def run_seed(n: int, seed: int, settings: FormationSettings = FormationSettings()) -> FormationReport:
    return form_circle(random_placement(n, seed, settings), settings, seed)


def with_thesis_parameters(settings: FormationSettings) -> FormationSettings:
    return replace(settings, l=THESIS_SETTINGS.l, k=THESIS_SETTINGS.k, circle=THESIS_SETTINGS.circle)
