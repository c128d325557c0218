import math

import numpy as np
from hypothesis import assume, given, settings, strategies as st

from rmr.sim.avoidance import Avoidance, AvoidanceParams, _sweep_to_segment
from rmr.sim.motion import Navigator
from rmr.sim.loop import Simulation
from rmr.sim.planning import scenario_grid
from rmr.sim.scenario import parse_scenario
from rmr.sim.world import SensorReadings, World


def scenario(positions, extra=""):
    sc, diags = parse_scenario("[arena]\nwidth = 1.5\nheight = 1.5\n[robots]\npositions = "
                               + repr([list(p) for p in positions]) + "\n" + extra)
    assert not diags
    return sc


def drive(sc, goals, seconds=30.0):
    world = World(sc)
    nav = Navigator(world, scenario_grid(sc))
    for i, g in enumerate(goals):
        nav.goto(i, g)
    sim = Simulation(world, nav)
    sim.run(seconds, stop_when=lambda s: not s.navigator.active.any())
    return world, nav


def test_head_on_swap_passes_on_the_right_without_contact():
    sc = scenario([(0.3, 0.75, 0.0), (1.2, 0.75, math.pi)])
    world = World(sc)
    nav = Navigator(world, scenario_grid(sc))
    nav.goto(0, (1.2, 0.75))
    nav.goto(1, (0.3, 0.75))
    sim = Simulation(world, nav)
    ys = []
    while nav.active.any() and world.time < 30:
        sim.step()
        ys.append(world.pose[:, 1].copy())
    ys = np.array(ys)
    assert np.isfinite(nav.arrived_at).all()
    assert world.contacts_robot == 0 and world.contacts_obstacle == 0
    # robot 0 drives +x, so its right is -y; robot 1 drives -x, its right is +y
    assert ys[:, 0].min() < 0.75 - 0.03 and ys[:, 1].max() > 0.75 + 0.03


def test_robot_parked_on_the_path_is_driven_around():
    sc = scenario([(0.2, 0.75, 0.0), (0.75, 0.75, 0.0)])
    world = World(sc)
    nav = Navigator(world, scenario_grid(sc))
    nav.goto(0, (1.3, 0.75))                       # robot 1 stays where it is
    Simulation(world, nav).run(30, stop_when=lambda s: not s.navigator.active[0])
    assert np.isfinite(nav.arrived_at[0]) and world.contacts_robot == 0


def readings(pose, nb, edges=()):
    nb = np.array(nb, dtype=float).reshape(-1, 4)
    ed = np.array(edges, dtype=float).reshape(-1, 5)
    none = np.empty(0)
    return SensorReadings(0.0, np.array(pose, dtype=float), nb[:, 0].astype(int), nb[:, 1].astype(int),
                          nb[:, 2], nb[:, 3], none.astype(int), none, none,
                          ed[:, 0].astype(int), ed[:, 1:3], ed[:, 3:5])


coord = st.floats(-0.6, 0.6, allow_nan=False)


@settings(max_examples=50, deadline=None)
@given(coord, coord, coord, coord)
def test_sweep_to_segment_matches_stepping_the_disc(ax, ay, bx, by):
    W = 0.074
    got = float(_sweep_to_segment(np.array(ax), np.array(ay), np.array(bx), np.array(by), W))

    def gap(t):
        ex, ey = bx - ax, by - ay
        l2 = ex * ex + ey * ey
        lam = 0.0 if l2 == 0 else min(1.0, max(0.0, ((t - ax) * ex - ay * ey) / l2))
        return math.hypot(t - (ax + lam * ex), -(ay + lam * ey)) - W
    ts = np.linspace(0, 1.5, 3001)
    touching = [t for t in ts if gap(t) <= 0]
    assume(gap(0.0) > 1e-3)          # the guard never lets a body overlap an edge
    expected = touching[0] if touching else math.inf
    if expected == math.inf:
        assert got > 1.5 - 1e-3
    else:
        assert abs(got - expected) <= 1e-3


def test_free_distance_along_a_wall_and_towards_it():
    a = Avoidance(1, 0.07, 0.2, 3.0)
    wall = [[0, -1.0, 0.075, 1.0, 0.075]]               # parallel, 5 mm beside the body
    r = readings([[0.5, 0.5, 0.0]], np.empty((0, 4)), wall)
    free = a.free_distance(r, np.array([0]), np.array([[0.0, 0.3, -0.3]]), 0.25)[0]
    assert free[0] == 0.25 and free[2] == 0.25 and free[1] < 0.02


def test_stop_if_dangerous_then_turn():
    a = Avoidance(1, 0.07, 0.2, 3.0)
    # a neighbour straight ahead, 2 cm edge to edge, goal beyond it
    r = readings([[0.5, 0.5, 0.0]], [[0, 1, 0.16, 0.0]])
    v, w = a.control(r, np.array([[1.2, 0.5]]), np.array([True]))
    assert v[0] <= 0 and w[0] != 0                # stop at once, turn away
    assert w[0] < 0                               # to the right first
    free = readings([[0.5, 0.5, 0.0]], np.empty((0, 4)))
    v, w = Avoidance(1, 0.07, 0.2, 3.0).control(free, np.array([[1.2, 0.5]]), np.array([True]))
    assert v[0] > 0.15 and abs(w[0]) < 1e-9


