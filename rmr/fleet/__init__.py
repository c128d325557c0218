"""The logical fleet: N VMs on one virtual clock, a lossy radio with reliable
fact delivery, a logical world and the simulated stdlib actions.

    events.py   the discrete-event queue (integer ms, deterministic ties)
    network.py  datagrams with seeded latency/loss/duplication; sequence
                numbers, acks, retransmission, de-duplication
    world.py    named areas from a TOML world file; moveto travel times
    fleet.py    Fleet: per-event VM activation, action hosting, timers, results

May import: rmr.vm. Used by rmr.cli.run_cmd and the demo.
"""
