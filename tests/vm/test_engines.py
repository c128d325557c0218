"""The two engines (rmr.vm.engine): the C VM (rmr/vm/c) and the Python
reference VM give the same run for the same bytecode, seed and host events.

* Differential, random: well-typed programs (temporary and persistent facts,
  `:-` and `-o`, guards, int32 / binary32 arithmetic near the edges,
  comprehensions, goals, actions with `ensures`, time assertions) driven by
  random host event scripts (inserts, retractions, action completions, time)
  give identical traces (every firing, insert, removal, output, timer), final
  facts, assertion counts and faults (code and message) on both engines; and
  the C VM's firings equal tests/vm/oracle.py's on the oracle's programs.
* Every sample and every runnable tests/programs program gives the same
  `rmr run --json` and `--trace` on both engines, on the logical fleet and
  on the physical host (`--world`).
* The engine interface: availability, the E230 refusal, E231 (a C VM whose
  arena runs out stops with a clear fault).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings, strategies as st

from rmr.codegen.encode import encode
from rmr.codegen.lower import lower
from rmr.typecheck import check_source
from rmr.vm import engine
from rmr.vm.errors import VMFault

from tests.vm.oracle import Oracle, OracleError  # noqa: E402
from tests.vm.programs import program as oracle_program  # noqa: E402

MAX_FIRINGS = 40                    # as tests/vm/test_oracle.py
pytestmark = pytest.mark.skipif(not engine.available("c"), reason="the C engine is not built")

ROOT = Path(__file__).resolve().parents[2]

# ------------------------------------------------------------------ random programs

INTS = ["0", "1", "2", "3", "-1", "2147483647", "-2147483647", "65536", "46341"]
FLOATS = ["0.5", "1.5", "0.0", "3.0e38", "1.0e-38", "1.0e-45", "16777216.0", "0.1"]
TEMP_INT = ["a", "b", "c"]


@st.composite
def rule(draw):
    bound: dict[str, str] = {}          # variable -> type
    body = []
    for k in range(draw(st.sampled_from([1, 1, 2, 2, 3]))):
        pred = draw(st.sampled_from(["a", "a", "b", "d", "d", "c", "f", "k", "done"]))
        persistent = pred in ("d", "k")
        typ = "float" if pred in ("f", "k") else "int"
        fresh = [v for v in (("F", "G") if typ == "float" else ("X", "Y")) if v not in bound]
        used = [v for v, t in bound.items() if t == typ]
        choices = fresh + used + ["_"] + (["0.5", "1.5"] if typ == "float" else ["0", "1", "2"])
        arg = draw(st.sampled_from(choices if k else (fresh or used) + choices[-2:]))
        if arg in fresh:
            bound[arg] = typ
        body.append(f"{'!' if persistent else ''}{pred}(R, {arg})")
    ints = [v for v, t in bound.items() if t == "int"]
    floats = [v for v, t in bound.items() if t == "float"]
    for _ in range(draw(st.integers(0, 2))):
        if ints and draw(st.booleans()):
            v = draw(st.sampled_from(ints))
            n = draw(st.sampled_from(INTS))
            guard = draw(st.sampled_from([
                f"{v} < {n}", f"{v} != {n}", f"{v} % 2 = 0", f"W = {v} + {n}",
                f"W = {v} * {n}", f"W = {v} - {n}", f"W = {n} / ({v} - 1)",
                f"W = {v} % ({v} - 2)", f"W = -{v}"]))
            if guard.startswith("W =") and "W" not in bound:
                bound["W"] = "int"
                ints.append("W")
            elif guard.startswith("W ="):
                continue
            body.append(guard)
        elif floats:
            v = draw(st.sampled_from(floats))
            x = draw(st.sampled_from(FLOATS))
            guard = draw(st.sampled_from([
                f"{v} < {x}", f"{v} >= {x}", f"H = {v} * {x}", f"H = {v} + {x}",
                f"H = {v} / {x}", f"H = {x} / {v}", f"H = {v} - {x}"]))
            if guard.startswith("H =") and "H" not in bound:
                bound["H"] = "float"
                floats.append("H")
            elif guard.startswith("H ="):
                continue
            body.append(guard)
    iterms = ints + ["0", "1", "3"] + [f"{v} + 1" for v in ints]
    fterms = floats + ["0.5", "2.0"] + [f"{v} * 2.0" for v in floats]
    head = []
    for _ in range(draw(st.integers(1, 2))):
        kind = draw(st.integers(0, 9))
        if kind == 0:
            pred = draw(st.sampled_from(TEMP_INT))
            inner = draw(st.sampled_from(TEMP_INT + ["d"]))
            head.append(f"{{Q | {pred}(R, Q) | {'!' if inner == 'd' else ''}{inner}(R, Q + "
                        f"{draw(st.integers(0, 1))})}}")
        elif kind == 1:
            head.append(f"act(R, {draw(st.sampled_from(iterms))})")
        elif kind == 2:
            head.append(f"f(R, {draw(st.sampled_from(fterms))})")
        elif kind == 3:
            head.append(f"!k(R, {draw(st.sampled_from(fterms))})")
        else:
            pred = draw(st.sampled_from(TEMP_INT + ["d"]))
            head.append(f"{'!' if pred == 'd' else ''}{pred}(R, {draw(st.sampled_from(iterms))})")
    arrow = draw(st.sampled_from(["-o", "-o", ":-"]))
    return f"{', '.join(body)} {arrow} {', '.join(head)}."


@st.composite
def program(draw):
    lines = ["type a(robot, int).", "type b(robot, int).", "type c(robot, int).",
             "type d(robot, int).", "type f(robot, float).", "type k(robot, float).",
             "type done(robot, int).", "type w(robot, float).",
             "type action act(robot R, int N) ensures done(R, N), b(R, 2).",
             "type action beep(robot R)."]
    for _ in range(draw(st.integers(2, 7))):
        pred = draw(st.sampled_from(["a", "a", "b", "d", "d", "f"]))
        arg = draw(st.sampled_from(FLOATS if pred == "f" else INTS[:5]))
        lines.append(f"{'!' if pred == 'd' else ''}{pred}(R, {arg}).")
    for _ in range(draw(st.integers(0, 2))):
        pred = draw(st.sampled_from(TEMP_INT + ["done"]))
        lines.append(f"?{pred}(R, {draw(st.integers(0, 4))}).")
    for _ in range(draw(st.integers(0, 2))):
        start = draw(st.sampled_from(TEMP_INT))
        finish = draw(st.sampled_from(TEMP_INT + ["done"]))
        if draw(st.booleans()):
            # deadlines from w: modest values (beyond 2^60 ms the C VM clamps)
            lines.append(f"w(R, {draw(st.sampled_from(['0.5', '0.0', '1.25', '0.001']))}).")
            lines.append(f"assert(w(R, T), {finish}(R, _), T, beep(R)).")
        else:
            deadline = draw(st.sampled_from(["0.5", "1", "0.01", "3"]))
            violation = draw(st.sampled_from(["beep(R)", "c(R, X)", "!d(R, X)"]))
            lines.append(f"assert({start}(R, X), {finish}(R, X), {deadline}, {violation}).")
    lines.extend(draw(st.lists(rule(), min_size=1, max_size=5)))
    return "\n".join(lines) + "\n"


def host_event(names):
    return st.one_of(
        st.tuples(st.just("insert"), st.sampled_from(["a", "b", "c", "d", "done"]),
                  st.sampled_from([0, 1, 2, 3, -1, 2147483647])),
        # hosts hand the VM binary32 values (3.0000000054977558e38 is 3.0e38's)
        st.tuples(st.just("insert"), st.just("f"),
                  st.sampled_from([0.5, 1.5, 0.0, 3.0000000054977558e38, 0.25, 2.0, 2.0**-149])),
        st.tuples(st.just("retract"), st.sampled_from(["a", "b", "c", "f"]),
                  st.sampled_from([0, 1, 2, 3, 0.5])),
        st.tuples(st.just("complete"), st.just(""), st.just(0)),
        st.tuples(st.just("time"), st.just(""), st.sampled_from([10, 400, 600, 1000, 5000])),
    )


def compile_program(text: str):
    checked = check_source(text, "random.rmr")
    if not checked.ok:
        return None
    return encode(lower(checked))


def run_script(kind: str, code: bytes, seed: int, script, capacity: int, budget: int):
    """Everything observable of one robot's run: trace events, outputs, faults,
    facts and assertion state after every host event."""
    program = engine.load_program(kind, code)
    log: list = []
    vm = engine.new_vm(kind, program, "r1", seed, capacity=capacity, work_budget=budget,
                       observe=lambda what, **fields: log.append((what, fields)))
    pending: list = []
    now = 0

    def step(what) -> bool:
        try:
            what()
            log.append(("fired", vm.compute_predicate()))
        except VMFault as fault:
            log.append(("fault", fault.code, str(fault), fault.time_ms))
            return False
        for out in vm.take_outputs():
            log.append(("output", out.kind, out.pred, out.args, out.to))
            if out.kind == "action":
                pending.append((out.pred, out.args))
        log.append(("state", vm.facts(generated=True), vm.next_deadline(), vm.armed(),
                    [(c.met, c.violated, c.armed) for c in vm.assertion_counts],
                    sorted(vm.open_goals), vm.firings, vm.arming_seq))
        return True

    if not step(lambda: vm.start(0)):
        return log
    for what, name, value in script:
        vm.now = now
        if what == "insert" and name in program.pred_by_name:
            ok = step(lambda: vm.insert_fact(name, ("r1", value if name == "f" else int(value))))
        elif what == "retract" and name in program.pred_by_name:
            v = float(value) if name == "f" else int(value)
            ok = step(lambda: log.append(("retracted", vm.retract_fact(name, ("r1", v)))))
        elif what == "complete" and pending:
            pred, args = pending.pop(0)
            ok = step(lambda: vm.complete_action(pred, args))
        elif what == "time":
            now += value
            ok = step(lambda: vm.fire_timers(now))
        else:
            continue
        if not ok:
            break
    return log


SCRIPT = st.lists(host_event(None), max_size=8)


def agree(text: str, seed: int, script, capacity: int, budget: int) -> None:
    code = compile_program(text)
    if code is None:
        return
    py = run_script("py", code, seed, script, capacity, budget)
    c = run_script("c", code, seed, script, capacity, budget)
    assert c == py, text


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=program(), seed=st.integers(0, 2**64 - 1), script=SCRIPT,
       capacity=st.sampled_from([8, 40, 100_000]), budget=st.sampled_from([60, 2_000, 50_000]))
def test_c_and_python_engines_give_the_same_run(text, seed, script, capacity, budget):
    agree(text, seed, script, capacity, budget)


@pytest.mark.fuzz
@settings(max_examples=3000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=program(), seed=st.integers(0, 2**64 - 1), script=SCRIPT,
       capacity=st.sampled_from([8, 40, 100_000]), budget=st.sampled_from([60, 2_000, 50_000]))
def test_fuzz_c_and_python_engines_give_the_same_run(text, seed, script, capacity, budget):
    agree(text, seed, script, capacity, budget)


# ------------------------------------------------------------------ against the oracle

def c_firings(code: bytes, ir_program, seed: int, limit: int):
    """The C VM's firings as the oracle logs them: (source rule, matched facts)."""
    program = engine.load_program("c", code, ir_program)
    firings: list = []
    names = program.names

    class Recording(type(engine.new_vm("c", program, "r1", 0))):
        def _event(self, kind, index, pred, words, facts, deadline):
            if kind == 1:
                firings.append((program.ir.rules[index].source,
                                tuple((names[p], f) for p, f in facts)))

    vm = Recording(program, "r1", seed, work_budget=20_000, observe=lambda *a, **k: None)
    try:
        vm.start(0)
        vm.compute_predicate()
    except VMFault as fault:
        return firings[:limit], fault.code, None
    facts = sorted((names[p], f, n) for p, f, n in vm.store.items())
    return firings[:limit], "ok", facts


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=oracle_program(), seed=st.integers(0, 2**32))
def test_c_engine_agrees_with_the_oracle(text, seed):
    from rmr.codegen.decode import decode

    checked = check_source(text, "random.rmr")
    if not checked.ok:
        return
    code = encode(lower(checked))
    oracle = Oracle(checked, "r1", seed)
    status = "ok"
    try:
        for _ in range(MAX_FIRINGS):
            choice = oracle.select_one_rule()
            if choice is None:
                break
            oracle.fire(*choice)
        else:
            status = "more"
    except OracleError:
        status = "error"
    got, code_or_ok, facts = c_firings(code, decode(code), seed, MAX_FIRINGS)
    if status == "ok":
        assert (got, code_or_ok, facts) == (oracle.log, "ok", oracle.facts()), text
    elif status == "more":
        assert got == oracle.log, text
    else:
        # an arithmetic fault: the C VM stops on it too, after the same firings
        assert code_or_ok == "E200" and got == oracle.log, text


