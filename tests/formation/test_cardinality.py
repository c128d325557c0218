"""Algorithm 3: Flajolet-Martin bitmaps and Theorem 4.3.1."""

import math

import numpy as np
import pytest

from rmr.formation.cardinality import (PHI, SIGMA_INFINITY, Bitmaps, bitmaps_required,
                                       error_bound, leading_zeros, log2_estimates)
from rmr.formation.hull import run_gossip
from rmr.formation.network import build_network
from tests.formation.helpers import scattered


@pytest.mark.parametrize("k, seeds", [(4, 400), (64, 150)])
def test_log2_estimate_has_the_flajolet_martin_mean_and_spread(k, seeds):
    n = 1000
    e = log2_estimates(n, k, 32, np.arange(seeds))
    spread = SIGMA_INFINITY / math.sqrt(k)
    assert abs(e.mean() - math.log2(n)) < 4 * spread / math.sqrt(seeds) + 0.02
    assert 0.85 < e.std(ddof=1) / spread < 1.15


def test_rank_of_one_bitmap_has_mean_log2_phi_n_and_spread_1_12():
    n = 2000
    e = log2_estimates(n, 1, 32, np.arange(1500)) - math.log2(1 / PHI)   # = R
    assert abs(e.mean() - math.log2(PHI * n)) < 0.12
    assert abs(e.std(ddof=1) - SIGMA_INFINITY) < 0.1


def test_leading_zeros_are_geometric_and_capped():
    y = leading_zeros(np.arange(20000), seed=7, k=4, l=10).ravel()
    for m in range(5):
        assert abs(np.mean(y == m) - 2.0 ** -(m + 1)) < 0.01
    assert y.max() == 9
    assert abs(np.mean(y == 9) - 2.0 ** -9) < 0.002


def test_bitmaps_read_the_run_of_low_ones():
    b = Bitmaps((0b0111, 0b1011, 0b0, 0b1), l=10)
    assert b.ranks() == (3, 2, 0, 1)
    assert b.estimate() == pytest.approx(1.2897 * 2 ** 1.5)
    assert Bitmaps((2 ** 10 - 1,), l=10).saturated()


def test_small_l_saturates_near_2_to_the_l():
    e = log2_estimates(20000, 4, 10, np.arange(20))
    assert e.max() <= 10 + math.log2(1.2897) + 1e-9
    assert np.mean(e) < math.log2(20000) - 2


def test_gossip_ors_every_robot_bitmaps():
    pts = scattered(40, 4)
    links = build_network(pts, 1.2)
    initial = {i: Bitmaps.of(i, 3, 8, 16) for i in pts}
    outcome = run_gossip(initial, links, asynchronous=True, seed=5)
    expected = initial[0]
    for b in initial.values():
        expected = expected.join(b)
    assert set(outcome.knowledge.values()) == {expected}


def test_theorem_4_3_1():
    # alpha = 5 %, beta = 10 %: c = 1.96, the log2(1 + beta) side decides
    c = 1.959964
    assert bitmaps_required(0.05, 0.1) == math.ceil((SIGMA_INFINITY * c / math.log2(1.1)) ** 2)
    for k in (4, 16, 64):
        beta = error_bound(k, 0.05)
        assert bitmaps_required(0.05, beta) <= k + 1
    assert error_bound(4, 0.05) > 1.0      # k = 4 guarantees nothing useful at 95 %


@pytest.mark.parametrize("k", [16, 64])
def test_the_theorem_bound_holds_empirically(k):
    n, alpha = 1000, 0.1
    beta = error_bound(k, alpha)
    e = 2.0 ** log2_estimates(n, k, 32, np.arange(150))
    assert np.mean(np.abs(e - n) <= beta * n) >= 1 - alpha - 0.06
