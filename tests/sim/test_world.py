import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from rmr.sim.scenario import Pose, parse_scenario
from rmr.sim.world import World, pairs_within


def scenario(positions, extra=""):
    text = "[arena]\nwidth = 1.5\nheight = 1.5\n[robots]\npositions = " + repr(
        [list(p) for p in positions]) + "\n" + extra
    sc, diags = parse_scenario(text)
    assert not diags, diags
    return sc


def run(world, v, w, seconds):
    for _ in range(round(seconds * 60)):
        world.command(np.asarray(v, float), np.asarray(w, float))
        world.step()


def test_differential_drive_straight_and_turning():
    w = World(scenario([(0.3, 0.3, 0.0), (1.0, 1.0, math.pi / 2)]))
    run(w, [0.1, 0.0], [0.0, 1.0], 1.0)
    x, y, th = w.true_poses().T
    assert x[0] == pytest.approx(0.4, abs=1e-6) and y[0] == pytest.approx(0.3, abs=1e-6)
    assert (x[1], y[1]) == pytest.approx((1.0, 1.0), abs=1e-9)
    assert th[1] == pytest.approx(math.pi / 2 + 1.0, abs=1e-6)
    assert w.time == pytest.approx(1.0)


def test_wheel_limits_scale_the_command():
    w = World(scenario([(0.3, 0.3, 0.0)]))
    w.command(np.array([1.0]), np.array([0.0]))
    assert w.wheel[0, 0] == pytest.approx(w.max_speed)
    w.command(np.array([w.max_speed]), np.array([w.max_turn_rate]))
    v, om = w.wheel[0]
    half = w.wheelbase / 2
    assert max(abs(v - om * half), abs(v + om * half)) == pytest.approx(w.max_speed)


def test_contacts_are_counted_and_bodies_do_not_interpenetrate():
    w = World(scenario([(0.3, 0.5, 0.0), (0.9, 0.5, math.pi)]))
    run(w, [0.2, 0.2], [0.0, 0.0], 3.0)
    assert w.contacts_robot >= 1 and w.contacts_obstacle == 0
    d = np.hypot(*(w.pose[0, :2] - w.pose[1, :2]))
    assert d > 2 * w.radius - 0.005


def test_walls_and_obstacles_stop_robots():
    extra = "[[obstacle]]\nrect = [0.8, 0.0, 1.0, 1.5]\n"
    w = World(scenario([(0.3, 0.5, 0.0), (0.3, 1.2, math.pi)], extra))
    run(w, [0.2, 0.2], [0.0, 0.0], 4.0)
    assert w.contacts_obstacle == 2 and w.contacts_robot == 0
    assert w.pose[0, 0] <= 0.8 - w.radius + 0.005      # against the obstacle
    assert w.pose[1, 0] >= w.radius - 0.005            # against the left wall


def test_sensing_relative_positions_in_body_frame_and_noise():
    sc = scenario([(0.5, 0.5, math.pi / 2), (0.5, 0.8, 0.0), (1.4, 1.4, 0.0)])
    r = World(sc).sense()
    assert r.neighbours(0) == [(1, pytest.approx(0.3), pytest.approx(0.0, abs=1e-9))]
    (j, f, l), = r.neighbours(1)
    assert j == 0 and f == pytest.approx(0.0, abs=1e-9) and l == pytest.approx(-0.3)
    assert r.neighbours(2) == []                        # 0.5 m sensing range by default
    # the nearest wall point of robot 2: 0.1 m to its right and ahead
    obs = sorted(r.obstacles(2))
    assert (pytest.approx(0.1), pytest.approx(0.0, abs=1e-9)) in obs
    est = dict((k, (x, y)) for k, x, y in r.neighbour_positions(0))
    assert est[1] == (pytest.approx(0.5), pytest.approx(0.8))
    noisy = scenario([(0.5, 0.5, 0.0)], "[sensing]\nposition_noise = 0.01\nheading_noise = 0.05\n")
    w = World(noisy, seed=3)
    errs = np.array([w.sense().pose[0] - [0.5, 0.5, 0.0] for _ in range(400)])
    assert errs[:, 0].std() == pytest.approx(0.01, rel=0.2)
    assert errs[:, 2].std() == pytest.approx(0.05, rel=0.2)


