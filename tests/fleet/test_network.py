"""Laws of the reliable fact delivery, on the network layer alone."""

from __future__ import annotations

import os
import random

import pytest
from hypothesis import given, settings, strategies as st

from rmr.fleet.events import EventQueue
from rmr.fleet.network import Network, NetworkConfig

ROBOTS = ["r1", "r2", "r3"]

sends = st.lists(
    st.tuples(st.sampled_from(ROBOTS), st.sampled_from(ROBOTS), st.integers(0, 50)),
    min_size=0, max_size=30)


def simulate(seed, plan, loss, duplication, latency=10):
    """Send `plan` (src, dst, send time in ms); return what was delivered."""
    queue = EventQueue()
    delivered = []
    trace = []
    net = Network(queue, random.Random(seed),
                  NetworkConfig(latency_ms=latency, loss=loss, duplication=duplication),
                  deliver=lambda src, dst, payload, seq: delivered.append((src, dst, payload)),
                  observe=lambda kind, **f: trace.append((queue.now, kind, sorted(f.items()))))
    for i, (src, dst, at) in enumerate(plan):
        queue.schedule(at, net.send, src, dst, ("msg", i))
    queue.run()
    return delivered, trace, net


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), plan=sends,
       loss=st.floats(0.0, 0.7), duplication=st.floats(0.0, 0.5))
def test_loss_never_loses_a_message_and_never_duplicates_one(seed, plan, loss, duplication):
    delivered, _, net = simulate(seed, plan, loss, duplication)
    expected = sorted((src, dst, ("msg", i)) for i, (src, dst, _) in enumerate(plan))
    assert sorted(delivered) == expected
    assert net.in_flight() == 0
    assert net.stats.sent == net.stats.delivered == len(plan)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), plan=sends, loss=st.floats(0.0, 0.6))
def test_delivery_keeps_send_order_per_link(seed, plan, loss):
    delivered, _, _ = simulate(seed, plan, loss, 0.2)
    sent_order = {}
    for i, (src, dst, at) in sorted(enumerate(plan), key=lambda x: (x[1][2], x[0])):
        sent_order.setdefault((src, dst), []).append(("msg", i))
    got = {}
    for src, dst, payload in delivered:
        got.setdefault((src, dst), []).append(payload)
    assert got == sent_order


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), plan=sends, loss=st.floats(0.0, 0.6))
def test_same_seed_same_run(seed, plan, loss):
    a = simulate(seed, plan, loss, 0.1)
    b = simulate(seed, plan, loss, 0.1)
    assert a[0] == b[0] and a[1] == b[1]
    assert a[2].stats == b[2].stats


def test_loss_causes_retransmission_but_no_loss_causes_none():
    plan = [("r1", "r2", 0)] * 50
    _, _, lossless = simulate(7, plan, 0.0, 0.0)
    assert lossless.stats.retransmitted == 0 and lossless.stats.lost == 0
    delivered, _, lossy = simulate(7, plan, 0.5, 0.0)
    assert lossy.stats.lost > 0 and lossy.stats.retransmitted > 0
    assert len(delivered) == 50


def test_a_radio_that_loses_everything_is_refused():
    with pytest.raises(ValueError):
        NetworkConfig(loss=1.0)


@pytest.mark.fuzz
@pytest.mark.skipif(not os.environ.get("RMR_FUZZ"), reason="set RMR_FUZZ=1")
@settings(max_examples=2000, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), plan=sends,
       loss=st.floats(0.0, 0.9), duplication=st.floats(0.0, 0.9))
def test_fuzz_reliable_delivery(seed, plan, loss, duplication):
    delivered, _, net = simulate(seed, plan, loss, duplication)
    assert sorted(delivered) == sorted((s, d, ("msg", i)) for i, (s, d, _) in enumerate(plan))
