"""The VM's semantics, stated as laws and checked on random programs."""

from __future__ import annotations

from collections import Counter

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from rmr.codegen.decode import decode
from rmr.codegen.encode import encode
from rmr.codegen.lower import lower
from rmr.parser import ast as A
from rmr.typecheck import check_source
from rmr.vm.errors import VMFault
from rmr.vm.machine import VM, LoadedProgram
from tests.vm.oracle import Oracle
from tests.vm.programs import program
from tests.vm.support import compile_text, run, sample

MAX_FIRINGS = 40
LAW = settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def prepare(text):
    checked = check_source(text, "law.rmr")
    assert checked.ok, text
    return checked, LoadedProgram(decode(encode(lower(checked))))


def view(vm: VM, checked) -> Oracle:
    """An oracle whose state is the VM's current state (store, open goals, fired)."""
    o = Oracle(checked, vm.robot, 0)
    names = vm.program.names
    o.tables = {name: {} for name in checked.predicates}
    for pred, fact, n in vm.store.items():
        o.tables[names[pred]][fact] = n
    o.goals = [(names[g[1]], vm.open_goals[g[0]]) for g in vm.program.goals
               if g[0] in vm.open_goals]
    for rule in vm.program.rules:
        src = vm.program.ir.rules[rule.id].source
        o.fired[src] = {tuple((names[p], f) for p, f in m) for m in vm.matching.fired.get(rule.id, ())}
    return o


def steps(checked, loaded, seed, check=None):
    """Step the VM firing by firing; `check(vm, rule, frame, matched, before)` per firing."""
    vm = VM(loaded, "r1", seed, observe=lambda *a, **k: None)
    try:
        vm.start(0)
    except VMFault:
        return vm, False
    for _ in range(MAX_FIRINGS):
        try:
            choice = vm.select_one_rule()
        except VMFault:
            return vm, False
        if choice is None:
            return vm, True
        before = Counter({(p, f): n for p, f, n in vm.store.items()})
        events = []
        vm.observe = lambda kind, **fields: events.append((kind, fields))
        try:
            vm.fire(*choice)
        except VMFault:
            return vm, False
        if check:
            check(vm, *choice, before, events)
    try:
        return vm, vm.select_one_rule() is None
    except VMFault:
        return vm, False


@LAW
@given(text=program(), seed=st.integers(0, 2**32))
def test_persistent_facts_are_never_removed(text, seed):
    checked, loaded = prepare(text)
    seen = set()

    def check(vm, rule, frame, matched, before, events):
        for kind, fields in events:
            name = fields.get("fact", "").split("(")[0]
            if kind == "remove":
                assert not checked.predicates[name].persistent
        seen.update((p, f) for p, f, _ in vm.store.items() if loaded.persistent[p])
        assert all(vm.store.count(p, f) == 1 for p, f in seen)

    steps(checked, loaded, seed, check)


def _has_comprehension(rule: A.Rule) -> bool:
    return any(isinstance(h, A.Comprehension) for h in rule.head)


@LAW
@given(text=program(), seed=st.integers(0, 2**32))
def test_a_linear_firing_removes_exactly_its_matched_facts_and_adds_exactly_its_head(text, seed):
    checked, loaded = prepare(text)
    oracle = Oracle(checked, "r1", 0)

    def check(vm, rule, frame, matched, before, events):
        source = checked.rules[loaded.ir.rules[rule.id].source]
        if not source.linear or _has_comprehension(source):
            return
        names = loaded.ir.debug.rules[rule.id].var_names
        env = {n: v for n, v in zip(names, frame) if v is not None}
        consumed = Counter(m for m, c in zip(matched, rule.body.consumes) if c)
        assert consumed == Counter(
            (loaded.pred_by_name[b.atom.name], f)
            for b, (_, f) in zip([i for i in source.body if isinstance(i, A.BodyFact)], matched)
            if not b.persistent and not checked.predicates[b.atom.name].persistent)
        added = Counter()
        for item in source.head:
            fact = tuple(oracle.value(a, env) for a in item.atom.args)
            pred = loaded.pred_by_name[item.atom.name]
            if loaded.persistent[pred] and (before[(pred, fact)] or added[(pred, fact)]):
                continue
            added[(pred, fact)] += 1
        after = Counter({(p, f): n for p, f, n in vm.store.items()})
        assert after == before - consumed + added

    steps(checked, loaded, seed, check)


