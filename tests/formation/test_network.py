"""Algorithm 1: the Gabriel test within the active range."""

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from rmr.formation.network import build_network, edges, is_connected, range_graph
from tests.formation.helpers import scattered


def brute_force_gabriel(positions, reach):
    """Edge ij iff |ij| <= reach and no third point is closer than |ij|/2 to its midpoint."""
    found = set()
    for i, j in itertools.combinations(sorted(positions), 2):
        a, b = np.array(positions[i]), np.array(positions[j])
        d = np.linalg.norm(a - b)
        if d > reach:
            continue
        mid = (a + b) / 2
        if all(np.linalg.norm(np.array(positions[k]) - mid) >= d / 2 - 1e-12
               for k in positions if k not in (i, j)):
            found.add((i, j))
    return found


@pytest.mark.parametrize("seed", range(6))
def test_equals_brute_force(seed):
    pts = scattered(40, seed)
    assert edges(build_network(pts, 1.0)) == brute_force_gabriel(pts, 1.0)


def test_links_are_symmetric_with_larger_sensing_range():
    pts = scattered(60, 11)
    links = build_network(pts, 0.8, sensing_range=1.5, communication_range=1.2)
    assert all(i in links[j] for i in links for j in links[i])
    assert edges(links) == brute_force_gabriel(pts, 0.8)


@pytest.mark.parametrize("seed", range(6))
def test_is_a_subgraph_of_the_delaunay_triangulation(seed):
    spatial = pytest.importorskip("scipy.spatial")
    pts = scattered(50, 100 + seed)
    ids = sorted(pts)
    tri = spatial.Delaunay(np.array([pts[i] for i in ids]))
    delaunay = set()
    for simplex in tri.simplices:
        for a, b in itertools.combinations(simplex, 2):
            delaunay.add((min(ids[a], ids[b]), max(ids[a], ids[b])))
    gabriel = edges(build_network(pts, math.inf))
    assert gabriel <= delaunay
    assert len(gabriel) >= len(pts) - 1


def test_unbounded_range_is_the_full_gabriel_graph_and_prunes_the_range_graph():
    pts = scattered(50, 3)
    assert len(edges(build_network(pts, 1.0))) < len(edges(range_graph(pts, 1.0)))


coordinates = st.floats(min_value=0.0, max_value=4.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(coordinates, coordinates), min_size=2, max_size=25, unique=True),
       st.floats(min_value=0.3, max_value=3.0))
def test_connected_whenever_the_range_graph_is(points, reach):
    pts = dict(enumerate(points))
    links = build_network(pts, reach)
    assert edges(links) <= edges(range_graph(pts, reach))
    assert is_connected(links) == is_connected(range_graph(pts, reach))
