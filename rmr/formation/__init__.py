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

and drivers that are not robot code:

    rounds.py       a message network (synchronous or asynchronous, FIFO
                    links) that runs robot protocols and counts messages
    run.py          a kinematic formation run (discs, no pymunk) and its
                    referee: success, time, errors, separation, distance,
                    messages
    experiments.py  the chapter-4 sweeps behind `rmr experiment NAME`
                    (worker processes, CSV, matplotlib PNG)

Robot code (the first five modules) sees only its own position, the
positions of robots within sensing range and the messages it receives; it is
deterministic given its inputs and seeds. The drivers hold the global view
and use it only to deliver messages, schedule robots and judge results.

May import: the Python standard library and numpy (rich for the progress
bar in experiments.py). Nothing from the rest of rmr, so that the simulator
and the VM can wrap these modules as native actions without an import cycle.
scipy (the assignment bound in run.py, the tests) and matplotlib
(experiments.py) are optional and imported only where used.
"""
