"""Lowering laws, stated on the node IR (not on text)."""

from __future__ import annotations

from rmr.codegen import format as fmt
from rmr.codegen import ir
from rmr.codegen.driver import compile_source
from tests.codegen.support import ROOT, compile_rel, compiled_ok


def pred(p: ir.Program, name: str) -> ir.Predicate:
    pid = p.predicate_id(name)
    assert pid is not None, name
    return p.predicates[pid]


def emits(items):
    for item in items:
        if isinstance(item, ir.Emit):
            yield item
        else:
            yield from emits(item.head)


def test_thesis_comprehension_sends_from_A_to_each_B():
    p = compile_rel(ROOT / "samples" / "comprehension.rmr").program
    online = pred(p, "online").id
    rule = next(r for r in p.rules if r.body and r.body[0].pred == online)
    assert not rule.linear and rule.home == 0
    (comp,) = rule.head
    assert isinstance(comp, ir.Comprehension)
    (edge_match,) = comp.body
    assert edge_match.pred == pred(p, "edge").id and edge_match.args[0] == ir.Eq(rule.home)
    b_reg = edge_match.args[1].reg
    (send,) = comp.head
    assert send.kind == "SEND" and send.pred == pred(p, "ready").id
    assert send.code == (ir.Instr("PUSH_VAR", b_reg), ir.Instr("PUSH_VAR", rule.home))


def test_body_spanning_two_robots_becomes_relay_at_B_and_local_rule_at_A():
    p = compile_rel(ROOT / "samples" / "relay.rmr").program
    user = [r for r in p.rules if not r.generated]
    generated = [r for r in p.rules if r.generated]
    assert len(user) == 1 and len(generated) == 2 and all(r.source == 0 for r in generated)
    (rule,) = user
    ship = [m for m in rule.body if isinstance(m, ir.Match) and p.predicates[m.pred].generated]
    assert len(ship) == 1 and not ship[0].consume and ship[0].args[0] == ir.Eq(rule.home)
    free = pred(p, "free").id
    assert all(m.pred != free for m in rule.body if isinstance(m, ir.Match))
    relay = next(r for r in generated if any(isinstance(m, ir.Match) and m.pred == free for m in r.body))
    (send,) = relay.head
    assert send.kind == "SEND" and send.pred == ship[0].pred
    assert p.predicates[send.pred].persistent and p.predicates[send.pred].generated
    # the relay runs at B: its home is the owner of the free fact it matches
    free_match = next(m for m in relay.body if isinstance(m, ir.Match) and m.pred == free)
    assert free_match.args[0] == ir.Eq(relay.home) and not free_match.consume
    # A's link is not known at B: a reverse-link rule at A sends it over first
    reverse = next(r for r in generated if r is not relay)
    assert reverse.body[0].pred == pred(p, "edge").id and reverse.head[0].kind == "SEND"
    assert relay.body[0].pred == reverse.head[0].pred
    assert p.debug.rules[relay.id].name == "relay of rule 0 at B"


def test_link_owned_by_the_remote_robot_needs_no_reverse_link():
    p = compiled_ok("""!edge(r2, r1). waiting(r1). free(r2, middle).
        waiting(A), !edge(B, A), !free(B, X) -o moveto(A, X).""").program
    generated = [r for r in p.rules if r.generated]
    assert len(generated) == 1
    assert [p.predicate_name(m.pred) for m in generated[0].body] == ["edge", "free"]


def test_neighbor_is_symmetric_and_needs_no_reverse_link():
    p = compiled_ok("""waiting(r1). free(r2, middle).
        waiting(A), neighbor(A, B), !free(B, X) -o moveto(A, X).""").program
    (relay,) = [r for r in p.rules if r.generated]
    first = relay.body[0]
    assert p.predicate_name(first.pred) == "neighbor" and first.args[0] == ir.Bind(relay.home)


def test_initial_fact_owner_variable_means_every_robot_constant_one_robot():
    p = compiled_ok("location(R, s). location(r3, t). !id(r2, 7).").program
    owners = [(p.predicate_name(f.pred), f.owner and p.constant_value(f.owner)) for f in p.facts]
    assert owners == [("location", None), ("location", "r3"), ("id", "r2")]
    assert p.constant_value(p.facts[2].args[0]) == 7


def test_goal_analysis_sees_through_ensures():
    p = compile_rel(ROOT / "samples" / "s_to_t_moveto.rmr").program
    assert [r.goals for r in p.rules] == [(0,), (), ()]
    p = compile_rel(ROOT / "samples" / "s_to_t.rmr").program
    assert [r.goals for r in p.rules] == [(0,), (), ()]


def test_goal_analysis_ignores_sends_and_unrelated_constants():
    p = compiled_ok("""!next(r1, r2). token(r1).
        token(A), !next(A, B) -o token(B).
        token(A) -o !held(A, two).
        token(A) -o !held(A, one).
        ?token(r2). ?held(R, one).""").program
    assert [r.goals for r in p.rules] == [(), (), (1,)]


def test_head_owned_elsewhere_is_a_send_and_local_is_a_fact():
    p = compile_rel(ROOT / "samples" / "token_ring.rmr").program
    assert [e.kind for r in p.rules for e in emits(r.head)] == ["SEND", "FACT"]


