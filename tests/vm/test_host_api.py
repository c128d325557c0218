"""The VM as a library object, driven by a host (thesis Fig. 3.5/3.6)."""

from __future__ import annotations

import pytest

from rmr.vm.errors import VMFault
from tests.vm.support import compile_text, single

PROGRAM = """
type action moveto(robot, area).
type action beep(robot).
!buddy(r1, r2).
obstacle(R, X, Y), !buddy(R, B) -o moveto(R, away), warned(B, R).
location(R, away) -o safe(R).
assert(safe(R), location(R, home), 5, beep(R)).
"""


@pytest.fixture(scope="module")
def program():
    return compile_text(PROGRAM)


def test_sensed_fact_fires_rules_and_hands_out_actions_and_messages(program):
    vm = single(program)
    vm.insert_fact("obstacle", ("r1", 0.5, 0.25))
    assert vm.compute_predicate() == 1
    outputs = vm.take_outputs()
    assert [(o.kind, program.fact_text(o.pred, o.args), o.to) for o in outputs] == [
        ("action", "moveto(r1, away)", None),
        ("send", "warned(r2, r1)", "r2")]
    assert vm.take_outputs() == []


def test_action_completion_inserts_what_it_ensures_and_arms_assertions(program):
    vm = single(program)
    vm.now = 1000
    vm.complete_action(program.pred_by_name["moveto"], ("r1", "away"))
    vm.compute_predicate()
    assert vm.has_fact("safe") and vm.facts() == ["!buddy(r1, r2)", "safe(r1)"]
    assert vm.next_deadline() == 6000
    vm.fire_timers(5999)
    assert vm.take_outputs() == []
    vm.fire_timers(6000)
    (beep,) = vm.take_outputs()
    assert program.fact_text(beep.pred, beep.args) == "beep(r1)"
    assert vm.assertion_counts[0].violated == 1 and vm.next_deadline() is None


def test_finish_before_the_deadline_discharges(program):
    vm = single(program)
    vm.insert_fact("safe", ("r1",))
    vm.now = 4000
    vm.insert_fact("location", ("r1", "home"))
    assert vm.assertion_counts[0].met == 1 and vm.next_deadline() is None


def test_host_retracts_sensed_facts_but_never_persistent_ones(program):
    vm = single(program)
    vm.insert_fact("obstacle", ("r1", 1.0, 1.0))
    assert vm.retract_fact("obstacle", ("r1", 1.0, 1.0)) is True
    assert vm.retract_fact("obstacle", ("r1", 1.0, 1.0)) is False
    assert vm.compute_predicate() == 0
    with pytest.raises(VMFault) as e:
        vm.retract_fact("buddy", ("r1", "r2"))
    assert e.value.code == "E205"
    assert "!buddy(r1, r2)" in vm.facts()


def test_a_robot_only_gets_its_own_initial_facts(program):
    assert "!buddy(r1, r2)" in single(program, robot="r1").facts()
    assert single(program, robot="r2").facts() == []


def test_a_program_the_vm_cannot_run_is_refused_at_load_E201(tmp_path, monkeypatch):
    """The verifier already refuses a rule body with no MATCH; a host that
    hands the VM such a program anyway (built in memory, not decoded) gets
    a LoadError, which `rmr run` reports as E201."""
    import dataclasses

    import rmr.codegen.decode as decode_module
    from rmr.cli.run_cmd import RunError, load_program
    from rmr.diagnostics.render import Renderer
    from rmr.vm.errors import LoadError
    from rmr.vm.machine import LoadedProgram

    good = compile_text("p(r1).\np(r1) -o q(r1).\n").ir
    rules = list(good.rules)
    rules[0] = dataclasses.replace(rules[0], body=())
    bad = dataclasses.replace(good, rules=tuple(rules))
    with pytest.raises(LoadError, match="matches no fact"):
        LoadedProgram(bad)
    source = tmp_path / "p.rmr"
    source.write_text("p(r1).\np(r1) -o q(r1).\n")
    monkeypatch.setattr(decode_module, "decode", lambda data: bad)
    with pytest.raises(RunError) as e:
        load_program(str(source), Renderer())
    assert e.value.code == "E201" and "matches no fact" in e.value.message


def test_completion_inserts_ensured_constants_too():
    program = compile_text("type action settle(robot R, atom How) ensures placed(R, done), "
                           "how(R, How).\ntype placed(robot, atom). type how(robot, atom).\n"
                           "placed(R, done), how(R, H) -o settled(R, H).\n")
    vm = single(program)
    vm.complete_action(program.pred_by_name["settle"], ("r1", "slowly"))
    vm.compute_predicate()
    assert vm.facts() == ["settled(r1, slowly)"]


def test_a_host_sees_assertions_arm_and_rearm(program):
    vm = single(program)
    seq = vm.arming_seq
    assert vm.armed() == []
    vm.now = 1000
    vm.insert_fact("safe", ("r1",))
    ((aid, key, generation, deadline),) = vm.armed()
    assert (aid, generation, deadline) == (0, 0, 6000) and vm.arming_seq > seq
    seq = vm.arming_seq
    vm.now = 2000
    vm.insert_fact("safe", ("r1",))          # the same start again re-arms it
    assert [(g, d) for _, _, g, d in vm.armed()] == [(1, 7000)] and vm.arming_seq > seq
    vm.insert_fact("location", ("r1", "home"))
    assert vm.armed() == []
