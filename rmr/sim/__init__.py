"""The physical fleet simulation: a second host for the robot VM.

Owns: scenario files (`scenario`), the pymunk world with differential-drive
robots, sensing and contact counting (`world`), the radio message pool of
thesis §3.5.1 (`radio`), grid A* path planning of §3.4.4 (`planning`),
field-of-view collision avoidance of §3.4.5 (`avoidance`), path following
and the simulation loop (`motion`), the distributed deadline scheduler of
§3.4.3 (`scheduler`), the corridor demo of Fig. 3.1/3.10 (`corridor`) and
the replay viewer (`replay`). docs/simulation.md describes them.

The physical host (`host`) runs robot VMs on all of it: it subclasses the
logical fleet (`rmr.fleet.fleet.Fleet`), turns sensor readings into facts
(`neighbor(R, N)`, `position(R, X, Y)`, ...), runs actions as natives
(`natives`), carries facts over the radio under the fleet's reliable
protocol, and gates exclusive areas by the scheduler.

May import: the standard library, numpy, pymunk, `rmr.diagnostics`,
`rmr.parser.ast.Span` and `rmr.profiles` (robot profiles); `host` also
`rmr.fleet` (and through it `rmr.vm`). Natives are registered by their
providers (`natives.load_natives` loads the `rmr.natives` entry points, e.g.
rmr.formation.actions): sim never imports formation. The other modules do
not import the VM or the fleet.

Units: metres, seconds, radians; headings are counter-clockwise from +x
(the thesis' clockwise-from-y convention is converted at the fact boundary).
"""
