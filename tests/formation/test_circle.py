"""Algorithms 5 and 6 as controllers, driven by hand."""

import math
import random

import pytest

from rmr.formation.circle import TAU, MoveToCircle, UniformTransformation, bearing, on_circle
from rmr.formation.consensus import CommonCircle

R = 0.07


def circle_for(n_hat, slot=2.4 * R):
    return CommonCircle((0.0, 0.0), (slot / 2) / math.sin(math.pi / n_hat), n_hat, n_hat, 1e9, slot)


def test_a_lone_robot_moves_along_its_ray_to_the_nearest_position():
    c = circle_for(12)
    mover = MoveToCircle(c, R)
    p = (0.05, 0.01)
    path = [p]
    while not mover.settled:
        p = mover.act(p, [], 0.01)
        path.append(p)
    assert math.dist(p, c.centre) == pytest.approx(c.radius)
    assert bearing(c, p) == pytest.approx(TAU / 12 * round(bearing(c, (0.05, 0.01)) / (TAU / 12)))
    assert all(math.dist(a, b) <= 0.01 + 1e-12 for a, b in zip(path, path[1:]))


def test_an_occupied_position_sends_the_robot_clockwise():
    c = circle_for(12)
    occupant = on_circle(c, 0.0)
    mover = MoveToCircle(c, R)
    p = (c.radius * 0.1, 0.0)
    while not mover.settled:
        p = mover.act(p, [occupant], 0.01)
    assert bearing(c, p) == pytest.approx(-TAU / 12)
    assert mover.shifts == 1


def test_a_boxed_in_robot_takes_the_lane_and_finds_the_free_position():
    c = circle_for(8)
    free = 3
    settled = [on_circle(c, TAU / 8 * j) for j in range(8) if j != free]
    start = on_circle(c, TAU / 8 * 5.5)
    grow = (c.radius + 2.2 * R) / c.radius                    # just outside, behind two robots
    start = (start[0] * grow, start[1] * grow)
    mover = MoveToCircle(c, R)
    p = start
    for _ in range(5000):
        p = mover.act(p, settled, 0.01)
        assert min(math.dist(p, q) for q in settled) >= 2 * R - 1e-12
        if mover.settled:
            break
    assert mover.settled
    assert math.dist(p, on_circle(c, TAU / 8 * free)) < 1e-9


def spread(n, gaps_seed, circle):
    rng = random.Random(gaps_seed)
    m = math.floor(circle.n_estimate)
    slots = sorted(rng.sample(range(m), n))
    return [on_circle(circle, -TAU / m * j) for j in slots]


@pytest.mark.parametrize("n, seed", [(6, 0), (9, 1), (20, 2), (40, 3)])
def test_uniform_transformation_evens_the_gaps_and_keeps_order(n, seed):
    c = circle_for(n * 1.4)
    robots = spread(n, seed, c)
    order = sorted(range(n), key=lambda i: bearing(c, robots[i]))
    rule = [UniformTransformation(c, R, n) for _ in range(n)]
    rng = random.Random(seed)
    for _ in range(100_000):
        moved = False
        for i in rng.sample(range(n), n):
            sensed = [q for j, q in enumerate(robots) if j != i and math.dist(q, robots[i]) <= 1.0]
            new = rule[i].act(robots[i], sensed, 0.01)
            moved |= new != robots[i]
            robots[i] = new
            assert min(math.dist(new, q) for j, q in enumerate(robots) if j != i) >= 2.4 * R - 1e-9
        if not moved:
            break
    assert not moved
    angles = sorted(bearing(c, p) for p in robots)
    gaps = [(b - a) for a, b in zip(angles, angles[1:] + [angles[0] + TAU])]
    assert max(abs(g / (TAU / n) - 1) for g in gaps) < 0.01
    cyclic = sorted(range(n), key=lambda i: bearing(c, robots[i]))
    k = cyclic.index(order[0])
    assert cyclic[k:] + cyclic[:k] == order


