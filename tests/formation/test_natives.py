"""The native formation actions, each robot on its own, on the pymunk world
with a lossy radio, through the physical host (rmr/formation/scenes.py
writes the plan as an RMR program and runs it as `rmr run --world` does)."""

import math
import random
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rmr.formation.actions import FormCircle, FormShape, Refused
from rmr.formation.agreement import AgreementEcho
from rmr.formation.link import ReliableLinks
from rmr.formation.scenes import circle_quality, run_natives, scenario_variant, shape_error
from rmr.formation.shapes import assignment, min_slot_distance, shape_slots
from rmr.sim.natives import FAILED, NATIVES, NativeEnv, RobotIO, load_natives

ROOT = Path(__file__).resolve().parents[2]
CIRCLE = ROOT / "samples" / "circle.toml"
SHAPES = ROOT / "samples" / "shapes.toml"
FIG_3_13 = [("form_shape", ("rectangle", 0.4)), ("form_shape", ("triangle", 0.4)),
            ("form_shape", ("rhombus", 0.4)), ("form_shape", ("line", 0.25))]


def env(i=0, **options):
    return NativeEnv(f"r{i}", i, 0.07, 0.3, 60.0, 1.0, 0.5, i, options)


# ---------------------------------------------------------------- registry

def test_the_three_natives_are_registered():
    natives = load_natives()
    for name in ("form_line", "form_shape", "form_circle"):
        assert name in natives and NATIVES[name] is natives[name]
    assert isinstance(natives["form_circle"](("r0", 0.06), env()), FormCircle)
    assert isinstance(natives["form_circle"]((0.06,), env()), FormCircle)
    assert isinstance(natives["form_shape"](("r0", "triangle", 0.4), env()), FormShape)
    assert isinstance(natives["form_line"](("r0", 0.0, 0.3), env()), FormShape)


@pytest.mark.parametrize("name, args, words", [
    ("form_shape", ("r0", "hexagon", 0.4), "E404: form_shape: unknown shape `hexagon`"),
    ("form_shape", ("r0", "line", 0.05), "less than a robot's diameter"),
    ("form_line", ("r0", 0.0), "E404: form_line: expected 2 arguments"),
    ("form_circle", ("r0", "wide"), "E404: form_circle: argument 2 must be a number"),
])
def test_bad_arguments_fail_with_a_reason_not_an_exception(name, args, words):
    native = load_natives()[name](args, env())
    assert isinstance(native, Refused)
    io = RobotIO(0.0, (0.0, 0.0, 0.0), [], [])
    assert native.tick(io) == FAILED and words in io.reason


def test_thesis_parameters_are_an_option():
    default = FormCircle(0.06, (0.06,), env())
    thesis = FormCircle(0.06, (0.06,), env(thesis=True))
    nested = FormCircle(0.06, (0.06,), env(form_circle={"k": 16}))
    assert (default.o["l"], default.o["k"]) == (32, 64)
    assert (thesis.o["l"], thesis.o["k"], thesis.o["gamma"]) == (10, 4, 1.2)
    assert thesis.params.slot_radii == 2.0 and thesis.params.area_bound == "thesis"
    assert default.params.slot_radii == pytest.approx((0.14 + 0.06) / 0.07)
    assert nested.o["k"] == 16


# ---------------------------------------------------------------- reliable links

def test_links_deliver_in_order_exactly_once_over_a_lossy_radio():
    rng = random.Random(3)
    a, b, c = (ReliableLinks(i, tag=7, timeout=0.05, seed=i) for i in range(3))
    robots = {0: a, 1: b, 2: c}
    for k in range(30):
        a.send({1, 2}, ("m", k), 10)
        if k % 3 == 0:
            a.send({2}, ("only c", k), 5)
    got = {1: [], 2: []}
    t = 0.0
    while t < 20.0 and (a.pending() or b.owe_ack or c.owe_ack):
        for sender in robots.values():
            for dst, frame, size in sender.poll(t):
                assert size > 0
                for r, receiver in robots.items():
                    if r == sender.me or (dst is not None and dst != r) or rng.random() < 0.3:
                        continue
                    for src, body in receiver.receive(frame):
                        got[r].append(body)
        t += 0.01
    assert a.pending() == 0
    assert got[1] == [("m", k) for k in range(30)]
    assert got[2] == [x for k in range(30) for x in ([("m", k)] + ([("only c", k)] if k % 3 == 0 else []))]
    assert a.stats.retransmissions > 0
    assert b.receive(("D", 8, 0, ((1, 99),), "other tag")) == []


