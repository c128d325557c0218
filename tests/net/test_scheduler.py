"""The scheduler service of Zenoh fleets (rmr/net/scheduler.py): earliest
deadline first, one holder per area, and a leader that dies is replaced
by the next live robot, which rebuilds the grants from what the robots
republish. In-process laws first, then kill -9 of a real leader process."""

from __future__ import annotations

import signal
import time

from hypothesis import given, settings, strategies as st

from rmr.net.launcher import Watcher, ZenohFleet
from rmr.net.scheduler import GATHER_MS, SEND_MS, Scheduler
from tests.net.conftest import ROOT, compile_to

ROBOTS = ("r1", "r2", "r3", "r4")


class Bus:
    """Every robot's scheduler on one in-order broadcast; dead robots are silent."""

    def __init__(self, robots=ROBOTS) -> None:
        self.now = 0
        self.alive = set(robots)
        self.queue: list[tuple[str, bytes]] = []
        self.s = {r: Scheduler("f", r, robots, 1, (lambda raw, r=r: self.queue.append((r, raw))))
                  for r in robots}
        for r in robots:
            self.s[r].membership(0, self.alive)

    def run(self, ms: int, step: int = 50) -> None:
        end = self.now + ms
        while self.now < end:
            self.now += step
            for r in sorted(self.alive):
                self.s[r].tick(self.now)
            self.flush()

    def flush(self) -> None:
        while self.queue:
            src, raw = self.queue.pop(0)
            if src in self.alive:
                for r in sorted(self.alive):
                    if r != src:
                        self.s[r].on_message(self.now, raw)

    def kill(self, rid: str) -> None:
        self.alive.discard(rid)
        for r in self.alive:
            self.s[r].membership(self.now, self.alive)

    def holders(self, area: str) -> list[str]:
        return [r for r in sorted(self.alive) if area in self.s[r].mine.holds]

    def take_grants(self) -> list[str]:
        out = []
        for r in sorted(self.alive):
            out += [r for _ in self.s[r].granted]
            self.s[r].granted.clear()
        return out


def test_grants_go_earliest_deadline_first_one_at_a_time():
    bus = Bus()
    bus.run(GATHER_MS + 100)
    bus.s["r2"].claim(bus.now, "dock", 20000)           # a free area: granted at once
    bus.run(100)
    assert bus.holders("dock") == ["r2"]
    bus.s["r1"].claim(bus.now, "dock", None)            # no deadline: after the others
    bus.s["r3"].claim(bus.now, "dock", 9000)
    bus.s["r4"].claim(bus.now, "dock", 5000)
    bus.run(300)
    order = []
    for _ in range(4):
        bus.run(300)
        assert len(bus.holders("dock")) == 1
        (holder,) = bus.holders("dock")
        order.append(holder)
        bus.s[holder].release(bus.now, "dock")
        bus.flush()
    assert order == ["r2", "r4", "r3", "r1"]


def test_a_new_leader_keeps_the_holder_and_grants_nothing_while_it_gathers():
    bus = Bus()
    bus.run(GATHER_MS + 100)
    bus.s["r2"].claim(bus.now, "dock", 1000)
    bus.run(200)
    assert bus.holders("dock") == ["r2"] and bus.s["r1"].grants == {"dock": "r2"}
    bus.s["r3"].claim(bus.now, "dock", 500)               # earlier deadline, but r2 holds it
    bus.run(200)
    bus.kill("r1")                                        # the leader dies
    assert bus.s["r2"].leader == bus.s["r3"].leader == "r2"
    bus.run(SEND_MS + 50)
    assert bus.s["r2"].grants == {"dock": "r2"}           # rebuilt from r2's own hold
    bus.s["r2"].release(bus.now, "dock")
    bus.flush()
    bus.run(100)
    assert bus.holders("dock") == []                      # still gathering: nothing new
    bus.run(GATHER_MS)
    assert bus.holders("dock") == ["r3"]


def test_grants_from_a_robot_that_is_not_the_leader_are_ignored():
    bus = Bus()
    bus.run(GATHER_MS + 100)
    bus.s["r3"].claim(bus.now, "dock", 1000)
    forged = Scheduler("f", "r4", ROBOTS, 9, bus.s["r3"].on_message.__self__.publish_raw)
    bus.queue.clear()
    forged.grants = {"dock": "r3"}
    forged._send(bus.now, {"k": "grant", "grants": [["dock", "r3"]]})
    src, raw = bus.queue.pop()
    bus.s["r3"].on_message(bus.now, raw)
    assert bus.s["r3"].mine.holds == set()                # r4 is not the leader


ops = st.lists(st.one_of(
    st.tuples(st.just("claim"), st.sampled_from(ROBOTS), st.sampled_from(("a", "b")),
              st.one_of(st.none(), st.integers(0, 5000))),
    st.tuples(st.just("release"), st.sampled_from(ROBOTS), st.sampled_from(("a", "b"))),
    st.tuples(st.just("kill"), st.sampled_from(ROBOTS)),
    st.tuples(st.just("run"), st.integers(10, 1500))), max_size=40)


