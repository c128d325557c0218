"""Parking slots agreed by radio (rmr/sim/parking.py): claims, ranks,
answers and yields; after every claim is heard no two robots hold one slot."""

from __future__ import annotations

import math
import random

import numpy as np
from hypothesis import given, settings, strategies as st

from rmr.sim.parking import Parking
from rmr.sim.scenario import parse_scenario
from tests.vm.support import compile_text

AREA = """
seed = 1
[arena]
width = 1.5
height = 1.5
[areas.t]
rect = [0.9, 0.3, 1.4, 1.2]
[robots]
positions = [{positions}]
[radio]
range = 3.0
"""


def scene(n):
    pos = ", ".join(f"[0.2, {0.15 + 0.15 * k:.2f}, 0.0]" for k in range(n))
    sc, diags = parse_scenario(AREA.format(positions=pos), "p.toml")
    assert not diags, diags
    return sc


class Air:
    """A radio that holds every broadcast until `deliver` hands it to every
    other robot, in an order the test chooses."""

    def __init__(self):
        self.queue = []

    def send(self, now, src, dst, payload, size):
        assert dst is None and size > 0
        self.queue.append((src, payload))


class Nav:
    def __init__(self, sc):
        self.pose = np.array([(p.x, p.y, p.theta) for p in sc.initial_poses])


def fleet(n):
    sc = scene(n)
    air, nav = Air(), Nav(sc)
    parking = Parking(sc, n, air, nav)
    moved = []
    parking.on_moved = lambda i, target, now: moved.append((i, target))
    return sc, air, nav, parking, moved


def settle(air, parking, n, rng, now=0.1, limit=10_000):
    steps = 0
    while air.queue:
        steps += 1
        assert steps < limit, "the claims never settle"
        src, payload = air.queue.pop(rng.randrange(len(air.queue)))
        for j in rng.sample(range(n), n):
            if j != src:
                parking.heard(j, src, payload, now)


def test_two_robots_claiming_one_slot_the_later_rank_yields():
    sc, air, nav, parking, moved = fleet(2)
    nav.pose[:, :2] = [(0.2, 0.75), (0.2, 0.75)]       # both nearest the same slot
    a = parking.claim("t", 0, (0.2, 0.75), 0.0)
    b = parking.claim("t", 1, (0.2, 0.75), 0.0)
    assert a == b                                      # neither had heard the other
    settle(air, parking, 2, random.Random(0))
    assert parking.own[0][1] != parking.own[1][1]
    assert [i for i, _ in moved] == [1]                # (t, id): robot 0 ranks first
    assert parking.yields == 1 and parking.messages >= 3


def test_a_parked_robot_keeps_its_slot_against_an_earlier_claim():
    sc, air, nav, parking, moved = fleet(2)
    parking.claim("t", 1, (0.2, 0.75), 5.0)
    parking.arrived(1, 6.0)
    air.queue.clear()                                  # robot 0 heard none of it
    parking.claim("t", 0, (0.2, 0.75), 1.0)            # (t is earlier, but 1 is parked)
    settle(air, parking, 2, random.Random(0))
    assert parking.own[0][1] != parking.own[1][1]
    assert [i for i, _ in moved] == [0]


@settings(max_examples=30, deadline=None)
@given(st.integers(2, 9), st.integers(0, 10**6), st.lists(st.floats(0.0, 2.0), min_size=9,
                                                           max_size=9))
def test_after_every_claim_is_heard_the_slots_are_distinct(n, seed, times):
    rng = random.Random(seed)
    sc, air, nav, parking, moved = fleet(n)
    for i in rng.sample(range(n), n):
        parking.claim("t", i, tuple(nav.pose[i, :2]), round(times[i], 1))
        if rng.random() < 0.5:
            settle(air, parking, n, rng, now=2.0)
    settle(air, parking, n, rng, now=2.0)
    held = [parking.own[i][1] for i in range(n) if i in parking.own]
    assert len(held) == n and len(set(held)) == n
    pts = parking.map.area("t")
    for a in range(n):
        for b in range(a):
            assert math.dist(pts[held[a]], pts[held[b]]) >= 2 * sc.body.radius


def test_moveto_to_one_area_is_negotiated_and_counted():
    from rmr.sim.host import PhysicalConfig, PhysicalFleet
    program = compile_text("type action moveto(robot, area).\nstart(R).\n"
                           "start(R) -o moveto(R, t).\n")
    sc = scene(4)
    res = PhysicalFleet(program, PhysicalConfig(robots=("r1", "r2", "r3", "r4"), seed=2,
                                                scenario=sc)).run()
    assert all("location(r%d, t)" % (k + 1) in r.facts for k, r in enumerate(res.robots))
    assert res.radio["parking_messages"] >= 4 and "parking_yields" in res.radio
    assert res.contacts == 0 and res.obstacle_contacts == 0
    for a in range(4):
        for b in range(a):
            assert math.dist(res.poses[a][:2], res.poses[b][:2]) > 2 * sc.body.radius
