"""The snapshot copy of a VM (rmr.verify.snapshot) against the pickle copy:

* step for step on random programs, a snapshot behaves as the pickle copy
  (the same facts, stamps, choices, goals, assertion state, outputs), and
  neither the copy's steps change the original nor the original's the copy;
* the checker gives the same state counts, transitions and verdicts with
  `clone="snapshot"` as with `clone="pickle"`, on the hand-made programs,
  the samples and random programs;
* a VM the snapshot does not know (an extra field) is copied by pickle.
"""

from __future__ import annotations

import random
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rmr.verify import ModelConfig, Options, verify
from rmr.verify.model import Model
from rmr.verify.snapshot import snapshot, supported

from tests.verify.test_laws import SETTINGS, _load, programs
from tests.verify.test_programs import PROGRAMS, outcome, setup

SAMPLES = Path(__file__).resolve().parents[2] / "samples"


def _view(vm) -> tuple:
    """Everything observable of a VM's state, in stamp order where order matters."""
    m = vm.matching
    return (tuple((i, tuple(r.facts.items()), tuple(r.stamps.items()),
                   tuple((p, tuple((k, tuple(b)) for k, b in ix.items()))
                         for p, ix in r.indexes.items()))
                  for i, r in enumerate(vm.store.relations)),
            vm.store.size, vm.store.stamp,
            tuple(None if ms is None else (tuple(ms.entries), tuple(ms.order), tuple(ms.goal),
                                           None if ms.by_stamp is None else
                                           tuple(sorted((s, tuple(sorted(k)))
                                                        for s, k in ms.by_stamp.items())))
                  for ms in m.sets),
            tuple(sorted((r, tuple(sorted(s))) for r, s in m.fired.items())),
            tuple(m.rules), tuple(m.goal_rules),
            tuple(vm.open_goals.items()), repr(vm._goals_by_pred),
            tuple((a.met, a.violated, a.armed) for a in vm.assertion_counts),
            repr(vm._armed), tuple(vm._timers), vm.now, vm.firings, vm.prng.state,
            repr(vm.fault), tuple(vm.outbox))


def _walk(model: Model, vm, rng: random.Random, steps: int) -> list:
    """Fire `steps` random choices on `vm` (in place); the outputs of each."""
    outs = []
    for _ in range(steps):
        choices = model.vm_choices(vm) if vm.fault is None else []
        model._choices.pop(vm, None)          # its cache assumes a VM never changes: this one does
        if not isinstance(choices, list) or not choices:
            break
        _, rule, frame, matched = rng.choice(choices)
        vm.fire(rule, frame, matched)
        outs.append(tuple(vm.take_outputs()))
    return outs


@SETTINGS
@given(programs(), st.integers(0, 2**32))
def test_a_snapshot_steps_as_the_pickle_copy_and_is_independent(text, seed):
    program = _load(text)
    if program is None:
        return
    model = Model(program, ModelConfig(robots=("r1", "r2")), clone="pickle")
    rng = random.Random(seed)
    for vm in model.initial().vms.values():
        for _ in range(4):
            assert supported(vm)
            before = _view(vm)
            snap, pick = snapshot(vm), model._pickle_copy(vm)
            assert _view(snap) == _view(pick) == before
            k = rng.randrange(6)
            walked = _walk(model, snap, random.Random(k), 5)
            assert _view(vm) == before                      # the copy's steps leave vm alone
            assert _walk(model, pick, random.Random(k), 5) == walked
            assert _view(snap) == _view(pick)
            _walk(model, vm, random.Random(k + 1), 2)       # the original's leave the copy alone
            assert _view(snap) == _view(pick)
            vm = snap


def _same_exploration(program, config) -> None:
    runs = []
    for clone in ("pickle", "snapshot"):
        for sym, por in ((False, False), (True, True)):
            r = verify(program, config, Options(symmetry=sym, por=por, clone=clone,
                                                max_states=20_000))
            runs.append((len(r.graph.keys), r.graph.transitions, r.complete, outcome(r)))
    assert runs[:2] == runs[2:]


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: p.name)
def test_snapshot_and_pickle_explore_the_same_graph(path):
    _, program, config = setup(path)
    _same_exploration(program, config)


@pytest.mark.parametrize("name,n", [("s_to_t.rmr", 4), ("s_to_t_moveto.rmr", 3),
                                    ("time_assertion.rmr", 3), ("token_ring.rmr", 4),
                                    ("comprehension.rmr", 4), ("countdown.rmr", 2)])
def test_snapshot_and_pickle_explore_the_same_graph_on_samples(name, n):
    from rmr.verify import load_source
    program, _ = load_source(str(SAMPLES / name))
    assert program is not None
    names = tuple(dict.fromkeys(tuple(f"r{i}" for i in range(1, n + 1)) + tuple(program.robots)))
    _same_exploration(program, ModelConfig(robots=names))


@SETTINGS
@given(programs())
def test_snapshot_and_pickle_explore_the_same_graph_on_random_programs(text):
    program = _load(text)
    if program is not None:
        _same_exploration(program, ModelConfig(robots=("r1", "r2")))


def test_an_unknown_vm_field_falls_back_to_pickle():
    program = _load("a(R, 0).\na(R, N), N < 2, M = N + 1 -o a(R, M).\n")
    model = Model(program, ModelConfig(robots=("r1",)))
    vm = model.initial().vms["r1"]
    assert supported(vm)
    vm.extra = []                         # a field the snapshot would share
    assert not supported(vm)
    copy = model.copy_vm(vm)
    assert copy.extra is not vm.extra     # copied (by pickle), not shared
