"""The logical fleet: event order, the world, hosted actions, run end."""

from __future__ import annotations

import pytest

from rmr.fleet.events import EventQueue
from rmr.fleet.world import World, WorldError, load_world, world_from_dict
from tests.vm.support import run, sample


def test_events_run_in_time_then_phase_then_insertion_order():
    queue, seen = EventQueue(), []
    queue.schedule(5, seen.append, "timer@5", phase=1)
    queue.schedule(5, seen.append, "a@5")
    queue.schedule(1, seen.append, "b@1")
    queue.schedule(5, seen.append, "c@5")
    queue.run()
    assert seen == ["b@1", "a@5", "c@5", "timer@5"]
    assert queue.now == 5 and queue.pending() == 0


def test_cancelled_events_do_not_run_or_keep_the_run_alive():
    queue, seen = EventQueue(), []
    e = queue.schedule(3, seen.append, "x")
    queue.cancel(e)
    assert queue.pending() == 0
    queue.run()
    assert seen == []


def test_world_file_areas_and_travel_times(tmp_path):
    path = tmp_path / "w.toml"
    path.write_text('[areas]\ns = { x = 0.0, y = 0.0 }\nt = { x = 3.0, y = 4.0 }\nhall = {}\n'
                    '[motion]\nspeed = 2.5\n', encoding="utf-8")
    world = load_world(path)
    assert world.has_area("s") and world.has_area("hall") and not world.has_area("middle")
    assert world.travel_ms("s", "t") == 2000          # 5 m at 2.5 m/s
    assert world.travel_ms(None, "t") == 1000         # unknown start: moveto_seconds
    assert world.travel_ms("s", "hall") == 1000       # no coordinates


@pytest.mark.parametrize("data", [
    {"areas": {"s": {"x": 1.0}}},
    {"motion": {"speed": 0}},
    {"sensing": {"neighbors": "some"}},
    {"arena": {}},
])
def test_bad_world_files_are_refused(data):
    with pytest.raises(WorldError):
        world_from_dict(data, "w.toml")


def test_moveto_takes_the_travel_time_of_the_world():
    world = world_from_dict({"areas": {"s": {"x": 0.0, "y": 0.0}, "middle": {"x": 1.0, "y": 0.0},
                                       "t": {"x": 1.0, "y": 2.0}}, "motion": {"speed": 0.5}},
                            "w.toml")
    result = run(sample("s_to_t_moveto.rmr"), robots=1, world=world)
    assert result.robot("r1").actions == [{"t": 0.0, "action": "moveto(r1, middle)"},
                                          {"t": 2.0, "action": "moveto(r1, t)"}]
    assert result.time_ms == 6000                     # 1 m then 2 m at 0.5 m/s


def test_sensed_neighbors_when_the_world_says_all():
    text = "neighbor(R, S) -o knows(R, S).\n"
    result = run(text, robots=3, world=World(neighbors="all"))
    assert sorted(result.robot("r2").facts) == ["knows(r2, r1)", "knows(r2, r3)"]


def test_an_action_for_another_robot_runs_there():
    text = ("type action moveto(robot, area).\n!pair(r1, r2).\ngo(r1).\n"
            "go(A), !pair(A, B) -o moveto(B, t).\n")
    result = run(text, robots=2)
    assert result.robot("r1").actions == []
    assert [a["action"] for a in result.robot("r2").actions] == ["moveto(r2, t)"]
    assert "location(r2, t)" in result.robot("r2").facts


def test_the_run_ends_when_nothing_is_pending():
    result = run(sample("token_ring.rmr"), robots=4, loss=0.4, seed=3)
    assert result.network["delivered"] == result.network["sent"] == 12
    assert "!holder(r1)" in result.robot("r1").facts


def test_unimplemented_actions_are_recorded_and_warned_once():
    text = ("type action beep(robot).\nping(R).\nping(R) -o beep(R), pong(R).\n"
            "pong(R) -o beep(R).\n")
    result = run(text, robots=2)
    assert [a["action"] for a in result.robot("r1").actions] == ["beep(r1)", "beep(r1)"]
    assert len(result.warnings) == 1 and result.warnings[0].startswith("W200: action beep")


def test_a_run_is_reproducible_bit_for_bit_across_processes(tmp_path):
    import os
    import subprocess
    import sys
    from tests.vm.support import SAMPLES
    outputs = []
    for hash_seed in ("1", "2"):
        trace = tmp_path / f"trace{hash_seed}.jsonl"
        env = {**os.environ, "PYTHONHASHSEED": hash_seed}
        done = subprocess.run(
            [sys.executable, "-m", "rmr.cli.rmr", "run", str(SAMPLES / "comprehension.rmr"),
             "--robots", "4", "--seed", "11", "--loss", "0.3", "--duplication", "0.2",
             "--json", "--trace", str(trace)], capture_output=True, env=env, timeout=120)
        assert done.returncode == 0, done.stderr
        outputs.append((done.stdout, trace.read_bytes()))
    assert outputs[0] == outputs[1]