def test_guard_never_moves_into_a_close_neighbour():
    a = Avoidance(1, 0.07, 0.2, 3.0, AvoidanceParams())
    for bearing in np.linspace(-math.pi / 2 + 0.01, math.pi / 2 - 0.01, 25):
        d = 0.145                                  # 5 mm gap
        r = readings([[0.5, 0.5, 0.0]], [[0, 1, d * math.cos(bearing), d * math.sin(bearing)]])
        v, _ = a.control(r, np.array([[0.5 + math.cos(bearing), 0.5 + math.sin(bearing)]]),
                         np.array([True]))
        # moving forward for one control period must not close the gap to contact
        f, l = d * math.cos(bearing), d * math.sin(bearing)
        step = max(v[0], 0.0) / 60
        assert math.hypot(f - step, l) > 0.14


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(2, 8))
def test_a_robots_decision_reads_only_its_own_readings(seed, n):
    rng = np.random.default_rng(seed)
    pose = np.column_stack([rng.uniform(0.2, 1.3, (n, 2)), rng.uniform(-3, 3, n)])
    pairs = [(i, j) for i in range(n) for j in range(n) if i != j and rng.random() < 0.6]
    nb = [[i, j, rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3)] for i, j in pairs]
    goal = rng.uniform(0.2, 1.3, (n, 2))
    full = Avoidance(n, 0.07, 0.2, 3.0, seed=1).control(readings(pose, nb), goal, np.ones(n, bool))
    for i in range(n):
        own = [row for row in nb if row[0] == i]
        others = [[row[0], row[1], rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3)]
                  for row in nb if row[0] != i]
        alone = Avoidance(n, 0.07, 0.2, 3.0, seed=1).control(readings(pose, own + others), goal,
                                                            np.ones(n, bool))
        assert alone[0][i] == full[0][i] and alone[1][i] == full[1][i]


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 10_000))
def test_random_small_scenes_have_no_robot_contacts(seed):
    rng = np.random.default_rng(seed)
    sc, _ = parse_scenario(f"seed = {seed}\n[arena]\nwidth = 1.5\nheight = 1.5\n"
                           "[robots]\ncount = 6\n")
    goals = []
    while len(goals) < 6:
        g = tuple(rng.uniform(0.15, 1.35, 2))
        if all(math.dist(g, h) > 0.2 for h in goals):
            goals.append(g)
    world, nav = drive(sc, goals, seconds=15.0)
    assert world.contacts_robot == 0


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(1, 8))
def test_compiled_control_matches_the_numpy_law(seed, n):
    """The compiled kernel (avoidance._kernels) and the fleet-wide numpy
    version give the same commands and the same state, step after step."""
    rng = np.random.default_rng(seed)
    pose = np.column_stack([rng.uniform(0.2, 1.3, (n, 2)), rng.uniform(-3, 3, n)])
    pairs = [(i, j) for i in range(n) for j in range(n) if i != j and rng.random() < 0.6]
    nb = [[i, j, rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3)] for i, j in pairs]
    E = int(rng.integers(0, 4))
    edges = [[rng.integers(0, n), *rng.uniform(-0.4, 0.4, 4)] for _ in range(E)]
    r = readings(pose, nb, edges)
    r.ob_robot = np.array([int(e[0]) for e in edges], dtype=int)
    r.ob_fwd, r.ob_left = rng.uniform(-0.2, 0.2, E), rng.uniform(-0.2, 0.2, E)
    goal = rng.uniform(0.2, 1.3, (n, 2))
    act = rng.random(n) < 0.8
    p = AvoidanceParams(backoff=(0.2, 0.2))          # no randomness in the waits
    a, b = Avoidance(n, 0.07, 0.2, 3.0, p, seed=1), Avoidance(n, 0.07, 0.2, 3.0, p, seed=1)
    for step in range(4):
        cap = rng.uniform(0.0, 0.3, n) if step == 1 else None
        va, wa = a.control(r, goal, act, cap)
        vb, wb = b.control_numpy(r, goal, act, cap)
        assert np.allclose(va, vb) and np.allclose(wa, wb)
        assert (a.mode == b.mode).all() and (a.waits == b.waits).all()
        assert np.allclose(a.wait_until, b.wait_until) and np.allclose(a.yield_until, b.yield_until)
        assert np.allclose(np.nan_to_num(a.heading), np.nan_to_num(b.heading))
        assert a.stops == b.stops
        r.time += 0.1


def test_a_parked_robot_in_the_only_gap_gives_way_and_returns():
    """A robot parked in the only gap (between an obstacle and the wall,
    too narrow to pass beside it) steps aside for the robot pressing to get
    through, and returns to where it parked; without giving way the other
    robot never gets through."""
    from rmr.sim.motion import GiveWay
    sc = scenario([(0.3, 0.3, 0.0), (0.75, 1.35, 0.0)],
                  "[[obstacle]]\nrect = [0.6, 0.0, 0.9, 1.2]\n")
    for give_way in (True, False):
        world = World(sc)
        nav = Navigator(world, scenario_grid(sc), give_way=GiveWay(enabled=give_way))
        nav.goto(1, (0.75, 1.35))                  # already there: parks at once
        nav.goto(0, (1.2, 0.3))                    # its only way is through the gap
        Simulation(world, nav).run(60, stop_when=lambda s: not (
            s.navigator.active.any() or s.navigator.parked_busy()))
        assert world.contacts_robot == 0 and world.contacts_obstacle == 0
        if give_way:
            assert np.isfinite(nav.arrived_at[0]) and nav.give_ways >= 1
            assert math.dist(world.pose[1, :2], (0.75, 1.35)) < 0.05   # back home
        else:
            assert not np.isfinite(nav.arrived_at[0])