# ------------------------------------------------------------------ whole runs, both hosts

def cli_run(*args: str):
    from rmr.cli.run_cmd import run
    result = CliRunner().invoke(run, list(args))
    return result.exit_code, result.output


def same_run(tmp_path, *args: str) -> None:
    runs = []
    for kind in ("py", "c"):
        trace = tmp_path / f"{kind}.jsonl"
        code, out = cli_run(*args, "--json", "--engine", kind, "--trace", str(trace))
        runs.append((code, out, trace.read_text() if trace.exists() else None))
    assert runs[0] == runs[1]
    assert runs[0][0] in (0, 1)


SAMPLES = sorted(p.name for p in (ROOT / "samples").glob("*.rmr"))
PROGRAMS = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "tests/programs").rglob("*.rmr")
                  if not p.name.startswith("_"))


@pytest.mark.parametrize("name", SAMPLES)
@pytest.mark.parametrize("seed", [0, 5])
def test_samples_run_the_same_on_both_engines(tmp_path, name, seed):
    same_run(tmp_path, str(ROOT / "samples" / name), "--robots", "6", "--seed", str(seed))


@pytest.mark.parametrize("path", PROGRAMS)
def test_test_programs_run_the_same_on_both_engines(tmp_path, path):
    same_run(tmp_path, str(ROOT / path), "--robots", "5")