def test_time_assertion_descriptor():
    p = compile_rel(ROOT / "samples" / "time_assertion.rmr").program
    (a,) = p.assertions
    assert a.deadline_ms == 10_000 and a.deadline_reg is None
    assert p.predicate_name(a.start.pred) == "offline" and p.predicate_name(a.finish.pred) == "online"
    assert a.finish.args == (ir.Eq(0), ir.Eq(1))
    (v,) = a.violation
    assert v.kind == "ACTION" and p.predicate_name(v.pred) == "broadcast"


def test_deadlines_in_milliseconds_or_from_a_register():
    p = compiled_ok("""type action beep(robot).
        job(R, 3). assert(job(R, D), !done(R), 0.25, beep(R)).
        assert(job(R, D), !done(R), D, beep(R)).
        job(R, N) -o !done(R).""").program
    first, second = p.assertions
    assert (first.deadline_ms, first.deadline_reg) == (250, None)
    assert second.deadline_ms == 0 and second.reg_types[second.deadline_reg] == "int"


def test_guard_binding_and_arithmetic_are_typed():
    p = compiled_ok("""w(R, 2.5). c(R, 1).
        w(R, W), c(R, N), V = W * 2.0, M = N + 1, V > 1.0 -o w(R, V), c(R, M).""").program
    ops = [i.op for g in p.rules[0].body if isinstance(g, ir.Guard) for i in g.code]
    assert "MUL_F" in ops and "ADD_I" in ops and "GT_F" in ops


def test_guard_never_runs_before_its_source_position():
    p = compiled_ok("""!d(R, 1). !a(R, 0).
        !d(R, X), !a(R, X), W = 10 / X -o ok(R, W).""").program
    kinds = [type(b).__name__ for b in p.rules[0].body]
    assert kinds == ["Match", "Match", "Guard"]


def test_arity_beyond_the_format_is_refused_by_the_checker():
    args = ", ".join(["int"] * 33)
    c = compile_source(f"type wide(robot, {args}).\n")
    assert not c.ok and [d.code for d in c.diagnostics if d.is_error] == ["E014"]


def test_E114_fact_two_links_away():
    c = compile_source("""!edge(r1, r2). !edge(r2, r3). go(r1). !far(r3, 1).
        go(A), !edge(A, B), !edge(B, C), !far(C, N) -o got(A, N).""")
    errors = [d for d in c.diagnostics if d.is_error]
    assert [d.code for d in errors] == ["E114"] and errors[0].span.line == 2
    assert "far" in errors[0].message


def test_generated_names_never_clash_with_user_names():
    p = compile_rel(ROOT / "samples" / "relay.rmr").program
    names = p.debug.predicate_names
    assert len(set(names)) == len(names)


def test_stdlib_paths_do_not_depend_on_the_checkout():
    p = compile_rel(ROOT / "tests" / "programs" / "valid" / "formation_include.rmr").program
    assert all(not f.startswith("/") for f in p.debug.files)


def test_E114_comprehension_over_another_robots_facts():
    c = compile_source("""!edge(r1, r2). go(r1). !item(r2, 1).
        go(A), !edge(A, B) -o {N | !item(B, N) | got(A, N)}.""")
    errors = [d for d in c.diagnostics if d.is_error]
    assert [d.code for d in errors] == ["E114"] and "comprehension" in errors[0].message


def test_a_leading_constant_guard_does_not_hide_the_home_robot():
    p = compiled_ok("""!next(r1, r2). go(r1).
        1 < 2, go(A), !next(A, B) -o went(B), here(A).""").program
    (rule,) = p.rules
    assert isinstance(rule.body[0], ir.Guard) and rule.home == 0
    assert [e.kind for e in rule.head] == ["SEND", "FACT"]


def test_an_ensures_constant_is_kept_and_seen_by_goal_analysis():
    p = compiled_ok("""type action settle(robot R, atom How) ensures placed(R, done), how(R, How).
        type placed(robot, atom). type how(robot, atom).
        go(R). ?placed(R, done).
        go(R) -o settle(R, slowly).
        go(R) -o wait(R).""").program
    (settle,) = [a for a in p.actions if p.predicate_name(a.pred) == "settle"]
    placed, how = settle.ensures
    assert p.predicate_name(placed.pred) == "placed" and placed.params[0] == 0
    assert placed.params[1] & fmt.ENSURE_CONST
    assert p.constant_value(placed.params[1] & ~fmt.ENSURE_CONST) == "done"
    assert how.params == (0, 1)
    assert [r.goals for r in p.rules] == [(0,), ()]


def test_E113_still_guards_what_the_checker_would_miss(monkeypatch):
    """The lowering keeps its own check (E113) behind the checker's (E014)."""
    from rmr.typecheck import limits
    monkeypatch.setattr(limits, "MAX_ARITY", 64)
    args = ", ".join(["int"] * 33)
    c = compile_source(f"type wide(robot, {args}).\n")
    assert not c.ok and [d.code for d in c.diagnostics if d.is_error] == ["E113"]
