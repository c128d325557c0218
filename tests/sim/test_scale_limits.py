"""Issue 11, H2 and the smaller scenario items: placement and the planning
grid scale near-linearly (figures: bench/bench_scale.py), what is beyond a
documented limit is refused with its code, and no scenario value reaches
the simulator unchecked."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from rmr.cli.rmr import rmr
from rmr.sim import planning, scenario as S
from rmr.sim.scenario import parse_scenario

SAMPLES = Path(__file__).resolve().parents[2] / "samples"
ARENA = "[arena]\nwidth = 1.5\nheight = 1.5\n"


def codes(text):
    sc, diags = parse_scenario(text, "s.toml")
    return [(d.code, d.span.line) for d in diags]


def test_random_placement_of_thousands_is_collision_free_and_connected():
    n = 3000
    side = math.sqrt(n * 0.25) + 1
    sc, diags = parse_scenario(f"seed = 5\n[arena]\nwidth = {side}\nheight = {side}\n"
                               f"[robots]\ncount = {n}\n[sensing]\nrange = 0.5\n"
                               "[radio]\nrange = 1.0\n")
    assert not diags and sc.count == n
    xy = np.array([(p.x, p.y) for p in sc.initial_poses])
    R, Ra = sc.body.radius, sc.active_range
    # collision-free, via a sort on x (no O(n^2) test either)
    order = np.argsort(xy[:, 0])
    pts = xy[order]
    for i in range(n):
        j = i + 1
        while j < n and pts[j, 0] - pts[i, 0] < 2 * R:
            assert math.dist(pts[i], pts[j]) >= 2 * R - 1e-9
            j += 1
    # connected within the active range: every robot but the first was placed
    # within R_a of an earlier one
    for k in range(1, n):
        d = np.hypot(*(xy[:k] - xy[k]).T).min()
        assert d <= Ra + 1e-9


def test_random_placement_tries_are_bounded_in_all(monkeypatch):
    """A crowded region fails after a number of tries linear in the count."""
    calls = [0]
    overlaps = S._overlaps

    def counting(*a):
        calls[0] += 1
        return overlaps(*a)
    monkeypatch.setattr(S, "_overlaps", counting)
    n = 400
    got = codes(ARENA.replace("1.5", "2.5") + f"[robots]\ncount = {n}\n")
    assert got and got[0][0] == "E306"
    assert calls[0] <= S.TRIES_IN_ALL_PER_ROBOT * n + 200_000


def test_a_region_too_small_for_the_discs_is_refused_without_trying(monkeypatch):
    monkeypatch.setattr(S, "_overlaps", lambda *a: pytest.fail("tried"))
    assert codes(ARENA + "[robots]\ncount = 1000\n") == [("E306", 5)]
    assert codes(ARENA + '[robots]\ncount = 1000\nplacement = "grid"\n') == [("E306", 5)]


def test_the_banded_planning_grid_equals_the_whole_one(monkeypatch):
    obstacles = (S.Polygon.rect(0.3, 0.9, 0.45, 1.2), S.Polygon.rect(1.0, 0.3, 1.25, 0.45))
    n = 97
    ix, iy = np.meshgrid(np.arange(n), np.arange(n))
    xs, ys = ((ix + 0.5) * 1.5 / n).ravel(), ((iy + 0.5) * 1.5 / n).ravel()
    whole = (planning.clearance_field(xs, ys, 1.5, 1.5, obstacles) < 0.07).reshape(n, n)
    monkeypatch.setattr(planning, "GRID_CHUNK", 300)          # bands of 3 rows
    assert (planning.occupancy_grid(1.5, 1.5, obstacles, n, 0.07).blocked == whole).all()


def test_a_star_gives_up_beyond_its_expansion_budget():
    grid = planning.Grid(np.zeros((200, 200), dtype=bool), 0.01, 0.01)
    grid.blocked[:199, 100] = True                  # a long wall: the way round is long
    assert planning.astar(grid, (0, 0), (199, 0)).found
    capped = planning.astar(grid, (0, 0), (199, 0), max_expansions=50)
    assert not capped.found and capped.expanded > 50


@pytest.mark.parametrize("text, expected", [
    (ARENA + "[robots]\ncount = 2\n[radio]\nloss = 1.0\n", [("E303", 7)]),
    (ARENA + "[robots]\npositions = []\n", [("E303", 5)]),
    ("seed = -1\n" + ARENA + "[robots]\ncount = 2\n", [("E303", 1)]),
    ("seed = 9223372036854775807\n" + ARENA + "[robots]\ncount = 2\n", []),
    (ARENA + "[areas.a]\nrect = [0, 0, 1, 1]\n[robots]\ncount = 2\narea = [1]\n",
     [("E303", 8)]),
    (ARENA + '[robots]\ncount = 2\nplacement = "grid"\nspacing = "x"\n', [("E303", 7)]),
    (ARENA.replace("1.5", "200") + "[robots]\ncount = 100000\n", [("E309", 5)]),
    # found by fuzz_scenario: int(inf) in the placement hash
    (ARENA + "[robots]\npositions = [[1e308, 1], [0.5, 0.5]]\n", [("E306", 5)]),
    (ARENA + "[robots]\ncount = 2\nregion = [0, 0, 1e308, 1]\n", [("E304", 6)]),
    ("[arena]\nwidth = 1e308\nheight = 1e308\n[robots]\ncount = 3\n", [("E303", 2), ("E303", 3)]),
    (ARENA + "[robots]\ncount = 2\nradius = 1e-320\n", [("E303", 6)]),
    ("[arena]\nwidth = " + "[" * 2000 + "\n", [("E300", 2)]),
])
def test_scenario_values_are_checked(text, expected):
    assert codes(text) == expected


def test_loss_one_is_refused_not_an_idle_run(tmp_path):
    world = tmp_path / "w.toml"
    world.write_text(ARENA + "[robots]\ncount = 2\n[radio]\nloss = 1.0\n", encoding="utf-8")
    r = CliRunner().invoke(rmr, ["run", str(SAMPLES / "token_ring.rmr"), "--world", str(world)])
    assert r.exit_code == 1
    assert f"{world}:7:1: error[E303]: `loss` in [radio] must be a finite number 0 <= x < 1" \
        in r.output


def test_too_many_robots_for_a_physical_scenario_is_e309():
    r = CliRunner().invoke(rmr, ["run", str(SAMPLES / "countdown.rmr"), "--world", "testbed",
                                 "--robots", "30000"])
    assert r.exit_code == 1 and "error[E309]" in r.output and "20000" in r.output


def test_a_negative_seed_never_reaches_the_simulator():
    # was: ValueError from numpy's generator, exit 3
    r = CliRunner().invoke(rmr, ["run", str(SAMPLES / "countdown.rmr"), "--world", "testbed",
                                 "--seed", "-1"])
    assert r.exit_code == 1 and "error[E207]: invalid option value: --seed" in r.output
