"""The physical host: the VM on the simulated world (rmr/sim/host.py)."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from rmr.cli.run_cmd import run as run_cli
from rmr.sim.host import CELL, PhysicalConfig, PhysicalFleet, run_physical
from rmr.sim.scenario import load_scenario, parse_scenario, shipped_scenario
from tests.vm.support import SAMPLES, compile_text, sample

TWO = """
name = "two"
seed = 1
[arena]
width = 1.5
height = 1.5
[areas.home]
rect = [0.1, 0.1, 0.5, 0.5]
[areas.far]
rect = [1.1, 1.1, 1.45, 1.45]
[robots]
positions = [[0.3, 0.3, 0.0], [0.5, 0.3, 3.14]]
[sensing]
range = 0.5
[radio]
range = 3.0
"""


def scenario(text: str, name: str = "s.toml"):
    sc, diags = parse_scenario(text, name)
    assert not diags, diags
    return sc


def physical(program, sc, seed=1, trace=None, **kw):
    names = tuple(f"r{i}" for i in range(1, sc.count + 1))
    return PhysicalFleet(program, PhysicalConfig(robots=names, seed=seed, scenario=sc, **kw),
                         trace)


# ---------------------------------------------------------------- the corridor


@pytest.fixture(scope="module")
def corridor():
    sc = load_scenario(shipped_scenario("corridor"))
    program = compile_text(sample("corridor.rmr"), str(SAMPLES / "corridor.rmr"))
    host = physical(program, sc, seed=3)
    return host, host.run()


def test_corridor_robots_all_end_in_t_without_contacts(corridor):
    host, res = corridor
    t = host.scenario.areas["t"]
    assert all(f"location({r.id}, t)" in r.facts for r in res.robots)
    assert all(t.contains(x, y) for x, y, _ in res.poses)
    assert res.contacts == 0 and res.obstacle_contacts == 0
    assert not res.faults and not res.stopped_at_limit


def test_corridor_is_entered_one_at_a_time_in_deadline_order(corridor):
    host, res = corridor
    entered = [i for _, i, area in res.corridor_order if area == "corridor"]
    by_deadline = [i for i, _, _ in sorted(res.armed, key=lambda a: a[2])]
    assert len(entered) == host.n == 6
    assert entered == by_deadline


def test_corridor_deadlines_are_counted_from_the_vms(corridor):
    _, res = corridor
    (a,) = res.assertions
    assert a["met"] + a["violated"] == 6 and a["pending"] == 0
    assert res.deadlines_met == 6 and res.deadlines_missed == 0
    assert 0 < res.makespan <= res.time_ms / 1000 + 1e-9
    assert res.radio["messages"] > 0            # the scheduler talked over the radio


def test_robots_line_up_facing_the_corridor(corridor):
    # each robot waited in `line`; its moveto(R, t) started there
    host, res = corridor
    for r in res.robots:
        assert [a["action"].split("(")[0] for a in r.actions] == ["moveto", "moveto"]
        assert r.actions[1]["action"] == f"moveto({r.id}, t)"


# ---------------------------------------------------------------- sensing


SENSED = """
go(R).
go(r1) -o moveto(r1, far).
go(r2) -o stay(r2).
neighbor(R, N), never(R) -o saw(R, N).
position(R, X, Y), never(R) -o at(R).
heading(R, T), never(R) -o turned(R).
"""


def test_sensed_facts_appear_and_retract_when_they_change():
    program = compile_text(SENSED)
    events = []
    host = physical(program, scenario(TWO), trace=events.append)
    res = host.run()
    inserted = [e["fact"] for e in events if e["event"] == "insert"]
    removed = [e["fact"] for e in events if e["event"] == "remove"]
    assert "neighbor(r1, r2)" in inserted and "neighbor(r2, r1)" in inserted
    assert "neighbor(r1, r2)" in removed          # r1 drove out of sensing range
    r1 = res.robot("r1").facts
    assert not any(f.startswith("neighbor(") for f in r1)
    x, y, _ = res.poses[0]
    (pos,) = [f for f in r1 if f.startswith("position(")]
    px, py = (float(v) for v in pos[len("position(r1, "):-1].split(","))
    assert abs(px - x) <= CELL and abs(py - y) <= CELL
    assert sum(f.startswith("heading(") for f in r1) == 1
    # r2 stood still: its position was inserted once and never changed
    assert sum(1 for f in inserted if f.startswith("position(r2")) == 1
    assert not any(f.startswith("position(r2") for f in removed)


def test_unused_sensed_predicates_are_not_inserted():
    program = compile_text("go(R).\ngo(r1) -o moveto(r1, far).\n")
    res = physical(program, scenario(TWO)).run()
    assert all(not f.startswith(("position(", "neighbor(", "heading(", "obstacle("))
               for r in res.robots for f in r.facts)
    assert res.robot("r1").facts == ["location(r1, far)"]


def test_a_quiet_program_costs_no_physics_steps():
    program = compile_text(sample("countdown.rmr"))
    res = physical(program, scenario(TWO)).run()
    assert all("!done(" + r.id + ")" in r.facts for r in res.robots)
    assert res.physics_steps <= 1


def test_obstacle_facts_come_from_the_obstacle_sensor():
    text = TWO.replace("[robots]", "[[obstacle]]\nrect = [0.2, 0.6, 0.6, 0.7]\n[robots]")
    program = compile_text("obstacle(R, X, Y), never(R) -o near(R).\n")
    res = physical(program, scenario(text)).run()
    facts = res.robot("r1").facts
    obstacles = [f for f in facts if f.startswith("obstacle(r1")]
    assert obstacles                                   # the block and two walls within 0.5 m
    assert any(abs(float(f.split(",")[2][:-1]) - 0.6) <= CELL for f in obstacles)   # the block


# ---------------------------------------------------------------- radio


RING = """
name = "ring"
[arena]
width = 1.5
height = 1.5
[robots]
positions = [[0.3, 0.3], [1.2, 0.3], [1.2, 1.2], [0.3, 1.2]]
[radio]
range = 3.0
loss = 0.3
"""


def test_radio_loss_does_not_lose_facts():
    program = compile_text(sample("token_ring.rmr"))
    res = physical(program, scenario(RING), seed=5).run()
    assert "!holder(r1)" in res.robot("r1").facts
    n = res.network
    assert n["sent"] == n["delivered"] == 12
    assert n["retransmitted"] > 0 and n["lost"] > 0
    assert res.radio["lost"] > 0


def test_fact_message_sizes_come_from_their_encoding():
    from rmr.fleet.wire import HEADER, encode_fact, message_size
    program = compile_text(sample("token_ring.rmr"))
    pred = program.pred_by_name["token"]
    assert len(encode_fact(program, pred, ("r2", 11))) == 2 + 2 + 4
    assert message_size(program, pred, ("r2", 11)) == HEADER + 8


# ---------------------------------------------------------------- determinism


def test_same_seed_same_result():
    program = compile_text(sample("s_to_t_moveto.rmr"))
    sc = load_scenario(shipped_scenario("testbed"))
    a = run_physical(program, PhysicalConfig(robots=("r1", "r2", "r3", "r4"), seed=2,
                                             scenario=sc)).as_json()
    b = run_physical(program, PhysicalConfig(robots=("r1", "r2", "r3", "r4"), seed=2,
                                             scenario=sc)).as_json()
    assert a == b
    assert all(r["facts"] == [f"location({r['id']}, t)"] for r in a["robots"])
    assert a["contacts"] == 0


# ---------------------------------------------------------------- the command line


@pytest.fixture
def two(tmp_path):
    path = tmp_path / "two.toml"
    path.write_text(TWO, encoding="utf-8")
    prog = tmp_path / "go.rmr"
    prog.write_text("go(R).\ngo(R) -o moveto(R, far).\n?location(R, far).\n", encoding="utf-8")
    return tmp_path, str(prog), str(path)


def test_cli_json_keeps_the_logical_schema_and_adds_pose_and_contacts(two):
    _, prog, world = two
    r = CliRunner().invoke(run_cli, [prog, "--world", world, "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert {"seed", "time", "robots", "assertions", "network", "warnings"} <= set(out)
    assert out["contacts"] == 0
    for robot in out["robots"]:
        assert {"id", "facts", "actions", "firings"} <= set(robot)
        assert set(robot["pose"]) == {"x", "y", "theta"}
        assert robot["facts"] == [f"location({robot['id']}, far)"]
        assert 1.1 <= robot["pose"]["x"] <= 1.45 and 1.1 <= robot["pose"]["y"] <= 1.45


def test_cli_view_writes_the_replay_and_trace_has_poses(two):
    tmp, prog, world = two
    view, trace = tmp / "out.html", tmp / "trace.jsonl"
    r = CliRunner().invoke(run_cli, [prog, "--world", world, "--view", str(view),
                                     "--trace", str(trace)])
    assert r.exit_code == 0, r.output
    page = view.read_text(encoding="utf-8")
    assert "<canvas" in page and '"poses"' in page and "http" not in page.split("<script>")[1]
    assert "makespan" in r.stdout and "contacts 0" in r.stdout
    records = [json.loads(line) for line in trace.read_text().splitlines()]
    assert any(rec["event"] == "pose" and rec["robot"] == "r2" for rec in records)


def test_cli_accepts_shipped_scenario_names_and_robot_counts():
    prog = str(SAMPLES / "s_to_t_moveto.rmr")
    r = CliRunner().invoke(run_cli, [prog, "--world", "testbed", "--robots", "2", "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert [x["id"] for x in out["robots"]] == ["r1", "r2"]


def test_cli_logical_world_still_works(tmp_path):
    world = tmp_path / "w.toml"
    world.write_text("[areas]\ns = {}\nmiddle = {}\nt = {}\n", encoding="utf-8")
    r = CliRunner().invoke(run_cli, [str(SAMPLES / "s_to_t_moveto.rmr"), "--world", str(world),
                                     "--json"])
    assert r.exit_code == 0, r.output
    assert "pose" not in r.stdout


@pytest.mark.parametrize("edit, code, marker", [
    (lambda t: t.replace("[robots]", "[robot]"), "E301", "[robot]"),
    (lambda t: t.replace("width = 1.5", "width = -1"), "E303", "width = -1"),
    (lambda t: t.replace("[areas.far]\nrect", "[areas.far]\nexclusive = 3\nrect"), "E303",
     "exclusive = 3"),
    (lambda t: t.replace("rect = [1.1, 1.1, 1.45, 1.45]", "rect = [1.1, 1.1, 1.0, 1.45]"),
     "E304", "rect = [1.1, 1.1, 1.0"),
    (lambda t: t.replace("[0.5, 0.3, 3.14]", "[0.35, 0.3, 3.14]"), "E306", "positions"),
    (lambda t: t + "[oops\n", "E300", "[oops"),
])
def test_cli_bad_scenarios_are_diagnostics_with_a_location(tmp_path, edit, code, marker):
    path = tmp_path / "bad.toml"
    text = edit(TWO)
    path.write_text(text, encoding="utf-8")
    line = next(k for k, ln in enumerate(text.splitlines(), 1) if marker in ln)
    r = CliRunner().invoke(run_cli, [str(SAMPLES / "countdown.rmr"), "--world", str(path)])
    assert r.exit_code == 1
    assert f"bad.toml:{line}:" in r.stderr and f"error[{code}]" in r.stderr, r.stderr
    assert "Traceback" not in r.output + r.stderr


@pytest.mark.parametrize("args, code", [
    (["--world", "nosuchscene"], "E300"),
    (["--robots", "3"], "E308"),                 # explicit positions: 2 robots
    (["--robots", "400"], "E306"),
])
def test_cli_fleet_and_scenario_errors(two, args, code):
    _, prog, world = two
    if args[0] == "--robots":
        if code == "E306":
            text = TWO.replace("positions = [[0.3, 0.3, 0.0], [0.5, 0.3, 3.14]]",
                               'count = 2\nplacement = "random"\narea = "home"')
            with open(world, "w", encoding="utf-8") as f:
                f.write(text)
        args = ["--world", world] + args
    r = CliRunner().invoke(run_cli, [prog] + args)
    assert r.exit_code == 1
    assert f"error[{code}]" in r.stderr and "Traceback" not in r.output + r.stderr


def test_cli_area_missing_from_the_scenario(two):
    tmp, _, world = two
    prog = tmp / "p.rmr"
    prog.write_text("go(R).\ngo(R) -o moveto(R, kitchen).\n", encoding="utf-8")
    r = CliRunner().invoke(run_cli, [str(prog), "--world", world])
    assert r.exit_code == 1 and "error[E204]" in r.stderr and "kitchen" in r.stderr


def test_view_needs_a_physical_world(two):
    tmp, prog, _ = two
    r = CliRunner().invoke(run_cli, [prog, "--view", str(tmp / "x.html")])
    assert r.exit_code == 1 and "error[E207]" in r.stderr


def test_physical_runs_are_identical_across_processes(tmp_path):
    import os
    import subprocess
    import sys
    outputs = []
    for hash_seed in ("1", "2"):
        trace = tmp_path / f"trace{hash_seed}.jsonl"
        env = {**os.environ, "PYTHONHASHSEED": hash_seed}
        done = subprocess.run(
            [sys.executable, "-m", "rmr.cli.rmr", "run", str(SAMPLES / "s_to_t_moveto.rmr"),
             "--world", "testbed", "--robots", "3", "--seed", "4", "--loss", "0.2",
             "--json", "--trace", str(trace)], capture_output=True, env=env, timeout=120)
        assert done.returncode == 0, done.stderr
        outputs.append((done.stdout, trace.read_bytes()))
    assert outputs[0] == outputs[1]


# ---------------------------------------------------------------- generic natives


def test_a_native_action_talks_by_radio_drives_and_completes():
    from rmr.sim.natives import DONE, RUNNING, native

    @native("test_hello")
    class Hello:
        def __init__(self, args, env):
            self.env, self.sent, self.ticks, self.heard = env, False, 0, set()

        def tick(self, io):
            self.ticks += 1
            if not self.sent:
                io.send(None, ("hello", self.env.robot), 8)
                self.sent = True
            io.velocity = (0.0, 1.0)                      # turn in place
            self.heard |= {src for src, payload in io.inbox if payload[0] == "hello"}
            return DONE if self.heard and self.ticks > 30 else RUNNING

    program = compile_text("type action test_hello(robot R) ensures greeted(R).\n"
                           "go(R).\ngo(R) -o test_hello(R).\n?greeted(R).\n")
    res = physical(program, scenario(TWO)).run()
    assert all(f"greeted({r.id})" in r.facts for r in res.robots)
    assert abs(res.poses[0][2]) > 0.2 and not res.warnings
    assert res.radio["messages"] >= 2


def test_an_action_nothing_implements_is_recorded_and_warned():
    program = compile_text("type action beep(robot).\ngo(R).\ngo(R) -o beep(R).\n")
    res = physical(program, scenario(TWO)).run()
    assert res.robot("r1").actions[0]["action"] == "beep(r1)"
    assert res.warnings[0].startswith("W200: action beep is not implemented by the physical host")


DOOR = """
[arena]
width = 1.5
height = 1.5
[[obstacle]]
rect = [0.65, 0.00, 0.85, 0.65]
[[obstacle]]
rect = [0.65, 0.85, 0.85, 1.50]
[areas.w]
rect = [0.05, 0.05, 0.5, 1.45]
[areas.e]
rect = [1.0, 0.05, 1.45, 1.45]
[areas.door]
exclusive = true
rect = [0.65, 0.65, 0.85, 0.85]
[robots]
positions = [[0.2, 0.3], [0.2, 0.75], [1.2, 0.75], [1.2, 1.2]]
[radio]
range = 3.0
"""


def test_an_exclusive_door_without_deadlines_serves_both_ways_and_twice():
    # no time assertion: each gated moveto asks for the door itself (FCFS);
    # r1 goes through twice, so its scheduler agent asks again
    program = compile_text("go(R).\ngo(r1) -o moveto(r1, e).\ngo(r2) -o moveto(r2, e).\n"
                           "go(r3) -o moveto(r3, w).\ngo(r4) -o moveto(r4, w).\n"
                           "!back(r1).\nlocation(R, e), back(R) -o moveto(R, w).\n")
    res = physical(program, scenario(DOOR)).run()
    assert [r.facts[0] for r in res.robots] == [
        "location(r1, w)", "location(r2, e)", "location(r3, w)", "location(r4, w)"]
    assert sorted(i for _, i, _ in res.corridor_order) == [0, 0, 1, 2, 3]
    assert res.contacts == 0 and res.obstacle_contacts == 0 and not res.stopped_at_limit


def test_scenario_action_settings_reach_the_native():
    from rmr.sim.natives import DONE, native
    seen = []

    @native("test_settings")
    class Settings:
        def __init__(self, args, env):
            seen.append(env.options)

        def tick(self, io):
            return DONE

    text = TWO + "[actions.test_settings]\nspeed = 0.2\nmode = \"fast\"\n"
    program = compile_text("type action test_settings(robot).\ngo(R).\ngo(R) -o test_settings(R).\n")
    physical(program, scenario(text)).run()
    assert seen == [{"test_settings": {"speed": 0.2, "mode": "fast"}}] * 2
    assert codes_of(TWO + "[actions]\nspeed = 1\n") == ["E303"]


def codes_of(text):
    sc, diags = parse_scenario(text, "bad.toml")
    return [d.code for d in diags]


def test_time_assertion_sample_on_the_testbed_meets_its_deadlines():
    program = compile_text(sample("time_assertion.rmr"))
    sc = load_scenario(shipped_scenario("testbed"))
    res = physical(program, sc).run()
    (a,) = res.assertions
    assert a["met"] == 4 and a["violated"] == 0 and a["pending"] == 0
    assert all(f"online({r.id}, l1)" in r.facts for r in res.robots)


def test_until_stops_a_physical_run_there():
    r = CliRunner().invoke(run_cli, [str(SAMPLES / "corridor.rmr"), "--world", "corridor",
                                     "--until", "5", "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert out["time"] == 5.0
    assert not any("location(" + x["id"] + ", t)" in x["facts"] for x in out["robots"])
    assert out["assertions"][0]["pending"] == 6            # all lined up, none through yet


def test_a_native_that_raises_fails_its_action_with_e405_and_the_run_goes_on():
    from rmr.sim.natives import native

    @native("test_raises")
    class Raises:
        def __init__(self, args, env):
            self.env = env

        def tick(self, io):
            if self.env.robot == "r1":
                raise ZeroDivisionError("division by zero")
            io.velocity = (0.0, 1.0)
            return "done" if io.time > 0.5 else "running"

    program = compile_text("type action test_raises(robot R) ensures ok(R).\n"
                           "go(R).\ngo(R) -o test_raises(R).\n")
    res = physical(program, scenario(TWO)).run()
    failed = next(a["failed"] for a in res.robot("r1").actions if "failed" in a)
    assert failed.startswith("E405: native test_raises raised ZeroDivisionError")
    assert "ok(r2)" in res.robot("r2").facts and "ok(r1)" not in res.robot("r1").facts
    assert not res.stopped_at_limit


def test_a_natives_own_velocity_goes_through_the_body_guard():
    """Two robots face each other 6 cm apart and a native drives both
    straight ahead for 3 s; a third drives into the wall: the body guard of
    moveto's avoidance stops them all short of contact."""
    from rmr.sim.natives import native

    @native("test_ram")
    class Ram:
        def __init__(self, args, env):
            pass

        def tick(self, io):
            io.velocity = (0.3, 0.0)
            return "done" if io.time > 3.0 else "running"

    text = TWO.replace("positions = [[0.3, 0.3, 0.0], [0.5, 0.3, 3.14]]",
                       "positions = [[0.3, 0.3, 0.0], [0.5, 0.3, 3.14159], [1.0, 1.2, 1.5708]]")
    program = compile_text("type action test_ram(robot R) ensures rammed(R).\n"
                           "go(R).\ngo(R) -o test_ram(R).\n")
    res = physical(program, scenario(text)).run()
    assert all(f"rammed({r.id})" in r.facts for r in res.robots)
    assert res.contacts == 0 and res.obstacle_contacts == 0
    assert res.poses[2][1] > 1.3                       # it did drive, up to the wall


