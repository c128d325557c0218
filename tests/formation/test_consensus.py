"""Algorithm 4 and the exact count."""

import math

import pytest

from rmr.formation.cardinality import Bitmaps
from rmr.formation.consensus import (CircleParameters, LeaderKnowledge, agree_on_circle,
                                     count_robots)
from rmr.formation.hull import graham_scan, run_gossip
from rmr.formation.network import build_network
from tests.formation.helpers import scattered

SQUARE = graham_scan([(0, 0.0, 0.0), (1, 2.0, 0.0), (2, 2.0, 2.0), (3, 0.0, 2.0), (4, 1.0, 1.0)])


def test_thesis_formulas():
    bitmaps = Bitmaps((0b111, 0b11111), l=10)              # ranks 3 and 5
    c = agree_on_circle(SQUARE, bitmaps, robot_radius=0.1)
    p_hat = 1.2897 * 2 ** 4
    q_hat = 1.2 * 4.0 / (math.pi * 0.01)
    assert c.fm_estimate == pytest.approx(p_hat)
    assert c.area_estimate == pytest.approx(q_hat)
    assert c.n_estimate == pytest.approx(min(p_hat, q_hat))
    assert c.centre == pytest.approx((1.0, 1.0))           # mean of the hull vertices
    assert c.radius == pytest.approx(0.1 / math.sin(math.pi / c.n_estimate))


def test_area_caps_the_estimate_and_margins_widen_it():
    big = Bitmaps((2 ** 20 - 1,) * 4, l=32)
    thesis = agree_on_circle(SQUARE, big, 0.1)
    assert thesis.n_estimate == pytest.approx(thesis.area_estimate)
    dilated = agree_on_circle(SQUARE, big, 0.1, CircleParameters(area_bound="dilated"))
    grown = 4.0 + 8.0 * 0.1 + math.pi * 0.01
    assert dilated.area_estimate == pytest.approx(1.2 * grown / (math.pi * 0.01))
    small = Bitmaps((0b111,) * 4, l=32)
    plain = agree_on_circle(SQUARE, small, 0.1)
    wide = agree_on_circle(SQUARE, small, 0.1, CircleParameters(fm_margin=3.0, slot_radii=2.4))
    assert wide.fm_estimate == pytest.approx(plain.fm_estimate * 2 ** (3 * 1.12127 / 2))
    assert wide.slot == pytest.approx(0.24)


def hexagonal_cluster(rows, radius):
    pts = []
    for row in range(rows):
        for col in range(rows):
            pts.append((2 * radius * (col + 0.5 * (row % 2)), 2 * radius * row * math.sqrt(3) / 2))
    return pts


@pytest.mark.parametrize("rows", [3, 6, 10])
def test_dilated_area_bound_is_an_upper_bound_where_the_thesis_one_is_not(rows):
    r = 0.07
    pts = hexagonal_cluster(rows, r)                     # discs touching: densest packing
    hull = graham_scan([(i, x, y) for i, (x, y) in enumerate(pts)])
    big = Bitmaps((2 ** 30 - 1,), l=32)
    thesis = agree_on_circle(hull, big, r, CircleParameters(gamma=1.0))
    dilated = agree_on_circle(hull, big, r, CircleParameters(gamma=1.0, area_bound="dilated"))
    assert thesis.area_estimate < len(pts)
    assert dilated.area_estimate >= len(pts)


@pytest.mark.parametrize("asynchronous", [False, True])
@pytest.mark.parametrize("seed", range(4))
def test_echo_counts_every_robot(seed, asynchronous):
    pts = scattered(45, seed)
    links = build_network(pts, 1.2)
    gossip = run_gossip({i: LeaderKnowledge(i) for i in pts}, links)
    leaders = {i: k.robot for i, k in gossip.knowledge.items()}
    assert set(leaders.values()) == {max(pts)}
    counts, ledger = count_robots(leaders, links, asynchronous=asynchronous, seed=seed)
    assert set(counts.values()) == {len(pts)}
    # one explore and one total per robot, one echo per robot but the leader
    assert ledger.transmissions == 3 * len(pts) - 1
