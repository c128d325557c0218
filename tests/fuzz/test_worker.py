"""The worker's verdict is reproducible: time is CPU time of the worker and
its children, wall time only a safety net, and a finding counts only when a
re-run in a fresh worker confirms it."""

from __future__ import annotations

import os

import pytest

import tests.fuzz as fz
from tests.fuzz import Worker

PROBE = "tests.fuzz.worker_probe"


@pytest.fixture
def worker(monkeypatch):
    monkeypatch.setattr(fz, "HANG_SECONDS", 0.6)
    monkeypatch.setattr(fz, "WALL_LIMIT", 6.0)
    w = Worker(PROBE)
    yield w
    w.stop()


def test_cpu_in_the_worker_over_the_limit_is_a_hang(worker):
    status, res = worker.judge(b"spin 30")
    assert status == "finding" and res.kind == "hang"


def test_cpu_in_a_child_process_counts_too(worker):
    status, res = worker.judge(b"child 30")
    assert status == "finding" and res.kind == "hang"


def test_cpu_under_the_limit_is_not_a_hang_however_long_the_wall_time(worker):
    # 2 s of wall time is over 3x the CPU limit: only CPU counts
    assert worker.judge(b"sleep 2") == ("ok", ("sleep",))
    assert worker.judge(b"child 0.2") == ("ok", ("child",))


def test_an_input_that_blocks_past_the_wall_safety_net_is_stuck(worker, monkeypatch):
    monkeypatch.setattr(fz, "WALL_LIMIT", 1.0)
    status, res = worker.judge(b"sleep 30")
    assert status == "finding" and res.kind == "stuck"


def test_a_finding_that_does_not_recur_is_flaky_not_a_finding(worker, tmp_path):
    status, res = worker.judge(f"once {tmp_path / 'm'}".encode())
    assert status == "flaky" and res.key == "once"
    status, res = worker.judge(b"always")
    assert status == "finding" and res.key == "always"


def test_prepare_runs_once_in_the_parent_and_is_not_charged(worker, monkeypatch):
    monkeypatch.setenv("RMR_PROBE_PREPARE_CPU", "1.5")     # over the 0.6 s limit
    import tests.fuzz.worker_probe as probe
    monkeypatch.setattr(fz, "_PREPARED", set())
    monkeypatch.setattr(probe, "PREPARED", [])
    status, features = worker.judge(b"ok")
    assert (status, features) == ("ok", ("ok", (os.getpid(),)))


def test_a_campaign_counts_unconfirmed_findings_apart(monkeypatch, tmp_path):
    import tests.fuzz.worker_probe as probe
    monkeypatch.setattr(probe, "seeds", lambda: [f"once {tmp_path / 'm'}".encode(), b"ok"])
    stats = fz.campaign(probe, 30, 0, max_inputs=2, save=False)
    assert stats.inputs == 2 and stats.flaky == 1 and not stats.findings
