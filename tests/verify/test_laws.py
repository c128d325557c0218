"""Laws of the checker on random small programs:

* every final state `rmr run`'s logical fleet reaches, on any seed, is among
  the quiescent states the checker finds (what it checks is what runs);
* the verdicts are the same with every reduction switched on and off.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rmr.fleet.fleet import FleetConfig, run_fleet
from rmr.verify import ModelConfig, Options, load_source, parse_property, verify
from rmr.verify.explore import explore
from rmr.verify.model import Model

TEMP = ("p", "q", "s")
ROBOTS = ("r1", "r2")


@st.composite
def programs(draw) -> str:
    lines = ["!peer(r1, r2). !peer(r2, r1)."]
    for _ in range(draw(st.integers(1, 3))):
        pred = draw(st.sampled_from(TEMP))
        owner = draw(st.sampled_from(("R", "r1", "r2")))
        lines.append(f"{pred}({owner}, {draw(st.integers(0, 1))}).")
    for _ in range(draw(st.integers(1, 4))):
        a, b, c = (draw(st.sampled_from(TEMP)) for _ in range(3))
        k = draw(st.integers(1, 3))
        kind = draw(st.integers(0, 3))
        if kind == 0:          # a local step up to k
            lines.append(f"{a}(A, N), N < {k}, M = N + 1 -o {b}(A, M).")
        elif kind == 1:        # a message to the peer
            lines.append(f"{a}(A, N), !peer(A, B), N < {k}, M = N + 1 -o {b}(B, M).")
        elif kind == 2:        # two facts merge into one
            lines.append(f"{a}(A, N), {b}(A, M), N <= M -o {c}(A, N + M).")
        else:                  # a persistent record, once per match
            lines.append(f"{a}(A, N) :- !seen(A, N).")
    if draw(st.booleans()):
        lines.append(f"?{draw(st.sampled_from(TEMP))}(R, {draw(st.integers(1, 3))}).")
    return "\n".join(lines) + "\n"


def _load(text: str):
    d = tempfile.mkdtemp()
    path = Path(d) / "random.rmr"
    path.write_text(text)
    program, diags = load_source(str(path))
    return program


SETTINGS = settings(max_examples=25, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


@SETTINGS
@given(programs(), st.lists(st.integers(0, 2**32), min_size=3, max_size=3))
def test_every_fleet_final_state_is_a_quiescent_state_of_the_checker(text, seeds):
    program = _load(text)
    if program is None:
        return
    model = Model(program, ModelConfig(robots=ROBOTS))
    g = explore(model, Options(max_states=20_000, symmetry=False, por=False), want_facts=True)
    if g.truncated or g.faulted:
        return
    finals = set(g.quiescent_facts)
    for seed in seeds:
        result = run_fleet(program, FleetConfig(robots=ROBOTS, seed=seed))
        assert not result.faults
        got = tuple(tuple(sorted(r.facts)) for r in result.robots)
        assert got in finals, (text, seed)


@SETTINGS
@given(programs())
def test_verdicts_are_the_same_with_every_reduction_on_and_off(text):
    program = _load(text)
    if program is None:
        return
    config = ModelConfig(robots=ROBOTS)
    outcomes = set()
    for sym in (False, True):
        for por in (False, True):
            r = verify(program, config, Options(max_states=20_000, symmetry=sym, por=por))
            if not r.complete:
                return
            outcomes.add((tuple((v.name, v.holds) for v in r.verdicts),
                          tuple((x.goal, x.reached) for x in r.goals)))
    assert len(outcomes) == 1, text


@st.composite
def properties(draw):
    """--always / --eventually properties over the random programs' facts."""
    out = []
    for _ in range(draw(st.integers(1, 2))):
        pred = draw(st.sampled_from(TEMP + ("seen",)))
        bang = "!" if pred == "seen" else ""
        owner = draw(st.sampled_from(("R", "r1", "r2")))
        k = draw(st.integers(0, 3))
        body = draw(st.sampled_from((f"{bang}{pred}({owner}, {k})",
                                     f"{bang}{pred}({owner}, N), N >= {k}")))
        kind = draw(st.sampled_from(("always", "eventually")))
        if kind == "always" and draw(st.booleans()):
            body = f"not {body}"
        out.append(parse_property(kind, body))
    return out


@SETTINGS
@given(programs(), properties())
def test_property_verdicts_are_the_same_with_every_reduction_on_and_off(text, props):
    program = _load(text)
    if program is None:
        return
    config = ModelConfig(robots=ROBOTS)
    always = [p for p in props if p.kind == "always"]
    eventually = [p for p in props if p.kind == "eventually"]
    outcomes = set()
    for sym in (False, True):
        for por in (False, True):
            r = verify(program, config, Options(max_states=20_000, symmetry=sym, por=por),
                       always, eventually)
            if not r.complete:
                return
            outcomes.add((tuple((v.name, v.holds) for v in r.verdicts),
                          tuple((x.goal, x.reached) for x in r.goals)))
    assert len(outcomes) == 1, (text, [p.text for p in props])


@SETTINGS
@given(programs())
def test_the_compact_tuple_is_a_canonical_key(text):
    """Without symmetry or a clock the explorer keys a state by its compact
    tuple: the same graph as keying it by Canon's key."""
    import rmr.verify.compact as compact

    program = _load(text)
    if program is None:
        return
    config = ModelConfig(robots=ROBOTS)
    options = Options(max_states=20_000, symmetry=False, por=False)
    by_tuple = explore(Model(program, config), options)
    assert compact.Engine(Model(program, config), _canon(program, config)).plain
    original = compact.Engine.__init__

    def keyed_by_canon(self, model, canon):
        original(self, model, canon)
        self.plain = False

    compact.Engine.__init__ = keyed_by_canon
    try:
        by_canon = explore(Model(program, config), options)
    finally:
        compact.Engine.__init__ = original
    assert (len(by_tuple.keys), by_tuple.transitions, len(by_tuple.terminal)) == \
        (len(by_canon.keys), by_canon.transitions, len(by_canon.terminal))


def _canon(program, config):
    from rmr.verify.canon import Canon
    return Canon(Model(program, config), False)