def test_an_echo_wave_agrees_only_when_every_digest_matches():
    """Three robots on a path 0 - 1 - 2; messages delivered at once."""
    links = {0: {1}, 1: {0, 2}, 2: {1}}
    queue = []
    robots = {}
    for i in links:
        robots[i] = AgreementEcho(i, frozenset(links[i]),
                                  lambda rec, body, size, i=i: queue.extend((i, r, body) for r in rec))
    digests = {0: 5, 1: 5, 2: 6}

    def drain():
        while queue:
            src, dst, body = queue.pop(0)
            robots[dst].receive(src, body, digests[dst])

    wave = robots[2].start_wave(digests[2])
    drain()
    assert robots[2].finished(wave) == (False, 3) and robots[0].go is None
    digests[2] = 5
    wave = robots[2].start_wave(5)
    drain()
    assert robots[2].finished(wave) == (True, 3)
    assert all(r.go == (3, 5) for r in robots.values())


# ---------------------------------------------------------------- shapes

def test_slots_of_the_four_shapes_keep_robots_apart():
    for shape in ("rectangle", "triangle", "rhombus", "line"):
        for n in (2, 3, 4, 5, 6):
            pts = shape_slots(shape, n, 0.4)
            assert len(pts) == n
            assert min_slot_distance(shape, n, 0.4) >= 0.2 - 1e-9
    tri = shape_slots("triangle", 4, 0.4)
    assert math.dist(tri[3], ((tri[0][0] + tri[1][0]) / 2, (tri[0][1] + tri[1][1]) / 2)) < 1e-12
    line = shape_slots("line", 3, 0.3, (1.0, 1.0), math.pi / 2)
    assert line[0][1] > line[1][1] > line[2][1] and all(abs(p[0] - 1.0) < 1e-12 for p in line)


def test_assignment_is_the_least_total_distance():
    from itertools import permutations
    rng = random.Random(5)
    for _ in range(20):
        a = [(rng.random(), rng.random()) for _ in range(5)]
        b = [(rng.random(), rng.random()) for _ in range(5)]
        best = min(sum(math.dist(a[i], b[p[i]]) for i in range(5)) for p in permutations(range(5)))
        got = assignment(a, b)
        assert sorted(got) == list(range(5))
        assert sum(math.dist(a[i], b[got[i]]) for i in range(5)) == pytest.approx(best)


@pytest.mark.parametrize("seed", [3, 11])
def test_four_robots_form_rectangle_triangle_rhombus_line(seed):
    run = run_natives(scenario_variant(SHAPES, seed=seed), FIG_3_13, until=120)
    assert run.finished, run.failures
    assert run.contacts == 0 and run.closest >= 0.14
    assert list(run.stage_poses) == [f"{k}:{n}{a}" for k, (n, a) in enumerate(FIG_3_13)]
    for (name, (shape, side)), poses in zip(FIG_3_13, run.stage_poses.values()):
        assert shape_error(poses, shape, side) <= 0.03, shape
    # every robot finishes a shape within a moment of the others (all in place)
    for k in range(4):
        times = [log.done[k][1] for log in run.logs]
        assert max(times) - min(times) <= 1.5


def test_shapes_tolerate_heavy_radio_loss():
    sc = scenario_variant(SHAPES, seed=3)
    sc = replace(sc, radio=replace(sc.radio, loss=0.3))
    run = run_natives(sc, FIG_3_13, until=120)
    assert run.finished, run.failures
    for (name, (shape, side)), poses in zip(FIG_3_13, run.stage_poses.values()):
        assert shape_error(poses, shape, side) <= 0.03, shape