def test_batch_order_maps_to_robot_indices():
    poses = [Pose(0.1 + 0.15 * k, 0.2 + 0.1 * (k % 3), 0.1 * k) for k in range(9)]
    w = World(scenario([(p.x, p.y, p.theta) for p in poses]))
    assert np.allclose(w.true_poses(), [[p.x, p.y, p.theta] for p in poses])
    run(w, 0.05 * np.arange(9) / 9, np.zeros(9), 0.5)
    assert np.allclose(w.pose[:, 0] - [p.x for p in poses],
                       0.5 * 0.05 * np.arange(9) / 9 * np.cos([p.theta for p in poses]), atol=1e-6)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 300), st.floats(0.05, 2.0))
def test_pairs_within_matches_brute_force(seed, n, r):
    xy = np.random.default_rng(seed).uniform(0, 5, (n, 2))
    i, j = pairs_within(xy, r)
    d = np.linalg.norm(xy[:, None] - xy[None], axis=2)
    bi, bj = np.nonzero((d <= r) & ~np.eye(n, dtype=bool))
    assert sorted(zip(i.tolist(), j.tolist())) == sorted(zip(bi.tolist(), bj.tolist()))


def test_obstacle_sensing_gives_the_nearest_point_of_each_obstacle():
    extra = "[[obstacle]]\nrect = [0.8, 0.6, 1.0, 0.9]\n[[obstacle]]\npolygon = [[0.2, 1.2], [0.4, 1.2], [0.3, 1.4]]\n"
    sc = scenario([(0.6, 0.75, 0.0), (0.3, 1.0, math.pi / 2)], extra)
    r = World(sc).sense()
    assert (pytest.approx(0.2), pytest.approx(0.0, abs=1e-9)) in r.obstacles(0)
    assert (pytest.approx(0.2), pytest.approx(0.0, abs=1e-9)) in r.obstacles(1)
    assert all(math.hypot(f, l) <= sc.sensing.range + 1e-9 for f, l in r.obstacles(0))


def test_compiled_sensing_matches_the_numpy_sweep():
    """World.sense's compiled neighbour and wall passes give the readings
    of the numpy reference (_pairs, _sense_obstacles), in the same order."""
    from rmr.sim.scenario import load_scenario, shipped_scenario
    import dataclasses
    import random
    from rmr.sim.scenario import _random_placement
    base = load_scenario(shipped_scenario("testbed"))
    for seed in (1, 2):
        poses = _random_placement(base, 30, (0, 0, base.width, base.height), None,
                                  random.Random(seed))
        sc = dataclasses.replace(base, initial_poses=tuple(poses), seed=seed)
        w = World(sc, seed=seed)
        r = w.sense()
        pose = w.true_poses()
        xy = pose[:, :2]
        c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
        i, j, d = w._pairs(xy, sc.sensing.range)
        assert (r.nb_robot == i).all() and (r.nb_other == j).all()
        assert np.allclose(r.nb_fwd, d[:, 0] * c[i] + d[:, 1] * s[i])
        assert np.allclose(r.nb_left, -d[:, 0] * s[i] + d[:, 1] * c[i])
        ref = w._sense_obstacles(xy, c, s, sc.sensing.range)
        got = (r.ob_robot, r.ob_fwd, r.ob_left, r.ed_robot, r.ed_a, r.ed_b)
        assert len(r.ed_robot) > 0
        for a, b in zip(got, ref):
            assert a.shape == b.shape and np.allclose(a, b)
