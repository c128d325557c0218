import pytest

from rmr.sim.radio import FRAME_OVERHEAD, FRAME_PAYLOAD, MessagePool, air_bytes, frames_of
from rmr.sim.scenario import Radio

POS = [(0.0, 0.0), (0.5, 0.0), (2.0, 0.0)]


def pool(**kw):
    s = dict(range=1.0, loss=0.0, bandwidth=1000.0, latency=0.01)
    s.update(kw)
    return MessagePool(Radio(**s), len(POS), seed=4)


def test_latency_and_transmission_time():
    p = pool()
    p.send(0.0, 0, 1, "hello", 100)               # one frame: 0.115 s on air + 0.01 s latency
    assert p.deliver(0.12, POS) == []
    (d,) = p.deliver(0.125, POS)
    assert d.receiver == 1 and d.message.payload == "hello" and d.at == pytest.approx(0.125)


def test_the_channel_is_shared_by_the_senders_that_hear_each_other():
    p = pool()
    on_air = air_bytes(1000) / 1000.0
    p.deliver(0.0, POS)                           # the carrier is sensed where the robots are
    a = p.send(0.0, 0, 1, "a", 1000)
    b = p.send(0.0, 0, 1, "b", 1000)              # behind a, at its own radio
    c = p.send(0.0, 1, 0, "c", 1000)              # robot 1 hears robot 0: it defers
    d = p.send(0.0, 2, None, "d", 10)             # robot 2 is out of range: it does not
    assert a.deliver_at == pytest.approx(on_air + 0.01)
    assert b.tx_start == pytest.approx(on_air) and c.tx_start == pytest.approx(2 * on_air)
    assert d.tx_start == 0.0
    assert p.stats.max_queueing == pytest.approx(2 * on_air)
    got = [d.message.payload for d in p.deliver(10.0, POS)]
    assert got == ["a", "b", "c"] and p.stats.contention == 0


def test_hidden_terminals_collide_at_the_robot_between_them():
    mid = [(0.0, 0.0), (0.9, 0.0), (1.8, 0.0)]   # 0 and 2 cannot hear each other
    p = pool()
    p.deliver(0.0, mid)
    p.send(0.0, 0, 1, "left", 50)
    p.send(0.01, 2, 1, "right", 50)              # overlaps the first on the air
    assert p.deliver(1.0, mid) == []
    assert p.stats.contention == 2 and p.stats.lost == 0
    p.send(2.0, 0, 1, "alone", 50)               # one at a time gets through
    assert [d.message.payload for d in p.deliver(3.0, mid)] == ["alone"]


def test_large_messages_are_fragmented_into_802_15_4_frames():
    assert frames_of(1) == 1 and frames_of(FRAME_PAYLOAD) == 1 and frames_of(FRAME_PAYLOAD + 1) == 2
    assert FRAME_PAYLOAD + FRAME_OVERHEAD == 127
    p = pool(bandwidth=1e9)
    m = p.send(0.0, 0, 1, "big", 3 * FRAME_PAYLOAD)
    assert m.frames == 3 and p.stats.frames == 3
    # a message is lost when any of its frames is: 1 - 0.9^3 of them
    p = pool(loss=0.1, bandwidth=1e9)
    for k in range(2000):
        p.send(k * 0.001, 0, 1, k, 3 * FRAME_PAYLOAD)
    p.deliver(10.0, POS)
    assert 0.22 < p.stats.lost / 2000 < 0.32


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
