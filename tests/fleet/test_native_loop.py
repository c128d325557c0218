"""The logical fleet's C loop (rmr/fleet/native.py) gives exactly the run of
the Python loop: results, event counts, network statistics and the
network's random state; runs it does not serve fall back to Python."""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import given, settings, strategies as st

from rmr.codegen.encode import encode
from rmr.codegen.lower import lower
from rmr.fleet import native
from rmr.fleet.fleet import Fleet, FleetConfig, FleetLimitError, FleetLimits
from rmr.fleet.network import NetworkConfig
from rmr.fleet.world import DEFAULT_WORLD, world_from_dict
from rmr.typecheck import check_source
from rmr.vm import engine

pytestmark = pytest.mark.skipif(not engine.available("c"), reason="the C engine is not built")


def load(text: str):
    checked = check_source(text, "native.rmr")
    errors = [d.message for d in checked.diagnostics if d.is_error]
    assert not errors, errors
    return engine.load_program("c", encode(lower(checked)))


def run_both(text: str, *, expect_native: bool, **config):
    """(C loop's fleet, its result, Python loop's fleet, its result); asserts
    they agree in everything a run reports."""
    program = load(text)
    cfg = FleetConfig(**config)
    fast = Fleet(program, cfg)
    assert native.eligible(fast)
    fast_result = fast.run()
    assert fast.native_loop is expect_native      # False: it fell back to Python
    slow = Fleet(program, cfg)
    slow.native_loop = False
    slow_result = slow.run()
    assert fast_result.as_json() == slow_result.as_json()
    assert fast_result.events == slow_result.events
    assert fast.queue.now == slow.queue.now
    assert fast.network.rng.getstate() == slow.network.rng.getstate()
    assert fast.network.in_flight() == slow.network.in_flight()
    return fast, fast_result, slow, slow_result


def ring(n: int, hops: int) -> str:
    names = [f"r{i}" for i in range(1, n + 1)]
    links = " ".join(f"!next({a}, {b})." for a, b in zip(names, names[1:] + names[:1]))
    return (f"{links}\ntoken(r1, {hops}).\n"
            "token(A, K), !next(A, B), K > 0, J = K - 1 -o token(B, J).\n"
            "token(A, 0) -o !holder(A).\n")


GOSSIP = """type ping(robot, int).
type got(robot, int).
start(r1). start(r2). start(r3).
start(R), !neighbor(R, S) :- ping(S, 3).
ping(R, K), K > 0, !neighbor(R, S), J = K - 1 -o ping(S, J), got(R, K).
"""


@settings(max_examples=25, deadline=None)
@given(n=st.integers(1, 6), hops=st.integers(0, 300), latency=st.integers(0, 40),
       seed=st.integers(0, 2**32), until=st.none() | st.integers(0, 200))
def test_the_c_loop_runs_a_ring_as_the_python_loop(n, hops, latency, seed, until):
    names = tuple(f"r{i}" for i in range(1, n + 1))
    _, result, _, _ = run_both(ring(n, hops), expect_native=True, robots=names, seed=seed,
                               until_ms=until, network=NetworkConfig(latency_ms=latency))
    if until is None:
        assert sum(r.firings for r in result.robots) == hops + 1
        assert result.network["delivered"] == (hops if n > 1 else 0)   # r1 -> r1 is local


@settings(max_examples=15, deadline=None)
@given(latency=st.integers(1, 30), seed=st.integers(0, 2**32))
def test_messages_that_overtake_each_other_are_delivered_in_send_order(latency, seed):
    # every robot pings every other: latencies in [lat/2, 3 lat/2] reorder datagrams
    world = dataclasses.replace(DEFAULT_WORLD, neighbors="all")
    _, result, _, _ = run_both(GOSSIP, expect_native=True, robots=("r1", "r2", "r3", "r4"),
                               seed=seed, world=world, network=NetworkConfig(latency_ms=latency))
    assert result.network["delivered"] > 20


def test_the_c_loop_is_the_default_for_the_benchmark_ring():
    fleet, result, _, _ = run_both(ring(8, 2_000), expect_native=True,
                                   robots=tuple(f"r{i}" for i in range(1, 9)), seed=1,
                                   network=NetworkConfig(latency_ms=1))
    assert result.robot("r1").facts == ["!next(r1, r2)", "!holder(r1)"]
    assert result.events == 8 + 2 * 2_000          # starts, then a datagram and its ack per hop


