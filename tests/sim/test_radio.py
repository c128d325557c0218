import pytest

from rmr.sim.radio import MessagePool
from rmr.sim.scenario import Radio

POS = [(0.0, 0.0), (0.5, 0.0), (2.0, 0.0)]


def pool(**kw):
    s = dict(range=1.0, loss=0.0, bandwidth=1000.0, latency=0.01)
    s.update(kw)
    return MessagePool(Radio(**s), len(POS), seed=4)


def test_latency_and_transmission_time():
    p = pool()
    p.send(0.0, 0, 1, "hello", 100)               # 0.1 s on air + 0.01 s latency
    assert p.deliver(0.10, POS) == []
    (d,) = p.deliver(0.11, POS)
    assert d.receiver == 1 and d.message.payload == "hello" and d.at == pytest.approx(0.11)


def test_bandwidth_queues_messages_behind_each_other():
    p = pool()
    a = p.send(0.0, 0, 1, "a", 1000)
    b = p.send(0.0, 0, 1, "b", 1000)
    c = p.send(0.0, 1, 0, "c", 1000)              # another robot's radio is free
    assert a.deliver_at == pytest.approx(1.01)
    assert b.tx_start == pytest.approx(1.0) and b.deliver_at == pytest.approx(2.01)
    assert c.deliver_at == pytest.approx(1.01)
    assert p.stats.max_queueing == pytest.approx(1.0)
    got = [d.message.payload for d in p.deliver(5.0, POS)]
    assert got == ["a", "c", "b"]


def test_broadcast_reaches_robots_in_range_only():
    p = pool()
    p.send(0.0, 0, None, "hi", 10)
    got = p.deliver(1.0, POS)
    assert [d.receiver for d in got] == [1]
    assert p.stats.out_of_range == 1
    p.send(1.0, 0, 2, "far", 10)
    assert p.deliver(2.0, POS) == [] and p.stats.out_of_range == 2


def test_loss_rate_is_seeded_and_about_right():
    def run():
        p = pool(loss=0.3, bandwidth=1e9)
        for k in range(2000):
            p.send(k * 0.001, 0, 1, k, 10)
        return [d.message.payload for d in p.deliver(10.0, POS)], p.stats
    got, stats = run()
    again, _ = run()
    assert got == again
    assert stats.lost + stats.delivered == 2000
    assert 0.25 < stats.lost / 2000 < 0.35


def test_bad_size():
    with pytest.raises(ValueError):
        pool().send(0.0, 0, 1, "x", 0)
