"""The checker on hand-made programs with known answers.

Each program under tests/verify/programs/ states, in comments, how it is
checked and every verdict the checker must give:

    // verify: --robots 3 [--action-time NAME=MIN..MAX]
    // expect: NAME holds
    // expect: NAME fails CODE LENGTH [loop K]     (shortest counterexample)
    // expect-goal: GOAL-ID every|some|none [LENGTH of a run missing it]

and every counterexample must replay (`rmr.verify.replay`, what
`rmr run --replay-choices` runs) to the same violation.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from rmr.verify import ModelConfig, Options, load_source, parse_property, verify
from rmr.verify.canon import Canon
from rmr.verify.model import Model
from rmr.verify.props import Waiting
from rmr.verify.replay import replay

ROOT = Path(__file__).parent / "programs"
PROGRAMS = sorted(ROOT.glob("*.rmr"))
EXPECT = re.compile(r"//\s*expect:\s*(.+?)\s+(holds|fails)(?:\s+(E\d{3})\s+(\d+))?"
                    r"(?:\s+loop\s+(\d+))?\s*$", re.M)
GOAL = re.compile(r"//\s*expect-goal:\s*(\d+)\s+(every|some|none)(?:\s+(\d+))?\s*$", re.M)


def setup(path: Path):
    text = path.read_text()
    args = re.search(r"//\s*verify:(.*)$", text, re.M).group(1)
    robots = int(re.search(r"--robots\s+(\d+)", args).group(1))
    times = {}
    for name, lo, hi in re.findall(r"--action-time\s+(\w+)=([\d.]+)\.\.([\d.]+)", args):
        times[name] = (round(float(lo) * 1000), round(float(hi) * 1000))
    program, diags = load_source(str(path))
    assert program is not None, [str(d.message) for d in diags]
    config = ModelConfig(robots=tuple(f"r{i}" for i in range(1, robots + 1)), action_time=times)
    return text, program, config


def outcome(report):
    verdicts = {v.name: (v.holds, v.code, v.counterexample.length if v.counterexample else None,
                         v.counterexample.loop_from if v.counterexample else None)
                for v in report.verdicts}
    goals = {g.goal: (g.reached, g.counterexample.length if g.counterexample else None)
             for g in report.goals}
    return verdicts, goals


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: p.name)
def test_verdicts_and_shortest_counterexamples(path):
    text, program, config = setup(path)
    report = verify(program, config)
    assert report.complete
    verdicts, goals = outcome(report)
    expected = {name: (kind == "holds", code or None, int(n) if n else None, int(loop) if loop else None)
                for name, kind, code, n, loop in EXPECT.findall(text)}
    assert verdicts == expected
    expected_goals = {int(gid): (how, int(n) if n else None) for gid, how, n in GOAL.findall(text)}
    assert goals == expected_goals


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: p.name)
def test_every_counterexample_replays_to_its_violation(path):
    _, program, config = setup(path)
    report = verify(program, config)
    model = Model(program, config)
    for v in report.verdicts:
        if v.counterexample is None:
            continue
        run = replay(program, config, v.counterexample.labels)
        end = run.state
        if v.name == "quiescence":
            canon = Canon(model, True)
            start = model.initial()
            for label in v.counterexample.labels[:v.counterexample.loop_from]:
                start = model.apply(start, label)
            assert canon.key(start) == canon.key(end)      # the cycle closes
            assert model.labels(end)
        elif v.code == "E501":
            assert any(f.code == v.detail["fault"] for f in end.faulted())
        elif v.code == "E502":
            assert model.labels(end) == []
            assert Waiting(program).waiting(end)
        elif v.code == "E503":
            aid = v.detail["assertion"]
            assert sum(vm.assertion_counts[aid].violated for vm in end.vms.values()) == 1
        else:
            raise AssertionError(f"no replay check for {v.name}")
    for goal in report.goals:
        if goal.counterexample is not None:
            end = replay(program, config, goal.counterexample.labels).state
            if goal.counterexample.loop_from is None:
                assert model.labels(end) == []
            assert any(goal.goal in vm.open_goals for vm in end.vms.values())


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: p.name)
def test_reductions_do_not_change_verdicts(path):
    _, program, config = setup(path)
    base = outcome(verify(program, config, Options(symmetry=False, por=False)))
    for sym, por in ((True, False), (False, True), (True, True)):
        verdicts, goals = outcome(verify(program, config, Options(symmetry=sym, por=por)))
        assert {k: v[:3] for k, v in verdicts.items() if k != "quiescence"} == \
            {k: v[:3] for k, v in base[0].items() if k != "quiescence"}
        assert verdicts["quiescence"][0] == base[0]["quiescence"][0]
        assert {k: v[0] for k, v in goals.items()} == {k: v[0] for k, v in base[1].items()}


def test_clone_strategies_explore_the_same_graph():
    _, program, config = setup(ROOT / "delivery_order.rmr")
    counts = set()
    for clone in ("snapshot", "pickle", "deepcopy", "replay"):
        r = verify(program, config, Options(clone=clone))
        counts.add((len(r.graph.keys), r.graph.transitions, outcome(r)[0]["assertion 0"]))
    assert len(counts) == 1


def test_partial_order_reduction_stays_on_with_properties(tmp_path):
    """Counting steps do not touch `done`: with properties on `done` the
    reduction still prunes them, and every verdict is the one without it."""
    path = tmp_path / "count.rmr"
    path.write_text("c(R, 0).\nc(R, N), N < 3, M = N + 1 -o c(R, M).\nc(R, 3) -o done(R).\n")
    program, _ = load_source(str(path))
    config = ModelConfig(robots=("r1", "r2", "r3"))
    always = [parse_property("always", "not done(r1)")]
    eventually = [parse_property("eventually", "done(R)")]
    runs = {por: verify(program, config, Options(symmetry=False, por=por), always, eventually)
            for por in (False, True)}
    full, reduced = runs[False], runs[True]
    assert reduced.graph.pruned > 0 and len(reduced.graph.keys) < len(full.graph.keys)
    assert [(v.name, v.holds) for v in reduced.verdicts] == \
        [(v.name, v.holds) for v in full.verdicts]
    held = {v.name: v.holds for v in full.verdicts}
    assert held["--always not done(r1)"] is False and held["--eventually done(R)"] is True
    # the shortest counterexample is the one without the reduction
    cex = {v.name: v.counterexample.length for v in runs[True].verdicts if v.counterexample}
    assert cex == {"--always not done(r1)": 4}


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: p.name)
def test_dropping_live_vms_explores_the_same_graph(path, monkeypatch):
    """Local states whose VM was dropped (kept as its pickle) and rebuilt
    give the same states, transitions and verdicts."""
    import rmr.verify.compact as compact

    _, program, config = setup(path)
    before = verify(program, config, Options(symmetry=False, por=False))
    monkeypatch.setattr(compact, "LIVE_VMS", 1)
    after = verify(program, config, Options(symmetry=False, por=False))
    assert (len(after.graph.keys), after.graph.transitions) == \
        (len(before.graph.keys), before.graph.transitions)
    assert outcome(after) == outcome(before)