@pytest.mark.parametrize("text, robots", [
    # a fault on the receiver
    ("type v(robot, int).\n!peer(r1, r2).\nv(r1, 0).\n"
     "v(A, X), !peer(A, B) -o w(B, X).\nw(B, X), Y = 10 / X -o u(B, Y).\n", ("r1", "r2")),
    # a robot sending to itself and to another
    ("type v(robot, int).\n!peer(r1, r1). !peer(r1, r2).\nv(r1, 1).\n"
     "v(A, X), !peer(A, B), X < 50, Y = X + 1 -o v(B, Y).\n", ("r1", "r2")),
])
def test_runs_the_c_loop_does_not_serve_fall_back_to_python(text, robots):
    run_both(text, expect_native="/" not in text, robots=robots, seed=2)


MOVES = """type job(robot, int).
type action beep(robot, int).
location(r1, s).
job(r1, 3).
job(R, K), K > 0, J = K - 1, !peer(R, S) -o moveto(R, t), beep(R, K), job(S, J).
location(R, t), !peer(R, S) -o moveto(R, s), beep(S, 0).
!peer(r1, r2). !peer(r2, r3). !peer(r3, r1).
"""


@pytest.mark.parametrize("world", [
    DEFAULT_WORLD,
    world_from_dict({"areas": {"s": {"x": 0.0, "y": 0.0}, "t": {"x": 3.0, "y": 4.0},
                               "hall": {}}, "motion": {"speed": 2.5}}, "w.toml"),
])
def test_actions_run_in_the_c_loop_as_in_the_python_loop(world):
    # moveto completes after the world's travel time (from the area a robot
    # is in, or unknown); beep is not implemented: recorded, W200 once;
    # beep(S, 0) for another robot is an action delivered over the radio
    _, result, _, _ = run_both(MOVES, expect_native=True, robots=("r1", "r2", "r3"), seed=4,
                               world=world, network=NetworkConfig(latency_ms=7))
    assert result.unimplemented == ["beep"] and len(result.warnings) == 1
    assert sum(len(r.actions) for r in result.robots) > 6


def test_the_samples_run_in_the_c_loop_as_in_the_python_loop():
    from pathlib import Path
    from rmr.typecheck import check_file
    served = 0
    for path in sorted(Path(__file__).resolve().parents[2].joinpath("samples").glob("*.rmr")):
        checked = check_file(str(path))
        program = engine.load_program("c", encode(lower(checked)))
        names = tuple(sorted(set(program.robots) | {"r1", "r2", "r3"}, key=lambda r: (len(r), r)))
        fast = Fleet(program, FleetConfig(robots=names, seed=3, until_ms=60_000))
        if not native.eligible(fast):
            continue
        slow = Fleet(program, FleetConfig(robots=names, seed=3, until_ms=60_000))
        slow.native_loop = False
        assert fast.run().as_json() == slow.run().as_json(), path.name
        served += fast.native_loop
    assert served >= 5


def test_a_fleet_wide_limit_is_reported_by_the_python_loop():
    # r1 floods r2 faster than the acks return: E208 on the link
    text = ("type f(robot, int).\n!peer(r1, r2).\nf(r1, 0).\n"
            "f(A, K), !peer(A, B), K < 100, J = K + 1 -o f(A, J), g(B, K).\n")
    program = load(text)
    cfg = FleetConfig(robots=("r1", "r2"), limits=FleetLimits(in_flight_per_link=10))
    fleet = Fleet(program, cfg)
    with pytest.raises(FleetLimitError) as err:
        fleet.run()
    assert err.value.code == "E208" and fleet.native_loop is False
    slow = Fleet(program, cfg)
    slow.native_loop = False
    with pytest.raises(FleetLimitError) as err2:
        slow.run()
    assert err2.value.message == err.value.message


def test_traced_lossy_or_python_runs_use_the_python_loop():
    program = load(ring(2, 3))
    assert not native.eligible(Fleet(program, FleetConfig(robots=("r1", "r2")), trace=print))
    assert not native.eligible(Fleet(program, FleetConfig(
        robots=("r1", "r2"), network=NetworkConfig(loss=0.1))))
    assert not native.eligible(Fleet(program, FleetConfig(
        robots=("r1", "r2"), network=NetworkConfig(latency_ms=10, rto_ms=30))))
    assert native.eligible(Fleet(program, FleetConfig(
        robots=("r1", "r2"), network=NetworkConfig(latency_ms=10, rto_ms=31))))
    py = engine.load_program("py", encode(lower(check_source(ring(2, 3), "r.rmr"))))
    assert not native.eligible(Fleet(py, FleetConfig(robots=("r1", "r2"))))


