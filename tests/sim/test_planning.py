import math

import numpy as np
from hypothesis import given, settings, strategies as st

from rmr.sim.planning import (Grid, astar, follower_plan, occupancy_grid, plan_path,
                              reduce_path, scenario_grid)
from rmr.sim.scenario import Polygon, load_scenario, shipped_scenario


def brute_force_costs(grid: Grid, start):
    """Bellman-Ford over every legal move until nothing changes."""
    dist = np.full((grid.ny, grid.nx), math.inf)
    dist[start[1], start[0]] = 0.0
    changed = True
    while changed:
        changed = False
        for iy in range(grid.ny):
            for ix in range(grid.nx):
                if not grid.free((ix, iy)):
                    continue
                for dx in (-1, 0, 1):
                    for dy in (-1, 0, 1):
                        if dx == dy == 0:
                            continue
                        p = (ix - dx, iy - dy)
                        if not grid.free(p):
                            continue
                        if dx and dy and not (grid.free((p[0] + dx, p[1])) and grid.free((p[0], p[1] + dy))):
                            continue
                        c = dist[p[1], p[0]] + grid.step_cost(dx, dy)
                        if c < dist[iy, ix] - 1e-12:
                            dist[iy, ix] = c
                            changed = True
    return dist


grids = st.integers(2, 9).flatmap(lambda n: st.tuples(
    st.lists(st.lists(st.booleans(), min_size=n, max_size=n), min_size=n, max_size=n),
    st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)),
    st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)),
    st.sampled_from([(1.0, 1.0), (0.05, 0.05), (0.1, 0.05)])))


@settings(max_examples=40, deadline=None)
@given(grids)
def test_astar_cost_is_optimal_and_path_is_legal(case):
    rows, start, goal, (cw, ch) = case
    blocked = np.array(rows, dtype=bool)
    blocked[start[1], start[0]] = False
    grid = Grid(blocked, cw, ch)
    expected = brute_force_costs(grid, start)[goal[1], goal[0]]
    result = astar(grid, start, goal)
    if not grid.free(goal) or math.isinf(expected):
        assert not result.found and result.cells == ()
        return
    assert result.found
    assert math.isclose(result.cost, expected, rel_tol=1e-9, abs_tol=1e-12)
    assert result.cells[0] == start and result.cells[-1] == goal
    total = 0.0
    for a, b in zip(result.cells, result.cells[1:]):
        legal = dict(grid.neighbours(a))
        assert b in legal, f"illegal step {a} -> {b}"
        total += legal[b]
    assert math.isclose(total, result.cost, rel_tol=1e-9)


def test_no_corner_cutting():
    # . #
    # # .    the diagonal between the two free cells passes two blocked corners
    grid = Grid(np.array([[False, True], [True, False]]))
    assert not astar(grid, (0, 0), (1, 1)).found
    # one free side cell is not enough either: the robot would graze the blocked one
    grid = Grid(np.array([[False, False], [True, False]]))
    path = astar(grid, (0, 0), (1, 1))
    assert path.found and path.cells == ((0, 0), (1, 0), (1, 1)) and path.cost == 2.0


def test_unreachable_is_a_result_not_an_exception():
    blocked = np.zeros((5, 5), dtype=bool)
    blocked[:, 2] = True
    grid = Grid(blocked, 0.1, 0.1)
    assert not astar(grid, (0, 0), (4, 4)).found
    plan = plan_path(grid, (0.05, 0.05), (0.45, 0.45))
    assert not plan.found and "no free path" in plan.reason
    inside = occupancy_grid(1.0, 1.0, [Polygon.rect(0.3, 0.3, 0.7, 0.7)], 20, 0.07)
    plan = plan_path(inside, (0.1, 0.1), (0.5, 0.5))
    assert not plan.found and "target" in plan.reason


def test_obstacles_are_inflated_by_the_radius():
    grid = occupancy_grid(1.5, 1.5, [Polygon.rect(0.6, 0.6, 0.9, 0.9)], 30, 0.07)
    assert grid.cell_w == 0.05
    # cell centres at 0.525 (0.075 from the obstacle) are free, 0.575 (0.025) blocked
    assert grid.free(grid.cell_of((0.525, 0.75)))
    assert not grid.free(grid.cell_of((0.575, 0.75)))
    # the wall: the first column's centre is 0.025 from it
    assert not grid.free((0, 10)) and grid.free((2, 10))


def test_corridor_plan_goes_through_the_corridor_and_followers_reuse_it():
    sc = load_scenario(shipped_scenario("corridor"))
    grid = scenario_grid(sc)
    leader = plan_path(grid, (0.3, 0.3), (1.2, 1.0))
    assert leader.found
    xs = [p for p in leader.waypoints if 0.65 <= p[0] <= 0.85]
    assert xs and all(0.65 + 0.07 <= y <= 0.85 - 0.07 for _, y in xs)
    straight = math.dist((0.3, 0.3), (1.2, 1.0))
    assert leader.cost > straight
    f = follower_plan(grid, leader, (0.2, 1.2), (1.3, 0.5))
    assert f.found and f.waypoints[0] == (0.2, 1.2) and f.waypoints[-1] == (1.3, 0.5)
    assert f.waypoints[1:-1] == tuple(grid.center(c) for c in leader.cells)
    assert not follower_plan(grid, plan_path(grid, (0.3, 0.3), (0.75, 0.1)), (0, 0), (1, 1)).found


def test_reduce_path_keeps_turning_points():
    cells = [(0, 0), (1, 0), (2, 0), (3, 1), (4, 2), (4, 3)]
    assert reduce_path(cells) == ((0, 0), (2, 0), (4, 2), (4, 3))
