import math

from rmr.sim.radio import MessagePool
from rmr.sim.scenario import Radio
from rmr.sim.scheduler import SchedulerRun

POS = [(0.1 * k, 0.0) for k in range(6)]


def run(deadlines, policy="edf", loss=0.0, fail=None, triggers=None, until=40.0):
    pool = MessagePool(Radio(range=5.0, loss=loss, bandwidth=31250, latency=0.005), len(deadlines), seed=2)
    sr = SchedulerRun(pool, POS[:len(deadlines)], policy)
    for i, d in enumerate(deadlines):
        t = triggers[i] if triggers else 0.01 * (i + 1)
        sr.at(t, "trigger", i, "corridor", t + d, 1.0)
    if fail is not None:
        sr.at(*fail)
    sr.run(until)
    return sr


def test_first_robot_leads_and_grants_in_deadline_order():
    sr = run([10, 4, 8, 6])
    assert sr.agents[0].role == "leader"
    assert all(a.leader == 0 for a in sr.agents)
    assert [r for _, r in sr.grants] == [1, 3, 2, 0]
    times = [t for t, _ in sr.grants]
    assert all(b - a >= 1.0 - 1e-9 for a, b in zip(times, times[1:]))   # one at a time


def test_fcfs_grants_in_arrival_order():
    sr = run([10, 4, 8, 6], policy="fcfs")
    assert [r for _, r in sr.grants] == [0, 1, 2, 3]


def test_a_failed_leader_is_replaced_and_nobody_waits_forever():
    # the leader (robot 0, latest deadline) dies after the first grant
    sr = run([20, 4, 8, 6, 12], fail=(2.5, "fail", 0))
    granted = {r for _, r in sr.grants}
    assert granted >= {1, 2, 3, 4}
    new = [a for a in sr.agents if a.alive and a.role == "leader"]
    assert len(new) == 1 and new[0].robot != 0


def test_lossy_radio_still_serves_everyone():
    sr = run([9, 3, 7, 5, 11, 13], loss=0.2)
    assert {r for _, r in sr.grants} == set(range(6))
    assert all(not math.isnan(a.finished_at) for a in sr.agents)


def test_late_arrival_joins_the_existing_group():
    sr = run([10, 10, 3], triggers=[0.0, 0.02, 1.5])
    assert sr.agents[2].leader == 0
    order = [r for _, r in sr.grants]
    assert order.index(2) < order.index(1)       # earlier deadline overtakes the queue
