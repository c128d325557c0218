"""Nothing a robot decides reads the world's true state (issue 12): its
moveto plans, avoids and arrives by its own sensed pose, and the robot-side
parts of the host are handed sensing and the map, never the world."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pymunk
import pytest

from rmr.sim.host import PhysicalConfig, PhysicalFleet
from rmr.sim.radio import MessagePool
from rmr.sim.scenario import parse_scenario
from rmr.sim.world import World
from tests.vm.support import compile_text

ROOT = Path(__file__).resolve().parents[2]

GO = """
type action moveto(robot, area).
start(R).
start(R) -o moveto(R, t).
"""


def scene(bias_x=0.0, bias_y=0.0):
    text = f"""
seed = 1
[arena]
width = 1.5
height = 1.5
[areas.t]
rect = [0.9, 0.5, 1.4, 1.0]
[robots]
positions = [[0.3, 0.75, 0.0]]
[sensing]
range = 0.5
position_bias_x = {bias_x}
position_bias_y = {bias_y}
[radio]
range = 3.0
"""
    sc, diags = parse_scenario(text, "lying.toml")
    assert not diags, diags
    return sc


def run(sc):
    program = compile_text(GO)
    host = PhysicalFleet(program, PhysicalConfig(robots=("r1",), seed=1, scenario=sc))
    res = host.run()
    assert "location(r1, t)" in res.robots[0].facts, res.robots[0].facts
    return host, res


@pytest.mark.parametrize("bias", [(0.12, 0.0), (-0.1, 0.08)])
def test_moveto_plans_from_the_sensed_pose(bias):
    host = PhysicalFleet(compile_text(GO), PhysicalConfig(robots=("r1",), seed=1,
                                                          scenario=scene(*bias)))
    host.start()
    host.advance(0)                              # the moveto starts at t = 0
    plan = host.navigator.plans[0]
    assert plan is not None and plan.found
    assert math.dist(plan.waypoints[0], (0.3 + bias[0], 0.75 + bias[1])) < 1e-6


@pytest.mark.parametrize("bias", [(0.12, 0.0), (-0.1, 0.08)])
def test_moveto_follows_a_sensor_that_lies(bias):
    """With a localization that is off by a constant, the robot ends where
    its sensing says its slot is: its true end is the honest run's end
    minus the bias (and its sensed end is the slot)."""
    _, honest = run(scene())
    host, lied = run(scene(*bias))
    hx, hy, _ = honest.poses[0]
    lx, ly, _ = lied.poses[0]
    assert math.hypot(lx - (hx - bias[0]), ly - (hy - bias[1])) < 0.03, (honest.poses, lied.poses)
    # and what it senses is where the honest robot really is
    sx, sy = host.navigator.pose[0, :2]
    assert math.hypot(sx - hx, sy - hy) < 0.03
    assert lied.contacts == 0 and lied.obstacle_contacts == 0


# ------------------------------------------------------------ structure

# the robot-side modules: what a robot runs, given sensing and the map
ROBOT_SIDE = ["rmr/sim/motion.py", "rmr/sim/avoidance.py", "rmr/sim/planning.py",
              "rmr/sim/scheduler.py", "rmr/sim/natives.py", "rmr/sim/sensing.py",
              "rmr/sim/moveto.py", "rmr/sim/parking.py", "rmr/sim/robot_natives.py",
              "rmr/formation/actions.py", "rmr/formation/circle.py",
              "rmr/formation/consensus.py", "rmr/formation/hull.py",
              "rmr/formation/agreement.py", "rmr/formation/link.py",
              "rmr/formation/network.py", "rmr/formation/shapes.py"]
WORLD_SIDE = {"rmr.sim.world", "rmr.sim.host", "rmr.sim.loop", "rmr.sim.scene",
              "rmr.sim.referee", "pymunk"}


@pytest.mark.parametrize("path", ROBOT_SIDE)
def test_robot_side_modules_never_import_the_world(path):
    tree = ast.parse((ROOT / path).read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module]
        else:
            continue
        bad = [m for m in names if any(m == w or m.startswith(w + ".") for w in WORLD_SIDE)]
        assert not bad, f"{path} imports {bad}"
        # and no attribute that names the world's truth
    attrs = {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}
    assert not attrs & {"true_poses", "world"}, f"{path} reads {attrs & {'true_poses', 'world'}}"


def _reaches(obj, bad, seen=None, depth=0) -> list:
    """The paths from obj's attributes to an object of `bad`. The radio is
    the robots' channel: they send on it, and what it holds beyond (its
    delivery to the host) is not theirs, so the walk stops there."""
    seen = set() if seen is None else seen
    if id(obj) in seen or depth > 6:
        return []
    seen.add(id(obj))
    if isinstance(obj, bad):
        return [type(obj).__name__]
    if isinstance(obj, MessagePool):
        return []
    if isinstance(obj, (str, bytes, int, float, bool, type(None), np.ndarray)) or callable(obj) \
            and not hasattr(obj, "__dict__"):
        return []
    if isinstance(obj, dict):
        items = list(obj.items())
    elif isinstance(obj, (list, tuple, set, frozenset)):
        items = list(enumerate(obj))
    elif hasattr(obj, "__dict__") or hasattr(obj, "__slots__"):
        names = list(getattr(obj, "__dict__", {}))
        for k in type(obj).__mro__:
            names += [s for s in getattr(k, "__slots__", ()) if isinstance(s, str)]
        items = [(k, getattr(obj, k, None)) for k in names]
    else:
        return []
    out = []
    for k, v in items:
        if getattr(v, "__self__", None) is not None:       # a bound method: its object
            v = v.__self__
        out += [f"{k}.{p}" for p in _reaches(v, bad, seen, depth + 1)]
    return out


def test_robot_side_objects_hold_no_world():
    """The host's robot-side parts (navigator, avoidance, moveto, parking,
    scheduler agents) are given sensing and the map, never the world."""
    host = PhysicalFleet(compile_text(GO), PhysicalConfig(robots=("r1",), seed=1,
                                                          scenario=scene()))
    host.start()
    host.advance(2000)
    parts = host.robot_side()
    assert parts, "the host names its robot-side parts"
    bad = (World, pymunk.Space, pymunk.Body, PhysicalFleet)
    for name, part in parts.items():
        assert not _reaches(part, bad), (name, _reaches(part, bad))
        assert not any(v is host.world.pose for v in vars(part).values()), name


def test_no_class_of_the_host_is_over_about_300_lines():
    """Issue 12: the host's parts are small, one job each."""
    long = []
    for path in sorted((ROOT / "rmr" / "sim").glob("*.py")):
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if isinstance(node, ast.ClassDef) and node.end_lineno - node.lineno + 1 > 320:
                long.append((path.name, node.name, node.end_lineno - node.lineno + 1))
    assert not long, long
