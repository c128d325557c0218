"""Differential testing: the VM (bytecode) and the oracle (AST) agree, step
by step, on random programs under the same seeded choice policy."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from rmr.codegen.decode import decode
from rmr.codegen.encode import encode
from rmr.codegen.lower import lower
from rmr.typecheck import check_source
from rmr.vm.errors import VMFault
from rmr.vm.machine import VM, LoadedProgram
from tests.vm.oracle import Oracle, OracleError
from tests.vm.programs import program

MAX_FIRINGS = 40


def vm_steps(loaded: LoadedProgram, seed: int):
    vm = VM(loaded, "r1", seed)
    log = []
    try:
        vm.start(0)
        for _ in range(MAX_FIRINGS):
            choice = vm.select_one_rule()
            if choice is None:
                break
            rule, frame, matched = choice
            log.append((loaded.ir.rules[rule.id].source,
                        tuple((loaded.names[p], f) for p, f in matched)))
            vm.fire(rule, frame, matched)
    except VMFault as fault:
        assert fault.code == "E200"
        return log, "error", None
    facts = sorted((loaded.names[p], f, n) for p, f, n in vm.store.items())
    return log, "ok", facts


def oracle_steps(checked, seed: int):
    oracle = Oracle(checked, "r1", seed)
    try:
        for _ in range(MAX_FIRINGS):
            choice = oracle.select_one_rule()
            if choice is None:
                break
            oracle.fire(*choice)
    except OracleError:
        return oracle.log, "error", None
    return oracle.log, "ok", oracle.facts()


def agree(text: str, seed: int) -> None:
    checked = check_source(text, "random.rmr")
    if not checked.ok:
        return
    loaded = LoadedProgram(decode(encode(lower(checked))))
    expected = oracle_steps(checked, seed)
    got = vm_steps(loaded, seed)
    assert got[1] == expected[1], text
    if got[1] == "ok":
        assert got == expected, text
    else:
        assert got[0] == expected[0], text


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=program(), seed=st.integers(0, 2**32))
def test_vm_agrees_with_the_oracle_on_random_programs(text, seed):
    agree(text, seed)


@pytest.mark.fuzz
@settings(max_examples=3000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=program(), seed=st.integers(0, 2**32))
def test_fuzz_vm_agrees_with_the_oracle(text, seed):
    agree(text, seed)


@pytest.mark.parametrize("seed", range(10))
def test_oracle_and_vm_agree_on_the_thesis_program(seed):
    from tests.vm.support import sample
    agree(sample("s_to_t.rmr").replace("?location(R, middle).", ""), seed)
    agree(sample("s_to_t.rmr"), seed)
