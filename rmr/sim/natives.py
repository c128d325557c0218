"""Native robot code for stdlib actions on the physical host.

A native action is the firmware side of an action a program starts
(`form_line`, `form_shape`, `form_circle`, ...; the physical host drives
`moveto` itself, for the whole fleet at once). It runs on one
robot and sees only that robot's own sensing and radio, through `RobotIO`;
never the world. The physical host (rmr/sim/host.py):

* creates one instance per started action with `NATIVES[name](args, env)`;
* calls `tick(io)` at the robot's control rate with a fresh `RobotIO`;
* delivers radio messages whose payload a native sent back to the same
  robot's running native of the same name (`io.inbox`), and puts what it
  queues in `io.outbox` on the radio with its stated size;
* drives the robot each tick from what the native set: `io.goal` (planned
  path + field-of-view avoidance, as `moveto`), or `io.velocity` (v, omega)
  under the same body guard as `moveto` (motion.Navigator's avoidance: no
  forward or backward motion into a sensed robot or obstacle, whatever the
  native asked), or neither (stand still);
* turns a native's exception (at creation or in `tick`) into a failure of
  its action with code E405 and the exception's text, in one place
  (`native_fault`);
* completes the action when `tick` returns DONE (the VM then inserts what
  the action `ensures`) and fails it on FAILED (recorded, with `io.reason`).

Invariant: a native keeps its state in its own instance; two robots never
share an object, so whatever they agree on they agreed on by radio.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Protocol

RUNNING, DONE, FAILED = "running", "done", "failed"


@dataclass(frozen=True)
class NativeEnv:
    """What a robot knows about itself before it moves (its profile, its
    settings), never about the others."""
    robot: str                      # this robot's id, e.g. "r3"
    index: int                      # its index in the fleet, 0-based
    radius: float                   # m
    max_speed: float                # m/s
    control_rate: float             # Hz
    comm_range: float               # m, the radio's range
    sensing_range: float            # m
    seed: int                       # this robot's own seed
    options: dict = field(default_factory=dict)   # per-action settings from the scenario
    # the map the robot carries (as `moveto` plans on the grid): distance
    # from a point to the nearest arena wall or static obstacle; static
    # geometry known before the run, never the robots' state. None: no map
    map_clearance: Callable[[float, float], float] | None = None
    map_bounds: tuple[float, float, float, float] | None = None   # x0, y0, x1, y1 of the arena


@dataclass
class RobotIO:
    time: float                                   # s, the robot's clock
    pose: tuple[float, float, float]              # own sensed x, y, theta (noisy)
    neighbours: list[tuple[str, float, float]]    # sensed robots: id, x, y (arena frame)
    obstacles: list[tuple[float, float]]          # nearest obstacle points, arena frame
    inbox: list[tuple[str, Any]] = field(default_factory=list)    # (sender id, payload)
    outbox: list[tuple[str | None, Any, int]] = field(default_factory=list)
    goal: tuple[float, float] | None = None       # drive there (planning + avoidance)
    velocity: tuple[float, float] | None = None   # or (v m/s, omega rad/s) directly
    reason: str = ""                              # why, when tick returns FAILED

    def send(self, dst: str | None, payload: Any, size: int) -> None:
        """Queue a radio message; dst None broadcasts to every robot in range."""
        self.outbox.append((dst, payload, size))


class NativeAction(Protocol):
    def tick(self, io: RobotIO) -> str: ...       # RUNNING, DONE or FAILED


NativeFactory = Callable[[tuple, NativeEnv], NativeAction]

# action name -> factory; filled by the modules that implement natives
NATIVES: dict[str, NativeFactory] = {}


NATIVE_FAULT = "E405"


def native_fault(name: str, error: BaseException) -> str:
    """The reason a native's action fails with when the native raised."""
    return f"{NATIVE_FAULT}: native {name} raised {type(error).__name__}: {error}"


def native(name: str) -> Callable[[NativeFactory], NativeFactory]:
    """Register the native implementation of action `name`."""
    def register(factory: NativeFactory) -> NativeFactory:
        NATIVES[name] = factory
        return factory
    return register


NATIVE_PROVIDERS = "rmr.natives"      # entry-point group of the packages that provide natives


def load_natives() -> dict[str, NativeFactory]:
    """Every registered native. Providers register themselves with `native`
    when imported; the host does not import them (a lower layer never imports
    a higher one): they are named in the `rmr.natives` entry-point group of
    their package's metadata (pyproject.toml: rmr.formation.actions gives
    form_line, form_shape, form_circle), which this loads once."""
    global _providers_loaded
    if not _providers_loaded:
        from importlib.metadata import entry_points
        for ep in entry_points(group=NATIVE_PROVIDERS):
            ep.load()
        _providers_loaded = True
    return NATIVES


_providers_loaded = False


class Outcomes:
    """Actions the robot-side parts (moveto, the natives) finished, for the
    host to complete or fail in the robot's VM: (robot, pred, args, None)
    for done, (..., reason) for failed, in the order they happened."""

    def __init__(self) -> None:
        self.items: list[tuple[int, int, tuple, str | None]] = []

    def done(self, i: int, pred: int, args: tuple) -> None:
        self.items.append((i, pred, args, None))

    def fail(self, i: int, pred: int, args: tuple, reason: str) -> None:
        self.items.append((i, pred, args, reason))

    def take(self) -> list[tuple[int, int, tuple, str | None]]:
        out, self.items = self.items, []
        return out