def test_form_line_faces_theta():
    run = run_natives(scenario_variant(SHAPES, seed=5), [("form_line", (math.pi / 2, 0.25))],
                      until=60)
    assert run.finished, run.failures
    assert shape_error(run.poses, "line", 0.25, math.pi / 2) <= 0.03
    heading = np.angle(np.exp(1j * (run.poses[:, 2] - math.pi / 2)))
    assert np.abs(heading).max() <= 0.15


# ---------------------------------------------------------------- circle

def check_circle(run, n):
    assert run.finished, run.failures
    q = circle_quality(run.poses, 0.07)
    assert q["worst_gap_error"] <= 0.05, q
    assert q["radial_error"] <= 0.25 * 0.07, q
    assert run.closest >= 2 * 0.07 and run.contacts == 0
    circles = {(round(f.circle.centre[0], 9), round(f.circle.centre[1], 9), f.circle.radius, f.n)
               for (f,) in run.natives}
    assert len(circles) == 1                      # all agreed by radio on one circle and on n
    (_, _, radius, counted), = circles
    assert counted == n and abs(q["radius"] - radius) <= 0.01
    return q


@pytest.mark.parametrize("n, seed", [(6, 0), (6, 1), (7, 2), (7, 3), (8, 4), (8, 5)])
def test_uniform_circle_from_random_connected_placements(n, seed):
    run = run_natives(scenario_variant(CIRCLE, count=n, seed=seed), [("form_circle", (0.06,))],
                      until=200)
    check_circle(run, n)


def test_heavy_radio_loss_costs_time_not_the_circle():
    sc = scenario_variant(CIRCLE, count=7, seed=1)
    sc = replace(sc, radio=replace(sc.radio, loss=0.3))
    run = run_natives(sc, [("form_circle", (0.06,))], until=200)
    check_circle(run, 7)
    assert sum(f.link.stats.retransmissions for (f,) in run.natives) > 0


def test_a_radio_that_loses_everything_fails_clearly():
    sc = scenario_variant(CIRCLE, count=6, seed=1)
    sc = replace(sc, radio=replace(sc.radio, loss=1.0))
    run = run_natives(sc, [("form_circle", (0.06,))], until=30)
    assert not run.finished
    assert len(run.failures) == 6
    assert all("E400: heard no robot within the active range" in f for f in run.failures)


def test_no_agreement_in_time_fails_clearly():
    run = run_natives(scenario_variant(CIRCLE, count=6, seed=1), [("form_circle", (0.06,))],
                      until=30, options={"agree_timeout": 1.6})
    assert not run.finished and len(run.failures) == 6
    assert all("E401: no agreement on the circle within 1.6 s" in f for f in run.failures)


def test_too_small_an_estimate_fails_clearly():
    """The thesis' k = 4 under-estimates n about half the time: no room."""
    run = run_natives(scenario_variant(CIRCLE, count=8, seed=2), [("form_circle", (0.06,))],
                      until=30, options={"thesis": True})
    assert not run.finished
    assert all("E402: the agreed circle has" in f and "positions for 8 robots" in f
               for f in run.failures)


def test_shapes_fail_clearly_when_nobody_is_in_place_in_time():
    sc = scenario_variant(SHAPES, seed=3)
    run = run_natives(sc, [("form_shape", ("rectangle", 0.4))], until=10,
                      options={"max_time": 2.0})
    assert not run.finished
    assert all("E403: rectangle formation not reached within 2.0 s" in f for f in run.failures)


@pytest.mark.fuzz
@pytest.mark.parametrize("n", [6, 7, 8])
def test_uniform_circle_over_many_seeds(n):
    ok = 0
    for seed in range(20):
        run = run_natives(scenario_variant(CIRCLE, count=n, seed=100 + seed),
                          [("form_circle", (0.06,))], until=300)
        try:
            check_circle(run, n)
            ok += 1
        except AssertionError:
            pass
    assert ok >= 19


@pytest.mark.fuzz
def test_fig_3_13_over_many_seeds():
    ok = 0
    for seed in range(20):
        run = run_natives(scenario_variant(SHAPES, seed=200 + seed), FIG_3_13, until=200)
        good = run.finished and run.contacts == 0 and all(
            shape_error(poses, shape, side) <= 0.03
            for (_, (shape, side)), poses in zip(FIG_3_13, run.stage_poses.values()))
        ok += good
    assert ok >= 19