@LAW
@given(text=program(), seed=st.integers(0, 2**32))
def test_a_goal_deriving_rule_is_never_passed_over_for_a_lower_one(text, seed):
    checked, loaded = prepare(text)
    vm = VM(loaded, "r1", seed)
    try:
        vm.start(0)
    except VMFault:
        return
    for _ in range(MAX_FIRINGS):
        choice = vm.select_one_rule()
        if choice is None:
            break
        rule, frame, matched = choice
        o = view(vm, checked)
        source = loaded.ir.rules[rule.id].source
        names = loaded.ir.debug.rules[rule.id].var_names
        env = {n: v for n, v in zip(names, frame) if v is not None}
        chosen_high = o._derives_goal(checked.rules[source].head, env) if o.goals else False
        any_high = any(o._derives_goal(r.head, m[0])
                       for i, r in enumerate(checked.rules) if o.goals
                       for m in o.matches(r.body, r.linear)
                       if r.linear or m[1] not in o.fired[i])
        assert chosen_high == any_high
        try:
            vm.fire(rule, frame, matched)
        except VMFault:
            return


@LAW
@given(text=program(), seed=st.integers(0, 2**32))
def test_quiescence_means_no_rule_is_satisfied(text, seed):
    checked, loaded = prepare(text)
    vm, quiet = steps(checked, loaded, seed)
    if quiet:
        assert view(vm, checked).select_one_rule() is None


@LAW
@given(text=program(), seed=st.integers(0, 2**32))
def test_a_persistent_rule_never_fires_twice_on_the_same_match(text, seed):
    checked, loaded = prepare(text)
    fired = []

    def check(vm, rule, frame, matched, before, events):
        if not rule.linear:
            fired.append((rule.id, matched))

    steps(checked, loaded, seed, check)
    assert len(fired) == len(set(fired))


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32), loss=st.floats(0, 0.5))
def test_same_seed_gives_the_same_trace(seed, loss):
    program = compile_text(sample("token_ring.rmr"))
    a, b = [], []
    ra = run(program, robots=4, seed=seed, loss=loss, duplication=0.1, trace=a.append)
    rb = run(program, robots=4, seed=seed, loss=loss, duplication=0.1, trace=b.append)
    assert a == b and ra.as_json() == rb.as_json()


@settings(max_examples=25, deadline=None)
@given(text=program(), seed=st.integers(0, 2**32))
def test_same_seed_gives_the_same_trace_on_random_programs(text, seed):
    checked, loaded = prepare(text)
    a, b = [], []
    try:
        run(loaded, robots=2, seed=seed, trace=a.append, work_budget=3_000)
        run(loaded, robots=2, seed=seed, trace=b.append, work_budget=3_000)
    except VMFault:
        pass
    assert a == b


GOSSIP = """
// every robot learns every rumour, along a ring
!next(r1, r2). !next(r2, r3). !next(r3, r4). !next(r4, r1).
!rumour(r1, 1). !rumour(r3, 7).
!rumour(A, X), !next(A, B) :- !rumour(B, X).
"""

CONFLUENT = {
    "token_ring": sample("token_ring.rmr"),
    "comprehension": sample("comprehension.rmr"),
    "relay": sample("relay.rmr"),
    "gossip": GOSSIP,
}


@pytest.fixture(scope="module")
def confluent():
    return {name: compile_text(text, f"{name}.rmr") for name, text in CONFLUENT.items()}


def final_state(result):
    return {r.id: sorted(r.facts) for r in result.robots}


@pytest.mark.parametrize("name", sorted(CONFLUENT))
@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32))
def test_a_confluent_program_ends_in_the_same_state_with_or_without_loss(confluent, name, seed):
    program = confluent[name]
    clean = run(program, robots=4, seed=seed)
    lossy = run(program, robots=4, seed=seed, loss=0.3, duplication=0.1)
    assert final_state(lossy) == final_state(clean)
    assert lossy.network["delivered"] == clean.network["delivered"] == clean.network["sent"]


@LAW
@given(text=program(), seed=st.integers(0, 2**32))
def test_maintained_matches_are_a_full_enumeration_in_canonical_order(text, seed):
    """After every firing each rule's maintained matches are exactly what the
    oracle's scan finds (minus fired `:-` matches), in the same order; its
    goal-deriving ones and the two rule sets agree too."""
    checked, loaded = prepare(text)
    names = loaded.names

    def check(vm, rule, frame, matched, before, events):
        o = view(vm, checked)
        satisfied, high = [], []
        for r in vm.program.rules:
            source = loaded.ir.rules[r.id].source
            ast_rule = checked.rules[source]
            expected = [m for m in o.matches(ast_rule.body, ast_rule.linear)
                        if ast_rule.linear or m[1] not in o.fired[source]]
            got = vm.matching.of(r, goal_deriving=False)
            assert [tuple((names[p], f) for p, f in m) for _, _, m in got] == \
                [m[1] for m in expected]
            goal = [m[1] for m in expected if o.goals and o._derives_goal(ast_rule.head, m[0])]
            assert [tuple((names[p], f) for p, f in m)
                    for _, _, m in vm.matching.of(r, goal_deriving=True)] == goal
            satisfied += [r.id] if expected else []
            high += [r.id] if goal else []
        goal_rules, rules = vm.matching.satisfied_rules()
        assert list(rules) == satisfied and list(goal_rules) == high

    steps(checked, loaded, seed, check)
