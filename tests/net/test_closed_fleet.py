"""A closed fleet accepts only its roster's signed facts and its owner's
signed bytecode: intruders are dropped and counted, never inserted."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
import zenoh

from rmr.net import codec, keys
from rmr.net.auth import (AuthError, add_robot, check_bytecode, init_fleet, load_roster, new_key,
                          read_key, sign_bytecode)
from rmr.net.launcher import Watcher, ZenohFleet
from rmr.net.session import config
from tests.net.conftest import ROOT, compile_to

PROGRAM = ROOT / "samples/token_ring.rmr"


def rmr(*args, **kw):
    return subprocess.run([sys.executable, "-m", "rmr.cli.rmr", *args], capture_output=True,
                          text=True, cwd=ROOT, timeout=60, **kw)


@pytest.fixture
def closed(tmp_path):
    home = tmp_path / "fleets"
    assert rmr("fleet", "init", "lab", "--home", str(home)).returncode == 0
    for rid in ("r1", "r2", "r3", "r4"):
        assert rmr("fleet", "add", "lab", rid, "--home", str(home)).returncode == 0
    code = compile_to(PROGRAM, tmp_path / "ring.rmrb")
    signed = subprocess.run([sys.executable, "-m", "rmr.cli.rmrc", "compile", str(PROGRAM), "-o",
                             str(code), "-q", "--sign", str(home / "lab" / "owner.key")],
                            capture_output=True, text=True, cwd=ROOT)
    assert signed.returncode == 0, signed.stderr
    return home / "lab", code


def test_the_roster_is_signed_and_an_altered_roster_is_refused(closed):
    fleet_dir, _ = closed
    roster = load_roster(fleet_dir)
    assert sorted(roster.robots) == ["r1", "r2", "r3", "r4"]
    doc = json.loads((fleet_dir / "roster.json").read_text())
    doc["robots"]["r9"] = doc["robots"]["r1"]
    (fleet_dir / "roster.json").write_text(json.dumps(doc))
    with pytest.raises(AuthError) as e:
        load_roster(fleet_dir)
    assert e.value.code == "E133"


def test_unsigned_altered_and_foreign_bytecode_is_refused(closed, tmp_path):
    fleet_dir, code = closed
    data = code.read_bytes()
    check_bytecode(data, code, load_roster(fleet_dir))           # the signed one runs
    args = ["--id", "r1", "--fleet", "lab", "--trust", str(fleet_dir),
            "--key", str(fleet_dir / "keys" / "r1.key")]
    unsigned = tmp_path / "unsigned.rmrb"
    unsigned.write_bytes(data)
    altered = tmp_path / "altered.rmrb"
    altered.write_bytes(data[:-1] + bytes([data[-1] ^ 1]))
    (tmp_path / "altered.rmrb.sig").write_bytes((code.parent / "ring.rmrb.sig").read_bytes())
    foreign = tmp_path / "foreign.rmrb"
    foreign.write_bytes(data)
    (tmp_path / "foreign.rmrb.sig").write_bytes(sign_bytecode(data, new_key()))
    for path, expected in ((unsigned, "E130"), (altered, "E131"), (foreign, "E132"),
                           (PROGRAM, "E130")):
        proc = rmr("robot", str(path), *args)
        assert proc.returncode == 1, proc.stderr
        assert f"error[{expected}]" in proc.stderr, proc.stderr
        assert "Traceback" not in proc.stderr


def test_a_robot_must_hold_the_key_the_roster_names(closed):
    fleet_dir, code = closed
    proc = rmr("robot", str(code), "--id", "r1", "--fleet", "lab", "--trust", str(fleet_dir),
               "--key", str(fleet_dir / "keys" / "r2.key"))
    assert proc.returncode == 1 and "error[E132]" in proc.stderr


def _datagram(src, dst, seq, fact, key=None, inc=1) -> bytes:
    return codec.encode(codec.Datagram("lab", src, inc, dst, 0, "data", seq, fact), key)


def test_intruders_are_dropped_and_counted_never_inserted(closed, fleets):
    fleet_dir, code = closed
    robots = ("r1", "r2", "r3", "r4")
    fleet = ZenohFleet(code, robots, fleet="lab", trust=str(fleet_dir))
    fleets.append(fleet)
    captured: list[bytes] = []
    fleet.start()
    watcher = Watcher(fleet)
    spy = watcher.session.declare_subscriber(keys.inbox("lab", "r2"),
                                             lambda s: captured.append(s.payload.to_bytes()))
    try:
        assert watcher.wait_quiescent(40.0)
        before = watcher.state("r2")
        assert before["robot"]["facts"] == ["!next(r2, r3)"]
        # the legitimate datagrams r2 received, captured before any forgery
        data = [c for c in captured if codec.decode(c).kind == "data"]
        assert data, "no datagram for r2 was seen on the wire"
        forged = ("token", (("r2"), 7))
        r3_key = read_key(fleet_dir / "keys" / "r3.key")
        put = lambda raw: watcher.session.put(keys.inbox("lab", "r2"), raw)
        put(_datagram("r1", "r2", 0, forged))                        # unsigned
        put(_datagram("r1", "r2", 1, forged, key=new_key()))         # signed by a stranger
        put(_datagram("r9", "r2", 0, forged, key=new_key()))         # not in the roster
        put(_datagram("r1", "r2", 2, forged, key=r3_key))            # r3 speaks for r1
        for raw in data:                                             # replayed as captured
            watcher.session.put(keys.inbox("lab", "r2"), raw)
        watcher.session.put(keys.inbox("lab", "r2"), b"\x00not json")
        time.sleep(1.0)
        after = watcher.state("r2")
    finally:
        spy.undeclare()
        watcher.close()
    assert after["robot"]["facts"] == before["robot"]["facts"]       # nothing inserted
    assert after["robot"]["firings"] == before["robot"]["firings"]
    rejected = after["rejected"]
    assert rejected.get("bad signature") == 3
    assert rejected.get("not in roster") == 1
    assert rejected.get("replayed", 0) >= len(data)
    assert rejected.get("malformed") == 1


def test_a_fleet_over_mutual_tls_ends_as_the_logical_fleet(closed, fleets):
    from tests.net.conftest import logical_facts
    fleet_dir, code = closed
    made = rmr("fleet", "certs", "lab", "--home", str(fleet_dir.parent))
    assert made.returncode == 0, made.stderr
    assert (fleet_dir / "tls" / "r3.pem").is_file() and (fleet_dir / "tls" / "ca.pem").is_file()
    fleet = ZenohFleet(code, ("r1", "r2", "r3", "r4"), fleet="lab", trust=str(fleet_dir),
                       tls=str(fleet_dir))
    fleets.append(fleet)
    assert fleet.endpoint.startswith("tls/")
    fleet.start()
    watcher = Watcher(fleet)
    try:
        assert watcher.wait_quiescent(40.0), fleet.log("r1")[-500:]
        facts = {r: sorted(watcher.state(r)["robot"]["facts"]) for r in fleet.robots}
    finally:
        watcher.close()
    assert facts == logical_facts(str(PROGRAM), 4)


def test_bad_names_endpoints_and_keys_are_coded_errors(closed, tmp_path):
    fleet_dir, code = closed
    cases = [
        (["--id", "r 1", "--fleet", "lab"], "E250"),                 # not a key-safe name
        (["--id", "r1", "--fleet", "lab/*"], "E250"),
        (["--id", "r1", "--fleet", "lab", "--connect", "localhost"], "E250"),
        (["--id", "r1", "--fleet", "lab", "--trust", str(fleet_dir),
          "--key", str(tmp_path / "missing.key")], "E134"),
    ]
    for args, expected in cases:
        proc = rmr("robot", str(code), *args)
        assert proc.returncode == 1, (args, proc.stderr)
        assert f"error[{expected}]" in proc.stderr, (args, proc.stderr)
        assert "Traceback" not in proc.stderr


def test_forged_liveliness_and_beats_change_no_membership(closed, fleets, tmp_path):
    """A closed fleet's membership is its robots' signed beats: tokens
    declared by an intruder, and forged or replayed beats, change nothing;
    a robot killed with -9 is still seen leaving within 2 s."""
    from rmr.net import beats
    fleet_dir, _ = closed
    source = ROOT / "tests/net/programs/membership.rmr"
    code = tmp_path / "m.rmrb"
    signed = subprocess.run([sys.executable, "-m", "rmr.cli.rmrc", "compile", str(source), "-o",
                             str(code), "-q", "--sign", str(fleet_dir / "owner.key")],
                            capture_output=True, text=True, cwd=ROOT)
    assert signed.returncode == 0, signed.stderr
    robots = ("r1", "r2", "r3", "r4")
    (tmp_path / "traces").mkdir()
    fleet = ZenohFleet(code, robots, fleet="lab", trust=str(fleet_dir),
                       trace_dir=tmp_path / "traces")
    fleets.append(fleet)
    fleet.start()
    watcher = Watcher(fleet)
    s = watcher.session
    captured: list[bytes] = []
    spy = s.declare_subscriber(keys.beat("lab", "r3"), lambda x: captured.append(x.payload.to_bytes()))
    try:
        assert watcher.wait_quiescent(40.0)
        time.sleep(0.5)                                   # a few of r3's beats captured
        before = watcher.state("r1")
        assert sorted(before["robot"]["facts"]) == ["alive(r1, r2)", "alive(r1, r3)",
                                                    "alive(r1, r4)", "job(r1, survey)"]
        assert captured
        # liveliness: a stranger joins, r3 "restarts" and "leaves"
        tokens = [s.liveliness().declare_token("rmr/lab/alive/r9/5"),
                  s.liveliness().declare_token(f"rmr/lab/alive/r3/{2**62}")]
        time.sleep(0.3)
        for t in tokens:
            t.undeclare()
        # beats: replayed as captured, r3's leaving beat signed by a stranger and by r2,
        # one of r3's own beats turned into a leaving one, and garbage
        now = int((time.time() - fleet.epoch) * 1000)
        put = lambda raw: s.put(keys.beat("lab", "r3"), raw)
        replay = list(captured)
        for raw in replay:
            put(raw)
        inc = beats.decode_beat(replay[-1]).inc
        put(beats.encode_beat("lab", "r3", inc, 10**9, now, True, new_key()))
        put(beats.encode_beat("lab", "r3", inc, 10**9, now, True,
                              read_key(fleet_dir / "keys" / "r2.key")))
        flipped = bytearray(replay[-1])
        flipped[3] |= beats.LEAVING
        put(bytes(flipped))
        put(b"RB\x01garbage")
        time.sleep(1.5)
        after = watcher.state("r1")
        assert sorted(after["robot"]["facts"]) == sorted(before["robot"]["facts"])
        assert after["robot"]["firings"] == before["robot"]["firings"]
        rejected = after["rejected"]
        assert rejected.get("bad signature", 0) >= 3
        # the captured beats: each too old (older than beats.FRESH_MS) or not newer
        assert rejected.get("replayed", 0) >= 1
        assert rejected.get("replayed", 0) + rejected.get("stale beat", 0) >= len(replay), \
            (rejected, len(replay))
        assert rejected.get("malformed", 0) >= 1
        # a real kill -9 is still seen, from the beats stopping
        killed_at = time.time() - fleet.epoch
        fleet.kill(fleet.procs["r3"])
        fleet.procs["r3"].wait(5)
        deadline = time.time() + 10
        left: list = []
        while time.time() < deadline and not left:
            left = [e for e in fleet.trace_events("r1")
                    if e["event"] == "left" and e.get("peer") == "r3"]
            time.sleep(0.1)
        assert left, "r1 never saw r3 leave"
        assert left[0]["wall"] - killed_at <= 2.0
        assert "covered(r1, survey, r3)" in watcher.state("r1")["robot"]["facts"]
    finally:
        spy.undeclare()
        watcher.close()


def test_a_closed_fleet_takes_turns_through_its_signed_scheduler(closed):
    from rmr.net import launcher
    fleet_dir, _ = closed
    code = compile_to(ROOT / "tests/net/programs/exclusive.rmr", fleet_dir.parent / "x.rmrb")
    result = launcher.run_fleet(code.read_bytes(), ("r1", "r2", "r3", "r4"),
                                trust=str(fleet_dir), limit_s=60)
    assert result.quiescent
    facts = {r.id: r.facts for r in result.result.robots}
    assert all(f"!served({r})" in facts[r] for r in ("r2", "r3", "r4"))
    assert result.rejected == {r: {} for r in ("r1", "r2", "r3", "r4")}   # all signed, all taken
    # one robot in the dock at a time: the moveto of each turn starts after the last ends
    turns = sorted((a["t"], r.id) for r in result.result.robots for a in r.actions
                   if a["action"].startswith("moveto("))
    assert len(turns) == 3
    assert all(b - a >= 0.999 for (a, _), (b, _) in zip(turns, turns[1:]))   # moveto: 1 s
