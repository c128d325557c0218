"""Grid path planning, thesis §3.4.4.

An N x N grid is laid over the arena (N = 30 on the 1.5 m test-bed: 5 cm
cells). A cell is blocked when its centre is closer than the robot radius
to an obstacle or to the arena wall (obstacles inflated by the radius).
Cells are 8-connected with Euclidean step costs; a diagonal step is allowed
only when both cells it passes between are free (no corner cutting). A*
with the Euclidean heuristic (admissible and consistent) finds a least-cost
path, which is then reduced to its turning points.

The leader plans `S_1 -> S'_1 -> P'_1 -> T'_1 -> T_1`; a follower k reuses
it as `S_k -> S'_1 -> P'_1 -> T'_1 -> T_k` (`follower_plan`).

Unreachable targets are a `PathPlan` with `found == False` and a reason,
never an exception.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

Cell = tuple[int, int]            # (ix, iy)
Point = tuple[float, float]

_STEPS = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)]


@dataclass(frozen=True, slots=True)
class Grid:
    """Occupancy grid: `blocked[iy, ix]`; cell (ix, iy) spans
    [ix*cell_w, (ix+1)*cell_w) x [iy*cell_h, (iy+1)*cell_h)."""
    blocked: np.ndarray
    cell_w: float = 1.0
    cell_h: float = 1.0

    @property
    def nx(self) -> int:
        return self.blocked.shape[1]

    @property
    def ny(self) -> int:
        return self.blocked.shape[0]

    def inside(self, c: Cell) -> bool:
        return 0 <= c[0] < self.nx and 0 <= c[1] < self.ny

    def free(self, c: Cell) -> bool:
        return self.inside(c) and not self.blocked[c[1], c[0]]

    def cell_of(self, p: Point) -> Cell:
        ix = min(self.nx - 1, max(0, int(p[0] // self.cell_w)))
        iy = min(self.ny - 1, max(0, int(p[1] // self.cell_h)))
        return ix, iy

    def center(self, c: Cell) -> Point:
        return (c[0] + 0.5) * self.cell_w, (c[1] + 0.5) * self.cell_h

    def step_cost(self, dx: int, dy: int) -> float:
        return math.hypot(dx * self.cell_w, dy * self.cell_h)

    def neighbours(self, c: Cell):
        """Free 8-neighbours of c with step costs; no corner cutting."""
        x, y = c
        for dx, dy in _STEPS:
            n = (x + dx, y + dy)
            if not self.free(n):
                continue
            if dx and dy and not (self.free((x + dx, y)) and self.free((x, y + dy))):
                continue
            yield n, self.step_cost(dx, dy)


def clearance_field(xs: np.ndarray, ys: np.ndarray, width: float, height: float,
                    obstacles) -> np.ndarray:
    """Distance from each point (xs[i], ys[i]) to the nearest wall or
    obstacle polygon (0 inside an obstacle)."""
    d = np.minimum.reduce([xs, ys, width - xs, height - ys])
    for ob in obstacles:
        vs = np.asarray(ob.vertices, dtype=float)
        a, b = vs, np.roll(vs, -1, axis=0)
        ab = b - a                                   # (E, 2)
        px = xs[:, None] - a[None, :, 0]
        py = ys[:, None] - a[None, :, 1]
        l2 = np.maximum((ab ** 2).sum(axis=1), 1e-18)
        t = np.clip((px * ab[:, 0] + py * ab[:, 1]) / l2, 0.0, 1.0)
        ex = px - t * ab[:, 0]
        ey = py - t * ab[:, 1]
        de = np.sqrt(ex * ex + ey * ey).min(axis=1)
        # even-odd point-in-polygon, vectorised over points
        yi, yj = a[:, 1][None, :], b[:, 1][None, :]
        xi, xj = a[:, 0][None, :], b[:, 0][None, :]
        Y = ys[:, None]
        X = xs[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            cross = ((yi > Y) != (yj > Y)) & (X < (xj - xi) * (Y - yi) / (yj - yi) + xi)
        inside = (cross.sum(axis=1) % 2) == 1
        d = np.minimum(d, np.where(inside, 0.0, de))
    return d


GRID_CHUNK = 1 << 16              # cell centres whose clearance is computed at once


def occupancy_grid(width: float, height: float, obstacles, n: int, radius: float) -> Grid:
    """The N x N planning grid of an arena, obstacles and walls inflated by
    the robot radius. Walls first, then each obstacle only over the cells
    within `radius` of its bounding box, a band of rows at a time: memory
    O(N^2) bits plus one band, time O(cells near obstacles)."""
    cw, ch = width / n, height / n
    cx = (np.arange(n) + 0.5) * cw
    cy = (np.arange(n) + 0.5) * ch
    wall_x = np.minimum(cx, width - cx) < radius
    wall_y = np.minimum(cy, height - cy) < radius
    blocked = wall_y[:, None] | wall_x[None, :]
    for ob in obstacles:
        bx0, by0, bx1, by1 = ob.bounds()
        i0, i1 = np.searchsorted(cx, bx0 - radius), np.searchsorted(cx, bx1 + radius, "right")
        j0, j1 = np.searchsorted(cy, by0 - radius), np.searchsorted(cy, by1 + radius, "right")
        if i0 >= i1 or j0 >= j1:
            continue
        cols = cx[i0:i1]
        rows = max(1, GRID_CHUNK // len(cols))
        for r0 in range(j0, j1, rows):
            r1 = min(j1, r0 + rows)
            ys = np.repeat(cy[r0:r1], len(cols))
            xs = np.tile(cols, r1 - r0)
            d = clearance_field(xs, ys, width, height, (ob,))
            blocked[r0:r1, i0:i1] |= (d < radius).reshape(r1 - r0, len(cols))
    return Grid(blocked, cw, ch)


def scenario_grid(scenario) -> Grid:
    return occupancy_grid(scenario.width, scenario.height, scenario.obstacles,
                          scenario.grid, scenario.body.radius)


@dataclass(frozen=True, slots=True)
class GridPath:
    found: bool
    cells: tuple[Cell, ...] = ()
    cost: float = math.inf
    expanded: int = 0


MAX_EXPANSIONS = 150_000          # cells one A* search may expand (then: not found)


def astar(grid: Grid, start: Cell, goal: Cell, max_expansions: int = MAX_EXPANSIONS) -> GridPath:
    """Least-cost 8-connected path between two free cells; not found (with
    `expanded` > max_expansions) when the search would expand more cells."""
    if not grid.free(start) or not grid.free(goal):
        return GridPath(False)
    gx, gy = grid.center(goal)

    def h(c: Cell) -> float:
        x, y = grid.center(c)
        return math.hypot(x - gx, y - gy)

    g = {start: 0.0}
    parent: dict[Cell, Cell] = {}
    closed: set[Cell] = set()
    tie = 0
    frontier = [(h(start), tie, start)]
    while frontier:
        _, _, c = heapq.heappop(frontier)
        if c in closed:
            continue
        if c == goal:
            cells = [c]
            while cells[-1] in parent:
                cells.append(parent[cells[-1]])
            return GridPath(True, tuple(reversed(cells)), g[c], len(closed))
        closed.add(c)
        if len(closed) > max_expansions:
            return GridPath(False, expanded=len(closed))
        for n, step in grid.neighbours(c):
            if n in closed:
                continue
            cost = g[c] + step
            if cost < g.get(n, math.inf):
                g[n] = cost
                parent[n] = c
                tie += 1
                heapq.heappush(frontier, (cost + h(n), tie, n))
    return GridPath(False, expanded=len(closed))


def reduce_path(cells) -> tuple[Cell, ...]:
    """Keep the end cells and the cells where the direction changes."""
    cells = list(cells)
    if len(cells) <= 2:
        return tuple(cells)
    out = [cells[0]]
    for prev, cur, nxt in zip(cells, cells[1:], cells[2:]):
        if (cur[0] - prev[0], cur[1] - prev[1]) != (nxt[0] - cur[0], nxt[1] - cur[1]):
            out.append(cur)
    out.append(cells[-1])
    return tuple(out)


@dataclass(frozen=True, slots=True)
class PathPlan:
    """A robot's path in metres: `waypoints` run from the start S to the
    target T through the grid path. `found` is False when T cannot be
    reached; `reason` then says why."""
    found: bool
    waypoints: tuple[Point, ...] = ()
    cells: tuple[Cell, ...] = ()          # the reduced grid path S'..T'
    cost: float = math.inf                # length of `waypoints`, m
    reason: str = ""


def _nearest_free(grid: Grid, p: Point, max_dist: float) -> Cell | None:
    c = grid.cell_of(p)
    if grid.free(c):
        return c
    best, best_d = None, max_dist
    rx = int(math.ceil(max_dist / grid.cell_w)) + 1
    ry = int(math.ceil(max_dist / grid.cell_h)) + 1
    for iy in range(c[1] - ry, c[1] + ry + 1):
        for ix in range(c[0] - rx, c[0] + rx + 1):
            if grid.free((ix, iy)):
                x, y = grid.center((ix, iy))
                d = math.hypot(x - p[0], y - p[1])
                if d <= best_d:
                    best, best_d = (ix, iy), d
    return best


def polyline_length(points) -> float:
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(points, points[1:]))


def plan_path(grid: Grid, start: Point, target: Point) -> PathPlan:
    """The leader's plan S -> S' -> P' -> T' -> T."""
    snap = math.hypot(grid.cell_w, grid.cell_h) * 1.5
    s = _nearest_free(grid, start, snap)
    if s is None:
        return PathPlan(False, reason="the start is inside an inflated obstacle")
    t = _nearest_free(grid, target, snap)
    if t is None:
        return PathPlan(False, reason="the target is inside an inflated obstacle")
    gp = astar(grid, s, t)
    if not gp.found and gp.expanded > MAX_EXPANSIONS:
        return PathPlan(False, reason=f"the planner gave up after expanding {MAX_EXPANSIONS} "
                        "grid cells (a coarser arena `grid` plans faster)")
    if not gp.found:
        return PathPlan(False, reason="no free path on the grid between start and target")
    cells = reduce_path(gp.cells)
    pts = [start] + [grid.center(c) for c in cells] + [target]
    pts = [p for i, p in enumerate(pts) if i == 0 or math.dist(p, pts[i - 1]) > 1e-9]
    return PathPlan(True, tuple(pts), cells, polyline_length(pts))


def follower_plan(grid: Grid, leader: PathPlan, start: Point, target: Point) -> PathPlan:
    """Follower k: S_k -> S'_1 -> P'_1 -> T'_1 -> T_k, reusing the leader's
    grid path. Not found when the leader's plan was not."""
    if not leader.found:
        return PathPlan(False, reason=f"the leader's plan failed: {leader.reason}")
    pts = [start] + [grid.center(c) for c in leader.cells] + [target]
    pts = [p for i, p in enumerate(pts) if i == 0 or math.dist(p, pts[i - 1]) > 1e-9]
    return PathPlan(True, tuple(pts), leader.cells, polyline_length(pts))


