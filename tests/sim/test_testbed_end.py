"""Issue 11: every `moveto` run on samples/testbed.toml stopped at the 600 s
limit with "robots still busy" although the last action finished at 21 s,
and r3 was pushed out of `t` while `location(r3, t)` stayed true.

Decided: a robot that arrived in an area is pushed back — it gives way only
to points inside that area, and a parked robot pushed off its home drives
back — so `location(R, A)` stays true of where it is. The run ends when the
robots are done (parked robots settling count for at most SETTLE_S)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from click.testing import CliRunner

from rmr.cli.rmr import rmr
from rmr.sim.motion import PARKED, Navigator
from rmr.sim.loop import Simulation
from rmr.sim.planning import scenario_grid
from rmr.sim.scenario import load_scenario, parse_scenario, shipped_scenario
from rmr.sim.world import World

SAMPLES = Path(__file__).resolve().parents[2] / "samples"


@pytest.mark.parametrize("seed", [1, 2])
def test_a_testbed_moveto_run_ends_when_the_robots_are_done(seed):
    r = CliRunner().invoke(rmr, ["run", str(SAMPLES / "s_to_t_moveto.rmr"), "--world", "testbed",
                                 "--seed", str(seed), "--json"])
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    assert not any("still busy" in w for w in data["warnings"])
    # ends soon after the last action, far below the 600 s limit
    assert data["time"] < data["makespan"] + 30.0 < 600
    t = load_scenario(shipped_scenario("testbed")).areas["t"]
    for robot in data["robots"]:
        assert robot["facts"] == [f"location({robot['id']}, t)"]
        assert t.contains(robot["pose"]["x"], robot["pose"]["y"]), robot   # really in t


def test_a_parked_robot_pushed_off_its_home_drives_back():
    sc, diags = parse_scenario("[arena]\nwidth = 1.5\nheight = 1.5\n[robots]\n"
                               "positions = [[0.3, 0.3, 0.0]]\n")
    assert not diags
    world = World(sc)
    nav = Navigator(world, scenario_grid(sc))
    nav.goto(0, (0.3, 0.3))
    sim = Simulation(world, nav)
    sim.run(1.0)
    assert nav.park[0] == PARKED
    nav._park(0, (0.5, 0.3))           # as if a contact pushed it 20 cm off home
    sim.run(20.0, stop_when=lambda s: not s.navigator.parked_busy() and s.world.time > 2)
    assert nav.park[0] == PARKED
    assert math.dist(world.pose[0, :2], (0.5, 0.3)) < 0.05
