import math

import pytest

from rmr.sim.scenario import (PIBOT, ScenarioError, load_scenario, parse_scenario,
                              shipped_scenario)

BASE = """
seed = 7
[arena]
width = 1.5
height = 1.5
[robots]
count = 5
"""


def codes(text):
    sc, diags = parse_scenario(text, "bad.toml")
    assert sc is None
    return [(d.code, d.span.line) for d in diags]


def test_shipped_scenarios_load():
    for name in ("testbed", "corridor"):
        sc = load_scenario(shipped_scenario(name))
        assert sc.width == sc.height == 1.5 and sc.grid == 30
        assert sc.body.radius == pytest.approx(0.07)
    assert set(load_scenario(shipped_scenario("testbed")).areas) >= {"s", "middle", "t"}


def test_random_placement_is_collision_free_connected_and_seeded():
    sc, diags = parse_scenario(BASE.replace("count = 5", "count = 20"))
    assert not diags
    R, Ra = sc.body.radius, sc.active_range
    ps = sc.initial_poses
    assert len(ps) == 20
    for i, p in enumerate(ps):
        assert sc.clearance(p.x, p.y) >= R
        others = [math.hypot(p.x - q.x, p.y - q.y) for j, q in enumerate(ps) if j != i]
        assert min(others) >= 2 * R
        assert min(others) <= Ra          # §4.2.1: no isolated robot
    # the R_a graph is connected
    seen, todo = {0}, [0]
    while todo:
        i = todo.pop()
        for j, q in enumerate(ps):
            if j not in seen and math.hypot(ps[i].x - q.x, ps[i].y - q.y) <= Ra:
                seen.add(j)
                todo.append(j)
    assert seen == set(range(20))
    again, _ = parse_scenario(BASE.replace("count = 5", "count = 20"))
    assert again.initial_poses == ps
    other, _ = parse_scenario(BASE.replace("count = 5", "count = 20").replace("seed = 7", "seed = 8"))
    assert other.initial_poses != ps


def test_grid_and_area_placement():
    text = BASE + 'placement = "grid"\narea = "s"\n[areas.s]\nrect = [0.0, 0.0, 0.6, 0.6]\n'
    sc, diags = parse_scenario(text)
    assert not diags
    assert all(sc.areas["s"].contains(p.x, p.y) for p in sc.initial_poses)
    assert len({(p.x, p.y) for p in sc.initial_poses}) == 5


def test_explicit_placement_and_profile_defaults():
    sc, diags = parse_scenario("""
[arena]
width = 2
height = 1
[robots]
positions = [[0.2, 0.2, 1.0], [0.5, 0.2]]
""")
    assert not diags
    assert sc.count == 2 and sc.initial_poses[1].theta == 0.0
    assert sc.body == PIBOT and sc.body.control_rate == 60


def test_toml_syntax_error_has_line_and_column():
    sc, diags = parse_scenario("[arena]\nwidth = 1.5\nheight = = 2\n", "x.toml")
    assert sc is None and diags[0].code == "E300"
    assert diags[0].span.line == 3 and diags[0].span.col > 1
    assert str(diags[0].span).startswith("x.toml:3:")


def test_every_error_reported_with_its_line():
    text = """seed = 1
[arena]
width = -1
height = 1.5
colour = "red"
[robots]
count = 3
profile = "hal9000"
[[obstacle]]
rect = [0.5, 0.5, 0.2, 0.9]
"""
    got = codes(text)
    assert ("E303", 3) in got
    assert ("E301", 5) in got
    assert ("E307", 8) in got
    assert ("E304", 10) in got


def test_missing_and_unknown():
    assert ("E302", 1) in [(c, 1) for c, _ in codes("[arena]\nwidth = 1\nheight = 1\n")]
    assert any(c == "E305" for c, _ in codes(BASE + 'area = "nowhere"\n'))
    assert any(c == "E303" for c, _ in codes(BASE + '[radio]\nloss = 1.5\n'))
    assert any(c == "E303" for c, _ in codes(BASE + 'placement = "spiral"\n'))


def test_overlapping_or_impossible_placement():
    text = "[arena]\nwidth = 1\nheight = 1\n[robots]\npositions = [[0.2, 0.2], [0.25, 0.2]]\n"
    assert ("E306", 5) in codes(text)
    crowded = BASE.replace("count = 5", "count = 400")
    assert any(c == "E306" for c, _ in codes(crowded))


def test_load_scenario_raises_with_diagnostics(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[arena\n")
    with pytest.raises(ScenarioError) as e:
        load_scenario(p)
    assert e.value.diagnostics[0].code == "E300"
    assert str(p) in str(e.value)
    with pytest.raises(ScenarioError):
        load_scenario(tmp_path / "missing.toml")
