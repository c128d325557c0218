"""A Zenoh fleet of robot processes ends in the same final facts as the
logical fleet, for confluent programs, also under message loss and a
router restart; membership follows the processes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rmr.net import launcher
from rmr.net.launcher import Watcher, ZenohFleet
from tests.net.conftest import ROOT, compile_to, logical_facts



CONFLUENT = [
    ("samples/token_ring.rmr", 4),
    ("samples/s_to_t_moveto.rmr", 3),
    ("samples/comprehension.rmr", 4),
    ("samples/token_ring.rmr", 16),
]


def zenoh_run(program: str, robots: int, *extra: str) -> dict:
    proc = subprocess.run([sys.executable, "-m", "rmr.cli.rmr", "run", program, "--robots",
                           str(robots), "--transport", "zenoh", "--json", "--until", "90",
                           *extra], capture_output=True, text=True, cwd=ROOT, timeout=150)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def facts_of(doc: dict) -> dict[str, list[str]]:
    return {r["id"]: sorted(r["facts"]) for r in doc["robots"]}


@pytest.mark.parametrize("program,robots", CONFLUENT, ids=lambda x: str(x))
def test_a_zenoh_fleet_ends_in_the_logical_fleets_final_facts(program, robots):
    doc = zenoh_run(program, robots)
    assert doc["transport"]["quiescent"]
    assert facts_of(doc) == logical_facts(program, robots)
    assert doc["network"]["sent"] == doc["network"]["delivered"]


def test_thirty_percent_loss_at_the_sender_loses_and_doubles_nothing():
    doc = zenoh_run("samples/token_ring.rmr", 6, "--loss", "0.3")
    assert facts_of(doc) == logical_facts("samples/token_ring.rmr", 6)
    n = doc["network"]
    assert n["lost"] > 0 and n["retransmitted"] > 0
    assert n["sent"] == n["delivered"]          # every fact once, none twice


def test_a_router_killed_and_restarted_mid_run_loses_nothing(tmp_path, fleets):
    program = compile_to(ROOT / "tests/net/programs/relay_moveto.rmr", tmp_path / "p.rmrb")
    fleet = ZenohFleet(program, ("r1", "r2", "r3"), fleet="routerkill")
    fleets.append(fleet)
    fleet.start()
    watcher = Watcher(fleet)
    try:
        time.sleep(2.0)                              # the token is on its way
        fleet.kill(fleet.router)
        fleet.router.wait(5)
        time.sleep(1.0)
        fleet.start_router()
        assert watcher.wait_quiescent(60.0)
        result = launcher.collect(watcher, fleet.robots, 0, True, time.time())
    finally:
        watcher.close()
    got = {r.id: sorted(r.facts) for r in result.result.robots}
    assert got == logical_facts(str(ROOT / "tests/net/programs/relay_moveto.rmr"), 3)
    assert got["r3"] == ["!holder(r3)", "!next(r3, r1)"]     # five hops: r1 r2 r3 r1 r2 r3


def _trace(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def test_a_killed_robot_is_left_within_two_seconds_and_rejoins(tmp_path, fleets):
    program = compile_to(ROOT / "tests/net/programs/membership.rmr", tmp_path / "m.rmrb")
    fleet = ZenohFleet(program, ("r1", "r2", "r3"), fleet="membership")
    fleets.append(fleet)
    fleet.start()
    # r1 traces its membership events
    fleet.kill(fleet.procs["r1"], signal.SIGTERM)
    fleet.procs["r1"].wait(10)
    trace = tmp_path / "r1.jsonl"
    argv = [sys.executable, "-m", "rmr.cli.rmr", "robot", str(program), "--id", "r1",
            "--fleet", fleet.fleet, "--connect", fleet.endpoint, "--robots", "r1,r2,r3",
            "--epoch", repr(fleet.epoch), "--trace", str(trace)]
    fleet.procs["r1"] = subprocess.Popen(argv, start_new_session=True,
                                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    watcher = Watcher(fleet)
    try:
        assert watcher.wait_quiescent(30.0)
        killed_at = (time.time() - fleet.epoch) * 1000
        fleet.kill(fleet.procs["r3"])                # kill -9
        fleet.procs["r3"].wait(5)
        deadline = time.time() + 10
        left = []
        while time.time() < deadline and not left:
            left = [e for e in _trace(trace) if e["event"] == "left" and e.get("peer") == "r3"]
            time.sleep(0.1)
        assert left, "r1 never saw r3 leave"
        assert left[0]["t"] * 1000 - killed_at <= 2000
        r1 = watcher.state("r1")["robot"]["facts"]
        assert "covered(r1, survey, r3)" in r1
        fleet.start_robot("r3")                       # a restarted robot rejoins
        deadline = time.time() + 15
        while time.time() < deadline:
            joins = [e for e in _trace(trace) if e["event"] == "alive" and e.get("peer") == "r3"]
            if len(joins) >= 2:
                break
            time.sleep(0.1)
        assert len(joins) >= 2
        assert watcher.wait_quiescent(30.0)
        assert watcher.state("r1")["robot"]["facts"].count("alive(r1, r3)") == 2
    finally:
        watcher.close()


def test_a_robot_process_exits_cleanly_on_sigterm_and_sigint(tmp_path, fleets):
    program = compile_to(ROOT / "samples/token_ring.rmr", tmp_path / "t.rmrb")
    for sig in (signal.SIGTERM, signal.SIGINT):
        fleet = ZenohFleet(program, ("r1", "r2", "r3", "r4"), fleet=f"sig{int(sig)}")
        fleets.append(fleet)
        fleet.start()
        watcher = Watcher(fleet)
        try:
            assert watcher.wait_quiescent(30.0)
        finally:
            watcher.close()
        p = fleet.procs["r2"]
        os.kill(p.pid, sig)
        assert p.wait(10) == 0
        with pytest.raises(ProcessLookupError):      # nothing of its group is left
            os.killpg(p.pid, 0)


def test_a_robot_process_that_fails_is_reported_with_its_log():
    # the program names r5; each robot process refuses a fleet of three (E206)
    proc = subprocess.run([sys.executable, "-m", "rmr.cli.rmr", "run",
                           str(ROOT / "tests/net/programs/names_r5.rmr"), "--robots", "3",
                           "--transport", "zenoh", "--until", "30"],
                          capture_output=True, text=True, cwd=ROOT, timeout=90)
    assert proc.returncode == 1
    assert "error[E251]" in proc.stderr and "E206" in proc.stderr


def test_a_fleet_still_busy_at_the_wall_clock_limit_is_E252():
    proc = subprocess.run([sys.executable, "-m", "rmr.cli.rmr", "run",
                           str(ROOT / "tests/net/programs/shuttle.rmr"), "--robots", "1",
                           "--transport", "zenoh", "--until", "4", "--json"],
                          capture_output=True, text=True, cwd=ROOT, timeout=90)
    assert proc.returncode == 1, proc.stderr
    assert "error[E252]" in proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["transport"]["quiescent"] is False
    assert len(doc["robots"][0]["actions"]) >= 2          # it was shuttling when stopped


def test_a_burst_beyond_the_link_limit_is_E208_not_an_internal_error():
    # 2,000 facts to one peer at one instant: more than 1,024 unacknowledged on r1->r2
    proc = subprocess.run([sys.executable, "-m", "rmr.cli.rmr", "run",
                           str(ROOT / "tests/net/programs/burst.rmr"), "--robots", "2",
                           "--transport", "zenoh", "--until", "60"],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 1, proc.stderr
    assert "E208" in proc.stderr and "internal error" not in proc.stderr
