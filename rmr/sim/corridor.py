"""The corridor demo of Fig. 3.1/3.10, on the simulation's own parts.

Robots start in area `s`, line up in area `line` facing the corridor, and
pass through it one at a time in deadline order, granted by the distributed
scheduler (scheduler.py) over the radio (radio.py); the first robot through
plans the path (A*), the others reuse it (§3.4.4); everyone drives with
field-of-view avoidance in the pymunk world and ends in area `t`.

This is the corridor's reference run without a VM: each robot follows the
thesis' plan directly. `rmr run samples/corridor.rmr --world corridor` runs
the sample program's VMs on the physical host (rmr/sim/host.py), which
uses the same parts. `python -m rmr.sim.corridor --out replay.html` writes
this run's replay.
"""

from __future__ import annotations

import argparse
import math
import random
import sys
from dataclasses import dataclass, field, replace

import numpy as np

from rmr.sim.motion import Navigator
from rmr.sim.loop import Simulation
from rmr.sim.planning import follower_plan, plan_path, scenario_grid
from rmr.sim.radio import MessagePool
from rmr.sim.replay import Recorder, write_replay
from rmr.sim.scenario import Scenario, load_scenario, shipped_scenario
from rmr.sim.scheduler import SchedulerAgent
from rmr.sim.world import World, wrap_angle


@dataclass
class CorridorResult:
    robots: int
    makespan: float
    met: int
    missed: int
    contacts: int
    obstacle_contacts: int
    messages: int
    order: list = field(default_factory=list)          # robots in corridor order
    deadline_order: list = field(default_factory=list)  # robots by deadline
    finished: int = 0