def test_the_wall_clock_limit_stops_the_c_loop_with_e211():
    program = load(ring(3, 10**6))
    cfg = FleetConfig(robots=("r1", "r2", "r3"), work_budget=10**12,
                      limits=FleetLimits(wall_seconds=0.05))
    fleet = Fleet(program, cfg)
    with pytest.raises(FleetLimitError) as err:
        fleet.run()
    assert err.value.code == "E211" and fleet.native_loop is True
    assert fleet.events > 0 and f"after {fleet.events} events" in err.value.message


@st.composite
def fleet_program(draw):
    """A random one-robot program of tests/vm/programs.py run by three robots,
    plus rules that forward facts along random `!peer` links (self-links too),
    and sometimes actions (moveto, an unimplemented one, one sent to a peer)."""
    from tests.vm.programs import program
    text = draw(program())
    names = ["r1", "r2", "r3"]
    peers = draw(st.lists(st.tuples(st.sampled_from(names), st.sampled_from(names)),
                          min_size=1, max_size=5, unique=True))
    lines = [text, "type peer(robot, robot)."] + [f"!peer({a}, {b})." for a, b in peers]
    for _ in range(draw(st.integers(1, 3))):
        src, dst = draw(st.sampled_from("abc")), draw(st.sampled_from("abc"))
        arrow = draw(st.sampled_from(["-o", ":-"]))
        lines.append(f"{src}(R, X), !peer(R, S), X < {draw(st.integers(1, 6))}, Y = X + 1 "
                     f"{arrow} {dst}(S, Y).")
    if draw(st.booleans()):         # actions: moveto (hosted) and one never completing
        lines += ["type action beep(robot, int).",
                  "b(R, X), X < 3, Y = X + 1 -o moveto(R, t), b(R, Y).",
                  "location(R, t), !peer(R, S) -o moveto(R, s), beep(S, 1).",
                  "c(R, X), X < 2 -o beep(R, X)."]
    return "\n".join(lines) + "\n"


@settings(max_examples=30, deadline=None)
@given(text=fleet_program(), latency=st.integers(0, 20), seed=st.integers(0, 2**32),
       until=st.none() | st.integers(0, 100))
def test_random_fleet_programs_run_in_the_c_loop_as_in_the_python_loop(text, latency, seed,
                                                                         until):
    checked = check_source(text, "random.rmr")
    if any(d.is_error for d in checked.diagnostics):
        return
    program = engine.load_program("c", encode(lower(checked)))
    cfg = FleetConfig(robots=("r1", "r2", "r3"), seed=seed, until_ms=until, work_budget=5_000,
                      capacity=500, network=NetworkConfig(latency_ms=latency))
    fast = Fleet(program, cfg)
    assert native.eligible(fast)
    slow = Fleet(program, cfg)
    slow.native_loop = False
    outcomes = []
    for fleet in (fast, slow):
        try:
            result = fleet.run()
            outcomes.append((result.as_json(), result.events, fleet.network.rng.getstate()))
        except FleetLimitError as e:
            outcomes.append((e.code, e.message))
    assert outcomes[0] == outcomes[1]


TIMED = """type action alarm(robot).
type job(robot, int).
type ping(robot, robot, int).
job(r1, 0). job(r2, 0).
assert(waiting(A, K), ack(A, K), {deadline}, alarm(A)).
job(R, K), !peer(R, S) -o waiting(R, K), ping(S, R, K).
ping(S, R, K) -o pong(R, K).
pong(R, K), waiting(R, K) -o ack(R, K), next(R, K).
next(R, K), K < 4, J = K + 1 -o job(R, J).
!peer(r1, r2). !peer(r2, r3). !peer(r3, r1).
"""


@settings(max_examples=15, deadline=None)
@given(deadline=st.sampled_from(["0.001", "0.5", "1", "3"]), latency=st.integers(0, 600), seed=st.integers(0, 2**32),
       until=st.none() | st.integers(0, 5000))
def test_time_assertions_run_in_the_c_loop_as_in_the_python_loop(deadline, latency, seed, until):
    # deadlines of 1 ms - 3 s against 0-0.9 s hops: met, violated, re-armed, and
    # timers due at the very millisecond a fact arrives (phase 1 runs last)
    _, result, _, _ = run_both(TIMED.format(deadline=deadline), expect_native=True,
                               robots=("r1", "r2", "r3"), seed=seed, until_ms=until,
                               network=NetworkConfig(latency_ms=latency))
    if until is None:
        counts = result.assertions[0]
        assert counts["met"] + counts["violated"] + counts["pending"] >= 1
