"""`rmr run` reports goals and assertions, and `--strict` turns an incomplete
run into exit status 1. Each program under tests/cli/strict/ states, in
comments, how it is run and what both modes must report:

    // run: --robots 2 --until 5
    // expect-exit: 0                 plain `rmr run`
    // expect-strict-exit: 1          `rmr run --strict`
    // expect-strict: <one line>      exactly the `strict: ...` lines on stderr
    // expect-goal: r1 arrived(r1) open
"""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import pytest
from click.testing import CliRunner

from rmr.cli.rmr import rmr

HERE = Path(__file__).parent
PROGRAMS = sorted((HERE / "strict").glob("*.rmr"))
SAMPLE = HERE.parents[1] / "samples" / "s_to_t_moveto.rmr"


def directives(path: Path, name: str) -> list[str]:
    return re.findall(rf"(?m)^//\s*{name}:\s*(.*?)\s*$", path.read_text())


def invoke(*args: str):
    return CliRunner(env={"COLUMNS": "200"}).invoke(rmr, ["run", *args])


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: p.stem)
def test_strict_exit_status_and_reasons(path):
    run = shlex.split(directives(path, "run")[0])
    plain = invoke(str(path), *run)
    assert plain.exit_code == int(directives(path, "expect-exit")[0]), plain.output
    assert "strict:" not in plain.stderr
    strict = invoke(str(path), *run, "--strict")
    assert strict.exit_code == int(directives(path, "expect-strict-exit")[0]), strict.output
    said = [line[len("strict: "):] for line in strict.stderr.splitlines()
            if line.startswith("strict: ")]
    assert said == directives(path, "expect-strict")


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: p.stem)
def test_json_carries_goals_and_the_strict_verdict(path):
    run = shlex.split(directives(path, "run")[0])
    r = invoke(str(path), *run, "--json")
    out = json.loads(r.stdout)
    assert out["strict_failures"] == directives(path, "expect-strict")
    goals = {(robot["id"], g["goal"]): g["reached"] for robot in out["robots"]
             for g in robot["goals"]}
    for line in directives(path, "expect-goal"):
        rid, goal, state = re.fullmatch(r"(\S+) (.+) (open|reached)", line).groups()
        assert goals[(rid, goal)] == (state == "reached")


def test_summary_table_shows_goals_and_assertions():
    r = invoke(str(HERE / "strict" / "violated_assertion.rmr"), "--robots", "1")
    assert "goals" in r.stdout and "time assertions" in r.stdout
    row = next(line for line in r.stdout.splitlines() if "assert(off" in line)
    assert re.search(r"│\s+8 │\s+0 │\s+1 │\s+0 │", row), row     # line, met, violated, pending
    r = invoke(str(HERE / "strict" / "open_goal.rmr"), "--robots", "2")
    assert re.search(r"open\s+arrived\(r1\)", r.stdout)


def test_time_limit_named_in_the_table_title():
    r = invoke(str(HERE / "strict" / "time_limit.rmr"), "--robots", "1", "--until", "5")
    assert "virtual time 5 s (stopped at the time limit)" in r.stdout


def test_large_fleet_summary_aggregates_beyond_a_screenful():
    from rmr.cli.run_cmd import SCREENFUL
    n = SCREENFUL + 13
    r = invoke(str(SAMPLE), "--robots", str(n))
    assert r.exit_code == 0
    listed = set(re.findall(r"(?m)^│ (r\d+) ", r.stdout))
    assert listed == {f"r{i}" for i in range(1, SCREENFUL + 1)}
    assert "13 robots (r21, r22, r23, ...)" in r.stdout
    assert "location(R, t)" in r.stdout                 # each robot's own name read as R
    assert "13 more robots aggregated" in r.stdout
    every = invoke(str(SAMPLE), "--robots", str(n), "--all")
    ids = [line.split(" | ")[0] for line in every.stdout.splitlines()[1:] if " | " in line]
    assert ids == [f"r{i}" for i in range(1, n + 1)]
    assert "r33 | reached location(r33, middle) | 0s moveto(r33, middle); 1s moveto(r33, t)" \
        in every.stdout


def test_aggregate_rows_group_robots_that_ended_alike():
    from rmr.cli.run_cmd import aggregate_rows
    from rmr.fleet.fleet import RobotReport

    def report(rid, area):
        return RobotReport(rid, [f"location({rid}, {area})"], [], 1, None,
                           [{"goal": f"location({rid}, t)", "reached": area == "t"}])
    rows = aggregate_rows([report("r1", "t"), report("r2", "s"), report("r3", "t"),
                           report("r10", "t")])
    assert [row[0] for row in rows] == ["3 robots (r1, r3, r10)", "1 robots (r2)"]
    assert rows[0][3] == "location(R, t)" and "reached" in rows[0][1]
    assert "open" in rows[1][1]
