"""The logical fleet's event loop in C (rmr.vm._cvm.run_fleet), for the runs
where it gives exactly what Fleet.run's Python loop gives.

It serves a run when every robot has a C VM, nothing is traced, the radio
neither loses nor duplicates and its retransmission timeout is longer than
any round trip (so no retransmission ever happens). The C loop then keeps the event queue, the reliable links
and the network's random.Random (MT19937, drawn as `randint` draws) itself
and calls the VMs directly: the same events in the same order, the same
latencies, firings, facts and statistics. Actions are the logical fleet's:
`moveto` completes after the world's travel time (a table of
World.travel_ms over the areas, computed here), any other action is
recorded and never completes; the fleet turns the C loop's log of started
actions into its records and W200 warnings (Fleet._record_action). Time
assertions' timers are re-armed after every activation as Fleet._arm_timer
does, and run after everything else of their millisecond.

Whatever else the Python loop would do (a VM faults, a fact is sent outside
the fleet, a fleet-wide limit is passed) stops the C loop; the fleet is then rebuilt and run from the start in Python, which is
deterministic and reports it as always. Only the wall-clock limit (E211)
is reported from the C loop's counts.
"""

from __future__ import annotations

import time
from array import array

from rmr.vm import engine

DONE, BAIL, WALL = 0, 1, 2


def eligible(fleet) -> bool:
    """Whether the C loop gives exactly the Python loop's run for `fleet`."""
    config = fleet.config
    net = config.network
    program = fleet.program
    if not fleet.native_loop or fleet.trace is not None:
        return False
    if engine.engine_of(program) != "c" or not hasattr(engine._cvm()._cvm, "run_fleet"):
        return False
    if net.loss or net.duplication:
        return False
    lat = net.latency_ms
    # an ack is back after at most 2 (lat + lat // 2) ms; the timer must be later
    if net.initial_rto <= 2 * (lat + lat // 2) or lat >= 2**30:
        return False
    if config.until_ms is not None and not 0 <= config.until_ms < 2**62:
        return False
    caps = (fleet._firings_cap, config.limits.in_flight_per_link, fleet._in_flight_cap)
    if any(not 0 <= c < 2**63 for c in caps):
        return False
    if set(fleet.vms) != set(config.robots) or any(vm.fault for vm in fleet.vms.values()):
        return False
    if _neighbor(fleet) == -2:
        return False
    # the hosted actions are the logical fleet's (moveto), and the travel
    # table of the world's and the program's areas stays small
    if set(fleet.hosted) - {fleet._moveto}:
        return False
    if len(set(program.areas) | set(config.world.areas)) > 1000:
        return False
    return True


def _neighbor(fleet) -> int:
    """The predicate every robot gets `neighbor(self, other)` of at start, -1
    for none, -2 when its shape is not (robot, robot)."""
    if fleet.config.world.neighbors != "all":
        return -1
    pred = fleet.program.pred_by_name.get("neighbor")
    if pred is None:
        return -1
    return pred if tuple(fleet.program.types[pred]) == ("robot", "robot") else -2


def run(fleet) -> int:
    """Run `fleet` (freshly built, eligible) in the C loop. DONE or WALL (the
    wall-clock budget ran out): its state is where the run stopped (queue
    time, events, network statistics and random state, the VMs); BAIL: the
    Python loop must run it from a fresh start."""
    program = fleet.program
    robots = list(fleet.config.robots)
    words = [program.symbol(rid) for rid in robots]
    index = {rid: i for i, rid in enumerate(robots)}
    members = [index.get(s, -1) for s in program._strings]   # word -> robot (by name)
    rng = fleet.network.rng
    version, state, gauss = rng.getstate()
    config = fleet.config
    limits = config.limits
    until = -1 if config.until_ms is None else config.until_ms
    areas = list(dict.fromkeys([*program.areas, *config.world.areas]))
    column = {a: j for j, a in enumerate(areas)}
    travel = array("q", [config.world.travel_ms(start, goal)
                         for start in [None, *areas] for goal in areas])
    status, now, events, pending, sent, delivered, datagrams, acks, in_flight, state, log = \
        engine._cvm()._cvm.run_fleet(
            [fleet.vms[rid].native for rid in robots], words, members,
            [column.get(s, -1) for s in program._strings], travel.tobytes(), len(areas),
            bytes(1 if a else 0 for a in program.is_action), _neighbor(fleet),
            -1 if fleet._moveto is None else fleet._moveto,
            -1 if fleet._location is None else fleet._location,
            config.network.latency_ms, state, until, fleet._firings_cap,
            limits.in_flight_per_link, fleet._in_flight_cap,
            max(0.0, fleet._wall_deadline - time.monotonic()))
    if status == BAIL:
        return BAIL
    fleet.queue.now = now
    fleet.events = events
    fleet.native_pending = bool(pending)
    fleet.native_actions = [(robots[r], ms, pred, args) for r, ms, pred, args in log]
    stats = fleet.network.stats
    stats.sent, stats.delivered, stats.datagrams, stats.acks = sent, delivered, datagrams, acks
    fleet.network._in_flight = in_flight
    rng.setstate((version, state, gauss))
    return status