def test_a_robot_that_senses_only_the_robot_behind_it_still_moves():
    """Its nearest clockwise robot is almost a full turn ahead: a long gap
    whose chord is short. Algorithm 6 compares angles, so it moves on."""
    c = circle_for(12)
    n = 8
    me = on_circle(c, 0.0)
    behind = on_circle(c, 0.6 * TAU / n)            # counter-clockwise neighbour
    rule = UniformTransformation(c, R, n)
    assert rule.successor_gap(me, [behind]) == pytest.approx(TAU - 0.6 * TAU / n)
    assert rule.act(me, [behind], 0.01) != me


def test_balance_evens_out_a_short_gap_behind():
    c = circle_for(12)
    n = 8
    g = TAU / n
    me = on_circle(c, 0.0)
    ahead = on_circle(c, -1.009 * g)               # within 1 % of 2 pi / n ahead
    behind = on_circle(c, 0.9 * g)                  # 10 % short behind
    plain = UniformTransformation(c, R, n, tolerance=0.01)
    assert plain.act(me, [ahead, behind], 0.01) == me
    balanced = UniformTransformation(c, R, n, tolerance=0.01, balance=True)
    assert balanced.predecessor_gap(me, [ahead, behind]) == pytest.approx(0.9 * g)
    moved = balanced.act(me, [ahead, behind], 0.01)
    assert moved != me and bearing(c, moved) < 0.0       # clockwise, never backwards
    assert bearing(c, moved) >= -(1.009 - 0.9) / 2 * g - 1e-12


@pytest.mark.parametrize("n, seed", [(6, 0), (6, 4), (8, 6), (10, 3)])
def test_thesis_parameters_form_the_circle_whenever_the_estimate_is_not_below_n(n, seed):
    """The thesis' slot of 2R (robots touching on the circle): a position
    between two settled neighbours one slot away is still reachable (the
    corridor test once needed 2.1R there and boxed every such position in)."""
    from rmr.formation.run import THESIS_SETTINGS, run_seed
    report = run_seed(n, seed, THESIS_SETTINGS)
    assert math.floor(report.n_estimate + 1e-9) >= n       # the premise of these cases
    assert report.success, report.reason
    assert report.min_separation >= 2.0 - 1e-9


def test_fit_circle_moves_the_circle_off_walls_and_obstacles_or_says_why():
    from rmr.formation.consensus import circle_radius, fit_circle
    slot = 2 * R + 0.06
    want = circle_radius(slot, 10)
    c = CommonCircle((0.2, 0.2), want, 10.0, 10.0, 1e9, slot)
    box = (0.0, 0.0, 1.5, 1.5)
    obstacle = (0.6, 0.6, 0.9, 0.9)

    def clearance(x, y):
        d = min(x, y, 1.5 - x, 1.5 - y)
        dx = max(obstacle[0] - x, 0.0, x - obstacle[2])
        dy = max(obstacle[1] - y, 0.0, y - obstacle[3])
        return min(d, math.hypot(dx, dy))

    need = R + 0.03
    fitted, why = fit_circle(c, 6, clearance, need, box)
    assert fitted is not None, why
    assert clearance(*fitted.centre) >= fitted.radius + need - 1e-9
    assert math.floor(fitted.n_estimate + 1e-9) >= 6
    assert circle_radius(slot, 6) - 1e-9 <= fitted.radius <= want + 1e-9
    # no place on a 0.5 m floor holds 30 robots: E402's reason, in bounded time
    none, why = fit_circle(CommonCircle((0.25, 0.25), circle_radius(slot, 30), 30.0, 30.0, 1e9,
                                        slot), 30, lambda x, y: min(x, y, 0.5 - x, 0.5 - y),
                           need, (0.0, 0.0, 0.5, 0.5))
    assert none is None and "room for a circle of 30 robots" in why
