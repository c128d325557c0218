"""The thesis' programs behave as chapter 3 says, on every seed."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

from rmr.fleet.world import World
from tests.vm.support import compile_text, run, sample

SEEDS = range(40)


@pytest.fixture(scope="module")
def fig33():
    return compile_text(sample("s_to_t.rmr"), "s_to_t.rmr")


@pytest.fixture(scope="module")
def fig34():
    return compile_text(sample("s_to_t_moveto.rmr"), "s_to_t_moveto.rmr")


def without_goal(text: str) -> str:
    stripped = re.sub(r"^\?location\(R, middle\)\.$", "", text, flags=re.M)
    assert stripped != text
    return stripped


def visited(trace, robot):
    return [e["fact"] for e in trace if e["event"] == "insert" and e["robot"] == robot
            and e["fact"].startswith("location(")]


@pytest.mark.parametrize("seed", SEEDS)
def test_fig_3_3_every_robot_visits_middle_and_ends_at_t(fig33, seed):
    trace = []
    result = run(fig33, robots=4, seed=seed, trace=trace.append)
    for r in result.robots:
        assert visited(trace, r.id) == [f"location({r.id}, s)", f"location({r.id}, middle)",
                                        f"location({r.id}, t)"]
        assert r.facts == [f"location({r.id}, t)"]


@pytest.mark.parametrize("seed", SEEDS)
def test_fig_3_4_every_robot_moves_through_middle_to_t(fig34, seed):
    result = run(fig34, robots=4, seed=seed)
    for r in result.robots:
        assert [a["action"] for a in r.actions] == [f"moveto({r.id}, middle)",
                                                   f"moveto({r.id}, t)"]
        assert r.facts == [f"location({r.id}, t)"]
    assert result.time_ms == 2000        # two moves of the default 1 s each


@pytest.mark.parametrize("name", ["s_to_t.rmr", "s_to_t_moveto.rmr"])
def test_without_the_goal_both_paths_occur_across_seeds(name):
    program = compile_text(without_goal(sample(name)), name)
    paths = set()
    for seed in SEEDS:
        trace = []
        result = run(program, robots=2, seed=seed, trace=trace.append)
        for r in result.robots:
            assert r.facts == [f"location({r.id}, t)"]
            paths.add("middle" if f"location({r.id}, middle)" in visited(trace, r.id)
                      else "direct")
    assert paths == {"middle", "direct"}


def test_comprehension_derives_ready_at_every_robot_with_an_edge():
    result = run(sample("comprehension.rmr"), robots=4, seed=3)
    facts = {r.id: r.facts for r in result.robots}
    assert "!acknowledged(r2, r1)" in facts["r2"]
    assert "!acknowledged(r4, r1)" in facts["r4"]
    assert not any("acknowledged" in f for f in facts["r1"] + facts["r3"])
    assert "online(r1, l1)" in facts["r1"]          # `:-` consumes nothing
    assert result.network["sent"] == 2              # ready(r2, r1) and ready(r4, r1)


def test_time_assertion_is_met_when_the_robot_reaches_the_line_in_time():
    result = run(sample("time_assertion.rmr"), robots=3, seed=0)
    (a,) = result.assertions
    assert (a["met"], a["violated"], a["pending"]) == (3, 0, 0)
    assert not any(x["action"].startswith("broadcast") for r in result.robots for x in r.actions)


def test_time_assertion_violation_fires_when_the_deadline_passes():
    slow = World(moveto_seconds=25.0)               # the line is 25 s away; deadline 10 s
    trace = []
    result = run(sample("time_assertion.rmr"), robots=3, seed=0, world=slow, trace=trace.append)
    (a,) = result.assertions
    assert (a["met"], a["violated"]) == (0, 3)
    for r in result.robots:
        assert {"t": 10.0, "action": f"broadcast({r.id})"} in r.actions
    violations = [e for e in trace if e["event"] == "assert_violated"]
    assert [e["t"] for e in violations] == [10.0, 10.0, 10.0]
    # broadcast is not a host action: recorded, no effect, one warning for the name
    assert sum("broadcast" in w for w in result.warnings) == 1


def test_time_assertion_before_the_deadline_is_pending():
    result = run(sample("time_assertion.rmr"), robots=2, world=World(moveto_seconds=25.0),
                 until_ms=9_999)
    (a,) = result.assertions
    assert (a["met"], a["violated"], a["pending"]) == (0, 0, 2)


def test_a_finish_exactly_at_the_deadline_meets_it():
    on_time = World(moveto_seconds=10.0)
    (a,) = run(sample("time_assertion.rmr"), robots=2, world=on_time).assertions
    assert (a["met"], a["violated"]) == (2, 0)



@pytest.mark.parametrize("engine", ["py", "c"])
def test_a_comprehension_match_skips_when_an_earlier_one_took_a_copy_it_needs(tmp_path, engine):
    """`a(R, 1)` has two copies: the first match (a(2), a(1)) takes one, so the
    later match (a(1), a(1)), which needs two, is skipped. The Python VM used
    to remove a fact that was gone (exit 3) and the C VM to fire the match."""
    from rmr.vm import engine as engines
    if not engines.available(engine):
        pytest.skip(engines.unavailable_reason(engine))
    src = tmp_path / "p.rmr"
    src.write_text("a(R, 2). a(R, 1). a(R, 1). go(R).\n"
                   "go(R) -o {X, Y | a(R, X), a(R, Y) | c(R, X)}.\n")
    r = subprocess.run([sys.executable, "-m", "rmr.cli.rmr", "run", str(src), "--robots", "1",
                        "--engine", engine, "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert sorted(json.loads(r.stdout)["robots"][0]["facts"]) == ["a(r1, 1)", "c(r1, 2)"]
