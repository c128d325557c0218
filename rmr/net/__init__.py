"""Robots as processes on a real transport (Zenoh), and closed fleets.

One robot is one process (`rmr robot`, robot.py): its VM on the wall clock,
its facts to and from the other robots over Zenoh under the logical fleet's
own reliable protocol (rmr/fleet/network.py runs end to end on top of
Zenoh, so a dropped link, a restarted router or a slow peer loses and
duplicates nothing). `rmr run --transport zenoh` (launcher.py) starts a
fleet of such processes and reports as the logical fleet does.

    keys.py      the key-expression layout, defined once
    clock.py     the wall-clock event queue (EventQueue's interface)
    codec.py     fact messages on the wire: binary, typed values, signed
    auth.py      fleet keys, the owner-signed roster, bytecode signatures
    session.py   Zenoh session configuration (peer/client/router)
    robot.py     one robot process; membership from Zenoh liveliness
    beats.py     a closed fleet's membership: signed heartbeats
    scheduler.py exclusive areas: the deadline scheduler, leader failover
    drivers.py   action drivers: logical (fixed delay) and the bridge
    launcher.py  N robot processes + a router, quiescence, the result

Layer: above rmr/fleet (it imports vm, fleet, codegen); nothing below
imports it.
"""