def run_corridor(scenario: Scenario | None = None, count: int | None = None, seed: int = 1,
                 limit: float = 120.0, policy: str = "edf", recorder: Recorder | None = None,
                 deadlines=None) -> CorridorResult:
    sc = scenario or load_scenario(shipped_scenario("corridor"))
    if count is not None and count != sc.count:
        from rmr.sim.scenario import _random_placement
        poses = _random_placement(sc, count, sc.areas["s"].bounds(), sc.areas["s"].contains,
                                  random.Random(seed))
        sc = replace(sc, initial_poses=tuple(poses))
    n = sc.count
    rng = random.Random(seed)
    world = World(sc, seed=seed)
    grid = scenario_grid(sc)
    nav = Navigator(world, grid, seed=seed)
    pool = MessagePool(sc.radio, n, seed=seed)
    # the first robot in line waits for the others to line up (its slack allows it)
    agents = [SchedulerAgent(i, pool, policy, service_estimate=3.0, max_gather=8.0,
                             gather_share=0.5) for i in range(n)]
    sim = Simulation(world, nav, recorder)

    def face_corridor(sim, v, w):
        """Robots lined up turn in place to face the corridor (+x)."""
        facing = [i for i in range(n) if state[i] in ("facing", "waiting")]
        if facing:
            v = v.copy()
            w = w.copy()
            v[facing] = 0.0
            w[facing] = np.clip(4.0 * wrap_angle(-sim.readings.pose[facing, 2]),
                                -world.max_turn_rate, world.max_turn_rate)
        return v, w

    sim.after_control = face_corridor

    # line slots facing the corridor (+x), assigned by y so that paths do not cross
    x0, y0, x1, y1 = sc.areas["line"].bounds()
    cy = sum(sc.areas["corridor"].bounds()[1::2]) / 2
    gap = 2 * sc.body.radius + 0.08            # room to slip out of the line
    slots = sorted(((x0 + x1) / 2, cy + (k - (n - 1) / 2) * gap) for k in range(n))
    slots.sort(key=lambda p: p[1])
    by_y = sorted(range(n), key=lambda i: world.pose[i, 1])
    slot_of = {i: slots[k] for k, i in enumerate(by_y)}
    tx0, ty0, tx1, ty1 = sc.areas["t"].bounds()
    park = 2 * sc.body.radius + 0.08
    cols = max(1, int((tx1 - tx0 - 0.1) // park) + 1)
    goals = [(tx1 - 0.1 - (k % cols) * park, ty0 + 0.1 + (k // cols) * park) for k in range(n)]
    cx0, cy0, cx1, cy1 = sc.areas["corridor"].bounds()
    exit_point = (cx1 + 2 * sc.body.radius, (cy0 + cy1) / 2)
    rel_deadline = deadlines or [rng.uniform(20.0, 20.0 + 6.0 * n) for _ in range(n)]

    state = ["to_line"] * n
    start_t = [math.nan] * n
    for i in range(n):
        nav.goto(i, slot_of[i])
    leader_plan = None
    order: list[int] = []
    next_goal = 0
    finished_t = [math.nan] * n

    while world.time < limit and not all(s == "parked" for s in state):
        now = world.time
        for d in pool.deliver(now, world.pose):
            agents[d.receiver].receive(now, d.message.src, d.message.payload)
            if recorder is not None:
                recorder.message(d.message.sent_at, d.at, d.message.src, d.receiver)
        for a in agents:
            a.tick(now)
        for i in range(n):
            if state[i] == "to_line" and not nav.active[i]:
                state[i] = "facing"
            elif state[i] == "facing" and abs(wrap_angle(world.pose[i, 2])) < 0.1:
                state[i] = "waiting"
                start_t[i] = now
                agents[i].trigger(now, "corridor", now + rel_deadline[i])
            elif state[i] == "waiting" and agents[i].granted:
                state[i] = "passing"
                order.append(i)
                target = goals[next_goal]
                next_goal += 1
                # the first robot through plans S_1 -> exit; everyone (itself
                # included) drives S_k -> S'_1 -> P'_1 -> T'_1 -> T_k
                if leader_plan is None:
                    leader_plan = plan_path(grid, tuple(world.pose[i, :2]), exit_point)
                nav._start(i, follower_plan(grid, leader_plan, tuple(world.pose[i, :2]), target))
            elif state[i] == "passing" and world.pose[i, 0] > sc.areas["corridor"].bounds()[2] + sc.body.radius:
                state[i] = "to_t"
                agents[i].finish(now)
            elif state[i] == "to_t" and not nav.active[i]:
                state[i] = "parked"
                finished_t[i] = now
        sim.step()

    # the time assertion: lined up (start) -> through the corridor (finish)
    met = sum(1 for i in range(n) if agents[i].finished_at <= start_t[i] + rel_deadline[i])
    done = [t for t in finished_t if not math.isnan(t)]
    return CorridorResult(
        n, max(done) if len(done) == n else math.nan, met, n - met, world.contacts_robot,
        world.contacts_obstacle, pool.stats.delivered, order,
        sorted([i for i in range(n) if not math.isnan(start_t[i])],
               key=lambda i: start_t[i] + rel_deadline[i]), len(done))


def main(argv=None):
    ap = argparse.ArgumentParser(description="corridor demo (Fig. 3.1/3.10)")
    ap.add_argument("--out", default="corridor-replay.html")
    ap.add_argument("--robots", type=int, default=None)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    sc = load_scenario(shipped_scenario("corridor"))
    rec = Recorder(sc, every=3)
    res = run_corridor(sc, args.robots, args.seed, recorder=rec)
    summary = dict(robots=res.robots, makespan=round(res.makespan, 2), deadlines_met=res.met,
                   deadlines_missed=res.missed, contacts=res.contacts, messages=res.messages)
    write_replay(args.out, rec.recording(**summary))
    print(" ".join(f"{k}={v}" for k, v in summary.items()))
    print(f"corridor order {res.order}; by deadline {res.deadline_order}; replay {args.out}")
    return 0 if res.finished == res.robots and res.contacts == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
