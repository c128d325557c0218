"""Runtime errors stop the robot with a registered code naming the rule and
its source line; `rmr run` prints them like compile errors and exits 1."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from rmr.cli.rmr import rmr
from rmr.codegen.encode import encode
from rmr.codegen.lower import lower
from tests.vm.support import checked, run

OVERFLOW = """count(R, 2147483640).
count(R, N), M = N + 10 -o count(R, M).
"""

DIVISION = """share(R, 10, 0).
share(R, A, B), Q = A / B -o each(R, Q).
"""

GROWTH = """grow(R, 0).
grow(R, N), M = N + 1 :- grow(R, M).
"""

LOOP = """spin(R).
spin(R) -o spin(R).
"""


def invoke(*args):
    return CliRunner().invoke(rmr, ["run", *map(str, args)], catch_exceptions=False)


def write(tmp_path, text, name="prog.rmr"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_integer_overflow_stops_the_robot_and_names_the_rule():
    result = run(OVERFLOW, robots=2)
    assert [f.code for f in result.faults] == ["E200", "E200"]
    fault = result.faults[0]
    assert fault.where.line == 2 and "overflow" in fault.message
    assert result.robot("r1").facts == ["count(r1, 2147483640)"]   # nothing half-done


def test_division_by_zero_is_an_error_not_a_value():
    result = run(DIVISION, robots=1)
    (fault,) = result.faults
    assert fault.code == "E200" and "division by zero" in fault.message and fault.where.line == 2


def test_fact_store_capacity_stops_a_runaway_rule():
    result = run(GROWTH, robots=1, capacity=50)
    (fault,) = result.faults
    assert fault.code == "E202" and fault.where.line == 2 and "50" in fault.message


def test_work_budget_stops_a_program_that_never_reaches_quiescence():
    result = run(LOOP, robots=1, work_budget=1000)
    (fault,) = result.faults
    assert fault.code == "E203" and fault.where.line == 2


def test_cli_prints_runtime_errors_like_compile_errors(tmp_path):
    path = write(tmp_path, OVERFLOW)
    result = invoke(path, "--robots", 1)
    assert result.exit_code == 1
    assert f"{path}:2:1: error[E200]: robot r1, rule" in result.stderr
    assert "count(R, N), M = N + 10 -o count(R, M)." in result.stderr
    assert "^" in result.stderr and "Traceback" not in result.output


def test_cli_exits_1_on_compile_errors_and_runs_nothing(tmp_path):
    path = write(tmp_path, "location(R, s).\nlocation(R, L) -o moveto(R, L, L).\n")
    result = invoke(path)
    assert result.exit_code == 1
    assert "error[" in result.stderr and "nothing was run" in result.stderr


@pytest.mark.parametrize("args, code", [
    (["--loss", "1"], "E207"),
    (["--latency", "-5"], "E207"),
    (["--robots", "0"], "E207"),
])
def test_cli_rejects_bad_run_options(tmp_path, args, code):
    result = invoke(write(tmp_path, "p(R).\n"), *args)
    assert result.exit_code == 1 and f"error[{code}]" in result.stderr


def test_a_robot_the_fleet_lacks_is_an_error(tmp_path):
    result = invoke(write(tmp_path, "p(r5).\n"), "--robots", 3)
    assert result.exit_code == 1 and "error[E206]" in result.stderr and "r5" in result.stderr


def test_an_area_the_world_lacks_is_an_error(tmp_path):
    world = write(tmp_path, "[areas]\ns = { x = 0.0, y = 0.0 }\n", "world.toml")
    program = write(tmp_path, "type action moveto(robot, area).\nlocation(R, s).\n"
                              "location(R, s) -o moveto(R, t).\n")
    result = invoke(program, "--world", world)
    assert result.exit_code == 1 and "error[E204]" in result.stderr and "t" in result.stderr


def test_json_output_is_one_object_with_facts_in_rmr_syntax(tmp_path):
    program = write(tmp_path, "type action moveto(robot, area).\nlocation(R, s).\n?location(R, middle).\n"
                              "location(R, L), L = s -o moveto(R, middle).\n"
                              "location(R, L), L = s -o moveto(R, t).\n"
                              "location(R, L), L = middle -o moveto (R, t).\n")
    result = invoke(program, "--robots", 2, "--seed", 5, "--json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["seed"] == 5
    assert data["robots"][0] == {
        "id": "r1", "facts": ["location(r1, t)"], "firings": 2,
        "actions": [{"t": 0.0, "action": "moveto(r1, middle)"},
                    {"t": 1.0, "action": "moveto(r1, t)"}],
        "goals": [{"goal": "location(r1, middle)", "reached": True}]}
    assert set(data) >= {"seed", "robots", "assertions", "network"}
    assert data["network"]["sent"] == 0


def test_trace_has_one_json_line_per_event(tmp_path):
    from tests.vm.support import SAMPLES
    trace = tmp_path / "trace.jsonl"
    result = invoke(SAMPLES / "time_assertion.rmr", "--robots", 2, "--trace", trace)
    assert result.exit_code == 0
    events = [json.loads(line) for line in trace.read_text().splitlines()]
    kinds = {e["event"] for e in events}
    assert {"fire", "insert", "action", "timer", "assert_met"} <= kinds
    fire = next(e for e in events if e["event"] == "fire")
    assert fire["line"] > 0 and fire["rule"].startswith("rule")
    result = invoke(SAMPLES / "token_ring.rmr", "--robots", 4, "--loss", 0.3, "--seed", 2,
                    "--trace", trace)
    kinds = {json.loads(line)["event"] for line in trace.read_text().splitlines()}
    assert {"send", "deliver", "remove", "lost", "retransmit"} <= kinds


def test_trace_shows_a_violation(tmp_path):
    from tests.vm.support import SAMPLES
    trace = tmp_path / "trace.jsonl"
    world = write(tmp_path, "[motion]\nmoveto_seconds = 30\n", "slow.toml")
    result = invoke(SAMPLES / "time_assertion.rmr", "--robots", 1, "--world", world,
                    "--trace", trace, "--json")
    assert result.exit_code == 0
    assert json.loads(result.stdout)["assertions"][0]["violated"] == 1
    violated = [json.loads(x) for x in trace.read_text().splitlines()
                if json.loads(x)["event"] == "assert_violated"]
    assert [v["t"] for v in violated] == [10.0]


def test_until_bounds_virtual_time(tmp_path):
    from tests.vm.support import SAMPLES
    result = invoke(SAMPLES / "s_to_t_moveto.rmr", "--robots", 1, "--until", 0.5, "--json")
    data = json.loads(result.stdout)
    assert data["time"] == 0.5
    assert data["robots"][0]["facts"] == []      # still moving to middle
    assert [a["action"] for a in data["robots"][0]["actions"]] == ["moveto(r1, middle)"]


def test_bytecode_runs_like_its_source(tmp_path):
    from tests.vm.support import SAMPLES, sample
    rmrb = tmp_path / "s.rmrb"
    rmrb.write_bytes(encode(lower(checked(sample("s_to_t_moveto.rmr"),
                                          str(SAMPLES / "s_to_t_moveto.rmr")))))
    a = invoke(rmrb, "--robots", 3, "--seed", 9, "--json")
    b = invoke(SAMPLES / "s_to_t_moveto.rmr", "--robots", 3, "--seed", 9, "--json")
    assert a.exit_code == 0 and a.stdout == b.stdout


def test_corrupt_bytecode_is_refused_cleanly(tmp_path):
    bad = tmp_path / "bad.rmrb"
    bad.write_bytes(b"RMRB" + b"\x00" * 60)
    result = invoke(bad)
    assert result.exit_code == 1 and "error[E1" in result.stderr
    assert "Traceback" not in result.output


def test_a_scenario_file_names_program_robots_and_network(tmp_path):
    from tests.vm.support import SAMPLES
    scenario = write(tmp_path, f'program = "{SAMPLES / "token_ring.rmr"}"\n'
                               'robots = ["r1", "r2", "r3", "r4"]\nseed = 4\n'
                               '[network]\nloss = 0.2\nlatency_ms = 20\n', "ring.toml")
    result = invoke(scenario, "--json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["seed"] == 4 and [r["id"] for r in data["robots"]] == ["r1", "r2", "r3", "r4"]
    assert "!holder(r1)" in data["robots"][0]["facts"]
    bad = write(tmp_path, 'program = "x.rmr"\nrobotz = 3\n', "bad.toml")
    result = invoke(bad)
    assert result.exit_code == 1 and "error[E207]" in result.stderr and "robotz" in result.stderr


def test_the_robot_profile_gives_the_fact_store_capacity(tmp_path):
    path = write(tmp_path, GROWTH)
    result = invoke(path, "--robots", 1, "--profile", "kilobot", "--json")
    assert result.exit_code == 1
    error = json.loads(result.stdout)["robots"][0]["error"]
    assert error["code"] == "E202" and "16 facts" in error["message"] and error["line"] == 2
    assert invoke(path, "--robots", 1, "--profile", "kilobot", "--capacity", 40,
                  "--json").stderr.count("40 facts") == 1
