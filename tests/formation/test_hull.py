"""Algorithm 2: the distributed hull equals a reference hull; AR baseline."""

import itertools
import math
import random
from fractions import Fraction

import pytest
from hypothesis import given, settings, strategies as st

from rmr.formation.hull import (HullKnowledge, Joint, RelayKnowledge, distributed_hull,
                                graham_scan, run_gossip)
from rmr.formation.network import build_network, is_connected
from tests.formation.helpers import scattered


def turn(a, b, c):
    a, b, c = ([Fraction(v) for v in p] for p in (a, b, c))
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])


def reference_vertices(points):
    """Brute force: ab is a hull edge when every other point is strictly left
    of a->b or on the closed segment ab; the vertices are the edges' ends."""
    pts = list(dict.fromkeys(points))
    if len(pts) == 1:
        return set(pts)
    vertices = set()
    for a, b in itertools.permutations(pts, 2):
        ok = True
        for c in pts:
            if c in (a, b):
                continue
            t = turn(a, b, c)
            if t < 0:
                ok = False
                break
            if t == 0 and not (min(a[0], b[0]) <= c[0] <= max(a[0], b[0])
                               and min(a[1], b[1]) <= c[1] <= max(a[1], b[1])):
                ok = False
                break
        if ok:
            vertices |= {a, b}
    return vertices


def as_points(pts):
    return [(i, x, y) for i, (x, y) in pts.items()]


coordinate = st.integers(min_value=-6, max_value=6).map(lambda v: v / 2)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(coordinate, coordinate), min_size=1, max_size=30, unique=True))
def test_graham_scan_matches_brute_force_on_grids(points):
    hull = graham_scan([(i, x, y) for i, (x, y) in enumerate(points)])
    assert {(x, y) for _, x, y in hull} == reference_vertices(points)
    if len(hull) >= 3:
        assert all(turn(a[1:], b[1:], c[1:]) > 0 for a, b, c in zip(hull, hull[1:] + hull[:1], hull[2:] + hull[:2]))


def test_graham_scan_is_canonical():
    pts = as_points(scattered(30, 5))
    shuffled = pts[:]
    random.Random(1).shuffle(shuffled)
    assert graham_scan(pts) == graham_scan(shuffled) == graham_scan(graham_scan(pts) + tuple(pts))


def connected_scatter(n, seed, reach=0.9):
    pts = scattered(n, seed)
    if not is_connected(build_network(pts, reach)):
        pytest.skip("placement not connected")
    return pts


@pytest.mark.parametrize("asynchronous", [False, True])
@pytest.mark.parametrize("seed", range(5))
def test_distributed_hull_equals_reference_on_random_placements(seed, asynchronous):
    pts = scattered(60, seed, spread=4.0)
    links = build_network(pts, 1.2)
    assert is_connected(links)
    outcome = distributed_hull(pts, links, asynchronous=asynchronous, seed=seed)
    expected = reference_vertices(list(pts.values()))
    for knowledge in outcome.knowledge.values():
        assert {(x, y) for _, x, y in knowledge.vertices} == expected
    assert outcome.rounds >= 2


@pytest.mark.parametrize("asynchronous", [False, True])
def test_distributed_hull_on_collinear_placements(asynchronous):
    line = {i: (0.25 * i, 0.5 * i + 1.0) for i in range(25)}
    outcome = distributed_hull(line, build_network(line, 0.7), asynchronous=asynchronous, seed=2)
    for knowledge in outcome.knowledge.values():
        assert {v[0] for v in knowledge.vertices} == {0, 24}
    grid = {10 * x + y: (x * 0.5, y * 0.5) for x in range(6) for y in range(5)}
    outcome = distributed_hull(grid, build_network(grid, 0.6), asynchronous=asynchronous, seed=3)
    for knowledge in outcome.knowledge.values():
        assert {v[0] for v in knowledge.vertices} == {0, 4, 50, 54}


def test_relay_baseline_learns_every_robot_and_sends_more():
    pts = scattered(50, 8, spread=3.0)
    links = build_network(pts, 1.0)
    assert is_connected(links)
    cv = distributed_hull(pts, links)
    ar = distributed_hull(pts, links, relay=True)
    for knowledge in ar.knowledge.values():
        assert len(knowledge.robots) == len(pts)
        assert knowledge.hull() == cv.knowledge[0].vertices
    assert ar.ledger.largest == len(pts)
    assert ar.ledger.entries > cv.ledger.entries


def test_rounds_agree_with_network_depth_on_a_line():
    line = {i: (float(i), 0.0) for i in range(12)}
    outcome = distributed_hull(line, build_network(line, 1.0))
    # robot i learns the far end in round ecc(i) and returns when round
    # ecc(i) brings nothing new: ecc(i) + 1 round messages and one "done"
    eccentricity = [max(i, 11 - i) for i in line]
    assert outcome.rounds == 11
    assert outcome.ledger.kinds["round"] == sum(e + 1 for e in eccentricity)
    assert outcome.ledger.kinds["done"] == len(line)
    assert outcome.wakeups == 0


def test_joint_knowledge_joins_part_by_part():
    a = Joint((HullKnowledge.of(1, 0.0, 0.0), RelayKnowledge.of(1, 0.0, 0.0)))
    b = Joint((HullKnowledge.of(2, 1.0, 0.0), RelayKnowledge.of(2, 1.0, 0.0)))
    assert a.join(b) == b.join(a)
    assert a.join(b).join(b) == a.join(b)
    assert a.join(b).entries() == 4