def segment_free(grid: Grid, a: Point, b: Point) -> bool:
    """True when the straight segment a-b stays on free cells of the grid
    (obstacles already inflated by the robot radius), sampled every half
    cell."""
    x0, x1 = sorted((math.floor(a[0] / grid.cell_w), math.floor(b[0] / grid.cell_w)))
    y0, y1 = sorted((math.floor(a[1] / grid.cell_h), math.floor(b[1] / grid.cell_h)))
    if x0 < 0 or y0 < 0 or x1 >= grid.nx or y1 >= grid.ny:
        return False
    if not grid.blocked[y0:y1 + 1, x0:x1 + 1].any():
        return True                    # nothing blocked in its bounding box
    d = math.dist(a, b)
    n = max(2, int(d / (0.5 * min(grid.cell_w, grid.cell_h))) + 2)
    xs = np.linspace(a[0], b[0], n)
    ys = np.linspace(a[1], b[1], n)
    cx = np.floor(xs / grid.cell_w).astype(np.intp)
    cy = np.floor(ys / grid.cell_h).astype(np.intp)
    if (cx < 0).any() or (cy < 0).any() or (cx >= grid.nx).any() or (cy >= grid.ny).any():
        return False
    return not grid.blocked[cy, cx].any()


def direct_or_plan(grid: Grid | None, start: Point, target: Point) -> PathPlan:
    """The straight segment when it is free (the shortest path there is),
    else the A* plan."""
    start, target = tuple(start), tuple(target)
    if grid is None or segment_free(grid, start, target):
        return PathPlan(True, (start, target), (), math.dist(start, target))
    return plan_path(grid, start, target)