def test_robot_decisions_follow_what_is_sensed_not_the_world(monkeypatch):
    """A sensing model that lies (every sensed x is 0.3 m too large): the
    natives' pose and neighbours, and the position facts the VM reads, are
    the lie, not the world's true state."""
    import numpy as np

    from rmr.sim.natives import native
    from rmr.sim.world import World
    true_sense = World.sense

    def lying(self):
        r = true_sense(self)
        r.pose = r.pose.copy()
        r.pose[:, 0] += 0.3
        return r

    monkeypatch.setattr(World, "sense", lying)
    seen = {}

    @native("test_look")
    class Look:
        def __init__(self, args, env):
            self.env = env

        def tick(self, io):
            seen[self.env.robot] = (io.pose, io.neighbours)
            return "done"

    program = compile_text("type action test_look(robot R) ensures looked(R).\n"
                           "go(R).\ngo(R) -o test_look(R).\n"
                           "position(R, X, Y), never(R) -o at(R).\n")
    res = physical(program, scenario(TWO)).run()
    (x1, y1, _), nb1 = seen["r1"]
    true = np.array(res.poses)
    assert abs(x1 - (true[0, 0] + 0.3)) < 0.03 and abs(y1 - true[0, 1]) < 0.03
    assert nb1 and nb1[0][0] == "r2" and abs(nb1[0][1] - (true[1, 0] + 0.3)) < 0.03
    facts = [f for f in res.robot("r1").facts if f.startswith("position(")]
    x_fact = float(facts[0][len("position(r1, "):-1].split(",")[0])
    assert abs(x_fact - (true[0, 0] + 0.3)) < CELL
