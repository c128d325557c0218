"""Fully distributed uniform circle formation (thesis chapter 4).

The package is the thesis' pipeline, one module per algorithm, in the order a
robot runs them:

    network.py      Algorithm 1   Gabriel neighbours within the active range
    hull.py         Algorithm 2   convex hull by exchanging and merging local
                                  hulls (Graham scan), and the all-robots
                                  relay (AR) baseline of Fig. 4.4(b)
    cardinality.py  Algorithm 3   Flajolet-Martin bitmaps merged by OR;
                                  Theorem 4.3.1
    consensus.py    Algorithm 4   centre and radius of the common circle;
                                  exact count by echo on the network
    circle.py       Algorithms 5, 6   move to the circle (clockwise fallback),
                                  uniform transformation

and, for the physical host (rmr/sim/natives.py), the robot code as natives:

    link.py         reliable FIFO links (per-link sequence numbers, acks,
                    retransmission) over the lossy broadcast radio
    agreement.py    echo waves with a knowledge digest: termination of
                    Algorithm 2 and the exact count
    shapes.py       slots of line / rectangle / triangle / rhombus and the
                    least-distance assignment (§3.5.3, Fig. 3.13)
    actions.py      the natives form_line, form_shape, form_circle

and drivers that are not robot code:

    rounds.py       a message network (synchronous or asynchronous, FIFO
                    links) that runs robot protocols and counts messages
    run.py          a kinematic formation run (discs, no pymunk) and its
                    referee: success, time, errors, separation, distance,
                    messages
    experiments.py  the chapter-4 sweeps behind `rmr experiment NAME`
                    (worker processes, CSV, matplotlib PNG)
    scenes.py       formation plans as RMR programs, run through the one
                    physical host (rmr.sim.scene, as `rmr run --world`); the
                    referee that watches it
    demo.py         the uniform circle sample on the physical host

Robot code (the first five modules) sees only its own position, the
positions of robots within sensing range and the messages it receives; it is
deterministic given its inputs and seeds. The drivers hold the global view
and use it only to deliver messages, schedule robots and judge results.

May import: the Python standard library and numpy (rich for the progress
bar in experiments.py). The algorithm modules import nothing from the rest of
rmr; actions.py, scenes.py and demo.py (the adapters) import rmr.sim, and
rmr.sim never imports this package: actions.py is named in the `rmr.natives`
entry-point group (pyproject.toml), which `rmr.sim.natives.load_natives` loads.
scipy (the assignment bound in run.py, the tests) and matplotlib
(experiments.py) are optional and imported only where used.
"""