@settings(max_examples=60, deadline=None)
@given(ops)
def test_an_area_never_has_two_holders_whatever_dies(program):
    bus = Bus()
    for op in program:
        if op[0] == "claim" and op[1] in bus.alive:
            bus.s[op[1]].claim(bus.now, op[2], op[3])
        elif op[0] == "release" and op[1] in bus.alive:
            bus.s[op[1]].release(bus.now, op[2])
        elif op[0] == "kill" and len(bus.alive) > 1:
            bus.kill(op[1])
        elif op[0] == "run":
            bus.run(op[1])
        bus.flush()
        for area in ("a", "b"):
            assert len(bus.holders(area)) <= 1, (area, bus.holders(area))
    # and every claim of a live robot is granted in the end, once holders let go
    for _ in range(8):
        bus.run(GATHER_MS + SEND_MS)
        for r in sorted(bus.alive):
            for area in sorted(bus.s[r].mine.holds):
                bus.s[r].release(bus.now, area)
        bus.flush()
    assert all(not bus.s[r].mine.claims for r in bus.alive)


# ---------------------------------------------------------------- kill -9 of the leader process

def test_a_killed_scheduler_leader_is_replaced_within_two_seconds_and_the_run_completes(
        tmp_path, fleets):
    program = compile_to(ROOT / "tests/net/programs/exclusive.rmr", tmp_path / "x.rmrb")
    fleet = ZenohFleet(program, ROBOTS, fleet="failover", trace_dir=tmp_path)
    fleets.append(fleet)
    fleet.start()
    watcher = Watcher(fleet)

    def events(rid, kind):
        return [e for e in fleet.trace_events(rid) if e["event"] == kind]
    try:
        def r1_leads_and_granted():          # as far as the traces written so far tell
            return any(events(r, "granted") for r in ROBOTS[1:]) and all(
                events(r, "leader") and events(r, "leader")[-1]["leader"] == "r1"
                for r in ROBOTS[1:])
        deadline = time.time() + 40
        while time.time() < deadline and not r1_leads_and_granted():
            time.sleep(0.05)
        assert r1_leads_and_granted()
        killed_at = time.time() - fleet.epoch
        fleet.kill(fleet.procs["r1"])                     # kill -9 of the leader
        fleet.procs["r1"].wait(5)
        deadline = time.time() + 30
        served = {}
        while time.time() < deadline and len(served) < 3:
            for r in ROBOTS[1:]:
                if r not in served and f"!served({r})" in watcher.state(r)["robot"]["facts"]:
                    served[r] = True
            time.sleep(0.2)
        assert len(served) == 3, "the run did not complete after the leader died"
    finally:
        watcher.close()
    fleet.stop()                                          # the robots write their traces out
    for r in ROBOTS[1:]:
        took_over = [e for e in events(r, "leader") if e["leader"] == "r2"]
        assert took_over, f"{r} never saw r2 lead"
        assert took_over[0]["wall"] - killed_at <= 2.0
    # one robot in the dock at a time: grant-to-release intervals never overlap
    spans = []
    for r in ROBOTS[1:]:
        (granted,) = events(r, "granted")
        (released,) = events(r, "released")
        spans.append((granted["wall"], released["wall"], r))
    spans.sort()
    for (_, end, a), (start, _, b) in zip(spans, spans[1:]):
        assert end <= start, f"{a} and {b} held the dock together"


def test_in_a_closed_fleet_forged_and_replayed_grants_are_dropped_and_counted():
    from rmr.net.auth import new_key
    keys_ = {r: new_key() for r in ROBOTS}
    pubs = {r: k.public_key() for r, k in keys_.items()}
    out: dict[str, list[bytes]] = {r: [] for r in ROBOTS}
    s = {r: Scheduler("f", r, ROBOTS, 1, out[r].append, key=keys_[r], public_keys=pubs)
         for r in ROBOTS}
    for r in ROBOTS:
        s[r].membership(0, set(ROBOTS))
        s[r].tick(0)
    s["r3"].claim(10, "dock", 1000)
    leader_msgs = []
    forger = Scheduler("f", "r1", ROBOTS, 7, leader_msgs.append, key=new_key())  # not r1's key
    forger.grants = {"dock": "r3"}
    forger.leading_since = forger.started_ms = -10 ** 6
    forger._decide(20)
    grant = next(m for m in leader_msgs if b'"grant"' in m)
    s["r3"].on_message(30, grant)                        # signed by a stranger as r1
    s["r3"].on_message(30, grant.replace(b',"sig":"', b',"x":"'))       # unsigned
    s["r3"].on_message(30, b"\xff not json")
    assert s["r3"].mine.holds == set()
    assert s["r3"].rejected == {"bad signature": 2, "malformed": 1}
    # the real leader's grant is taken once; replayed, it is counted
    for r in ROBOTS:
        for raw in list(out[r]):
            s["r1"].on_message(700, raw)
    real = [m for m in out["r1"] if b'"grant"' in m and b'"r3"' in m][-1]
    s["r3"].on_message(710, real)
    assert s["r3"].mine.holds == {"dock"} and s["r3"].granted == ["dock"]
    s["r3"].on_message(720, real)
    assert s["r3"].rejected.get("replayed") == 1


def test_the_scheduler_actions_do_not_take_everyday_words():
    """A stdlib action's name is an error (E043) in a program that does not
    include its module, so fleet.rmr's actions are `claim_area` and
    `release_area`: a program of its own `claim` facts still checks."""
    from rmr.typecheck import check_source
    program = check_source("start(r1). free(r3).\nstart(A) -o claim(r3, A), release(r3, A).\n"
                           "claim(B, A), free(B) -o !winner(B, A).\n", "t.rmr")
    assert not [d for d in program.diagnostics if d.is_error]
    used = check_source("job(r1, a).\njob(R, A) -o claim_area(R, A).\n", "t.rmr")
    assert [d.code for d in used.diagnostics if d.is_error] == ["E043"]