PHYSICAL = [("corridor.rmr", "corridor.toml"), ("uniform_circle.rmr", "circle.toml"),
            ("s_to_t_moveto.rmr", "testbed.toml"), ("shapes.rmr", "shapes.toml")]


@pytest.mark.parametrize("program,scenario", PHYSICAL)
def test_physical_runs_are_the_same_on_both_engines(tmp_path, program, scenario):
    same_run(tmp_path, str(ROOT / "samples" / program), "--world",
             str(ROOT / "samples" / scenario), "--until", "15")


# ------------------------------------------------------------------ the interface

def test_the_default_engine_is_c_when_built():
    assert engine.available("c") and engine.default_engine() == "c"
    assert engine.ENGINES == ("c", "py") and not engine.available("java")


def test_an_unbuilt_engine_is_refused_with_e230(monkeypatch):
    monkeypatch.setattr(engine, "_cvm", lambda: None)
    code, out = cli_run(str(ROOT / "samples" / "countdown.rmr"), "--engine", "c")
    assert code == 1 and "error[E230]" in out and "--engine py" in out
    assert engine.default_engine() == "py"


def test_a_program_runs_only_on_the_engine_that_loaded_it():
    code = compile_program("a(R, 1).\na(R, X) -o b(R, X).\n"
                           "type a(robot, int).\ntype b(robot, int).\n")
    program = engine.load_program("py", code)
    with pytest.raises(ValueError):
        engine.new_vm("c", program, "r1", 0)


