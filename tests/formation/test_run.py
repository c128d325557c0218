"""The whole pipeline on discs: the success criterion of issue 7."""

import math
import os
from dataclasses import replace

import numpy as np
import pytest

from rmr.formation.network import build_network, is_connected
from rmr.formation.run import (FormationSettings, THESIS_SETTINGS, hungarian_cost,
                               optimal_assignment_cost, random_placement, run_seed)

SIZES = (6, 8, 12, 16, 20, 25, 30)


def test_placements_are_connected_and_collision_free():
    s = FormationSettings()
    for n, seed in [(6, 0), (30, 1), (60, 2)]:
        pts = random_placement(n, seed, s)
        assert len(pts) == n
        assert is_connected(build_network(pts, s.active_range))
        xy = np.array(list(pts.values()))
        d = np.linalg.norm(xy[:, None] - xy[None], axis=2) + np.eye(n) * 1e9
        assert d.min() >= 2 * s.robot_radius


def test_circle_formation_succeeds_for_at_least_95_percent_of_seeds():
    reports = [run_seed(n, seed) for n in SIZES for seed in range(3)]
    failures = [(r.n, r.seed, r.reason) for r in reports if not r.success]
    assert len(failures) <= 0.05 * len(reports), failures
    for r in reports:
        assert r.min_separation >= 2.0
        assert r.n_estimate >= r.n
        assert r.distance >= r.distance_lower_bound - 1e-9
    ok = [r for r in reports if r.success]
    assert max(r.worst_gap_error for r in ok) <= 0.05
    assert max(r.radius_error for r in ok) <= 1e-3


def test_report_is_deterministic():
    a, b = run_seed(10, 4), run_seed(10, 4)
    assert a == b


def test_thesis_parameters_remain_available():
    r = run_seed(8, 1, replace(THESIS_SETTINGS, max_ticks=300))
    assert THESIS_SETTINGS.l == 10 and THESIS_SETTINGS.k == 4
    assert THESIS_SETTINGS.circle.gamma == 1.2
    assert r.n_estimate <= r.fm_estimate
    assert r.radius == pytest.approx(0.07 / math.sin(math.pi / r.n_estimate))


def test_asynchronous_messages_give_the_same_circle():
    sync = run_seed(12, 2)
    asynchronous = run_seed(12, 2, FormationSettings(asynchronous_messages=True))
    assert asynchronous.radius == pytest.approx(sync.radius)
    assert asynchronous.success


def test_hungarian_matches_scipy():
    rng = np.random.default_rng(0)
    for n in (1, 5, 17):
        a, b = rng.random((n, 2)), rng.random((n, 2))
        cost = np.linalg.norm(a[:, None] - b[None], axis=2)
        assert hungarian_cost(cost) == pytest.approx(optimal_assignment_cost(a, b))
    pytest.importorskip("scipy")


@pytest.mark.fuzz
@pytest.mark.skipif(not os.environ.get("RMR_FUZZ"), reason="set RMR_FUZZ=1")
def test_success_rate_over_many_seeds():
    reports = [run_seed(n, seed) for n in SIZES for seed in range(20)]
    assert sum(r.success for r in reports) >= 0.95 * len(reports)
