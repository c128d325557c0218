"""Incremental matching (rmr/vm/matches.py, docs/runtime.md "Matching"):
the canonical order and the draws over large match sets, the work
accounting both engines share, and the limits that bound wall time."""

from __future__ import annotations

from hypothesis import given, settings, strategies as st

from rmr.vm.machine import DEFAULT_WORK_BUDGET
from rmr.vm.matches import Ordered
from rmr.vm.values import Prng
from tests.vm import test_laws
from tests.vm.support import compile_text, run, single

JOBS = "type job(robot, int).\njob(R, I) -o done(R, I).\n"


def test_pending_jobs_are_drawn_uniformly_in_canonical_order(monkeypatch):
    """K jobs, more than a plain list holds before it becomes a SortedList
    (its limit lowered to 256 here): firing i draws below(jobs left) and
    takes that job in stamp order."""
    monkeypatch.setattr(Ordered, "LARGE", 256)
    k = 1500
    fired = []
    vm = single(JOBS, seed=7,
                observe=lambda kind, **f: fired.append(f["match"][0]) if kind == "fire" else None)
    for i in range(k):
        vm.insert_fact("job", ("r1", i))
    assert type(vm.matching.sets[0].order.items) is not list       # the SortedList path
    assert vm.compute_predicate() == k
    prng, left, expected = Prng(7), list(range(k)), []
    while left:
        expected.append(f"job(r1, {left.pop(prng.below(len(left)) if len(left) > 1 else 0)})")
    assert fired == expected
    assert sorted(vm.facts()) == sorted(f"done(r1, {i})" for i in range(k))


@settings(max_examples=60, deadline=None)
@given(ops=st.lists(st.tuples(st.booleans(), st.integers(0, 40)), max_size=200),
       large=st.integers(1, 8))
def test_an_ordered_list_is_a_sorted_list_across_its_size_limit(ops, large):
    saved = Ordered.LARGE
    Ordered.LARGE = large
    try:
        ordered, model = Ordered(), []
        for add, x in ops:
            if add and x not in model:
                ordered.add(x)
                model.append(x)
            elif not add and x in model:
                ordered.remove(x)
                model.remove(x)
            model.sort()
            assert list(ordered) == model and len(ordered) == len(model)
            assert all(ordered[i] == v for i, v in enumerate(model))
            assert (x in ordered) == (x in model)
    finally:
        Ordered.LARGE = saved


def test_the_maintained_matches_law_holds_when_every_list_is_large():
    saved = Ordered.LARGE
    Ordered.LARGE = 1
    try:
        test_laws.test_maintained_matches_are_a_full_enumeration_in_canonical_order()
    finally:
        Ordered.LARGE = saved


# ------------------------------------------------------------------ work accounting

def test_join_work_counts_the_candidates_after_the_new_fact_restriction():
    """Inserting p1, p2, p3 into `p(R, X), p(R, Y), X < Y :- ...`: the first
    copy of f is joined with pattern k taking only f (0 or 1 candidate) and
    earlier patterns of p excluding f; later patterns take the whole bucket.
        p1: k=0: 1 + 1;   k=1: 0 (pattern 0 has no fact but p1)        = 2
        p2: k=0: 1 + 2;   k=1: 1 + 1                                   = 5
        p3: k=0: 1 + 3;   k=1: 2 + (1 + 1)                             = 8"""
    vm = single("type p(robot, int).\np(R, X), p(R, Y), X < Y :- q(R, X, Y).\n")
    for i in (1, 2, 3):
        vm.insert_fact("p", ("r1", i))
    assert vm.matching.work == 15
    rule = vm.program.rules[0]
    assert [tuple(f[1] for _, f in m) for _, _, m in vm.matching.of(rule, False)] == [
        (1, 2), (1, 3), (2, 3)]
    assert vm.compute_predicate() == 3
    assert vm.matching.work == 0                        # reset at quiescence
    assert sorted(vm.facts()) == ["p(r1, 1)", "p(r1, 2)", "p(r1, 3)",
                                  "q(r1, 1, 2)", "q(r1, 1, 3)", "q(r1, 2, 3)"]


def test_a_second_copy_rebuilds_only_rules_that_consume_the_predicate_twice():
    vm = single("type p(robot, int).\np(R, X), p(R, Y) -o pair(R, X, Y).\n"
                "p(R, X), !p(R, Y) -o one(R, X, Y).\n")
    vm.insert_fact("p", ("r1", 1))
    # rule 0 needs two copies: no match yet; rule 1 reads the same copy twice
    pair, one = vm.program.rules
    assert len(vm.matching.of(pair, False)) == 0 and len(vm.matching.of(one, False)) == 1
    before = vm.matching.work
    vm.insert_fact("p", ("r1", 1))
    # the rebuild of rule 0 enumerates: pattern 0 (1 fact), pattern 1 (1 fact)
    assert vm.matching.work - before == 2
    assert len(vm.matching.of(pair, False)) == 1 and len(vm.matching.of(one, False)) == 1
    assert vm.retract_fact("p", ("r1", 1))
    assert len(vm.matching.of(pair, False)) == 0 and len(vm.matching.of(one, False)) == 1


def test_a_loop_stops_at_the_firing_the_work_accounting_says():
    """`spin(R) -o spin(R).` costs 1 at start (the join of spin) and 2 per
    firing (the firing, the join of the new spin): with budget 1,000 the
    join of firing 500 makes 1,001 > 1,000."""
    vm = single("spin(R).\nspin(R) -o spin(R).\n", work_budget=1000)
    assert vm.matching.work == 1
    try:
        vm.compute_predicate()
    except Exception as fault:
        assert getattr(fault, "code", None) == "E203" and fault.where.line == 2
    else:
        raise AssertionError("no E203")
    assert vm.firings == 500 and vm.fault is not None
    assert vm.compute_predicate() == 0                 # a stopped robot stays stopped


# ------------------------------------------------------------------ limits (issue #11 H4)

def test_a_chain_of_20000_rules_runs_to_its_last_fact():
    n = 20_000
    text = "a0(r1).\n" + "".join(f"a{i}(R) -o a{i + 1}(R).\n" for i in range(n))
    result = run(compile_text(text), robots=1)
    robot = result.robot("r1")
    assert not result.faults and robot.firings == n and robot.facts == [f"a{n}(r1)"]


def test_a_rule_that_refires_forever_ends_with_e203_under_the_default_budget():
    result = run("p(R).\np(R) -o p(R).\n", robots=1)
    (fault,) = result.faults
    assert fault.code == "E203" and fault.where.line == 2
    assert f"{DEFAULT_WORK_BUDGET}" in fault.message
    assert result.robot("r1").firings == DEFAULT_WORK_BUDGET // 2