def test_a_c_vm_whose_memory_runs_out_stops_with_e231():
    from rmr.vm import cengine
    code = compile_program("type a(robot, int).\na(R, 0).\n"
                           "a(R, N), N < 100000, M = N + 1 :- a(R, M).\n")
    program = engine.load_program("c", code)
    vm = cengine.CVM(program, "r1", 0, memory_limit=64 * 1024)
    vm.start(0)
    with pytest.raises(VMFault) as e:
        vm.compute_predicate()
    assert e.value.code == "E231" and vm.fault is e.value
    assert "memory" in e.value.message


def test_host_symbols_outside_the_string_table_round_trip():
    code = compile_program("type a(robot, atom).\ntype b(robot, atom).\na(R, X) -o b(R, X).\n")
    program = engine.load_program("c", code)
    vm = engine.new_vm("c", program, "robot_seven", 0)
    vm.start(0)
    vm.insert_fact("a", ("robot_seven", "never_named"))
    vm.compute_predicate()
    assert vm.facts() == ["b(robot_seven, never_named)"]
    assert json.dumps(vm.facts())


# ------------------------------------------------------------------ fleets: random seeds and radios

FLEET_SAMPLES = ["relay.rmr", "token_ring.rmr", "s_to_t.rmr", "comprehension.rmr",
                 "time_assertion.rmr", "countdown.rmr", "shapes.rmr"]


def fleet_run(kind: str, path: Path, seed: int, loss: float, latency: int, robots: int):
    from rmr.codegen.encode import encode as enc
    from rmr.fleet.fleet import Fleet, FleetConfig, FleetError
    from rmr.fleet.network import NetworkConfig
    from rmr.typecheck import check_file

    program = engine.load_program(kind, enc(lower(check_file(str(path)))))
    trace: list = []
    config = FleetConfig(robots=tuple(f"r{i}" for i in range(1, robots + 1)), seed=seed,
                         network=NetworkConfig(latency_ms=latency, loss=loss), until_ms=60_000)
    try:
        result = Fleet(program, config, trace.append).run()
    except FleetError as e:
        return ("fleet error", e.code)
    return result.as_json(), trace


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(FLEET_SAMPLES), seed=st.integers(0, 2**32),
       loss=st.sampled_from([0.0, 0.2, 0.5]), latency=st.integers(0, 40),
       robots=st.integers(4, 7))
def test_fleets_run_the_same_on_both_engines(name, seed, loss, latency, robots):
    path = ROOT / "samples" / name
    assert fleet_run("c", path, seed, loss, latency, robots) == \
        fleet_run("py", path, seed, loss, latency, robots)
