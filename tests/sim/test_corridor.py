import math

from rmr.sim.corridor import run_corridor


def test_corridor_demo_lines_up_and_passes_in_deadline_order():
    res = run_corridor(seed=1, limit=90.0)
    assert res.finished == res.robots == 6
    assert res.contacts == 0 and res.obstacle_contacts == 0
    assert res.order == res.deadline_order
    assert res.met == 6 and math.isfinite(res.makespan)
    assert res.messages > 0
