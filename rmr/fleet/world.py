"""The logical world: named areas and how long moving between them takes.

A world file is small TOML:

    [areas]                      # every area a program may name
    s      = { x = 0.0, y = 0.0 }
    middle = { x = 1.0, y = 1.0 }
    t      = { x = 2.0, y = 0.0 }

    [motion]
    speed = 0.5                  # metres per second
    moveto_seconds = 1.0         # when a robot's current area is unknown

    [sensing]
    neighbors = "none"           # "all": every robot senses every other one

Without a world file every area the program names exists and `moveto` takes
`moveto_seconds` (1 s), so the thesis samples run as printed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path


class WorldError(ValueError):
    """A world that cannot be used; `diagnostics` locate every problem."""

    def __init__(self, diagnostics: list) -> None:
        self.diagnostics = list(diagnostics)
        super().__init__("\n".join(f"{d.span}: error[{d.code}]: {d.message}"
                                   for d in self.diagnostics))


@dataclass(frozen=True, slots=True)
class Area:
    name: str
    x: float | None = None
    y: float | None = None


@dataclass(frozen=True)
class World:
    areas: dict[str, Area] = field(default_factory=dict)
    open_areas: bool = True          # the default world: any area name exists
    speed: float = 0.5
    moveto_seconds: float = 1.0
    neighbors: str = "none"
    source: str = "<default world>"

    def has_area(self, name: str) -> bool:
        return self.open_areas or name in self.areas

    def travel_ms(self, start: str | None, goal: str) -> int:
        """Virtual milliseconds for a moveto from `start` (None: unknown) to `goal`."""
        a, b = self.areas.get(start) if start else None, self.areas.get(goal)
        if a is None or b is None or a.x is None or b.x is None:
            return max(1, round(self.moveto_seconds * 1000))
        dist = math.hypot(b.x - a.x, (b.y or 0.0) - (a.y or 0.0))
        return max(1, round(dist / self.speed * 1000))


DEFAULT_WORLD = World()


def load_world(path: str | Path) -> World:
    """A world file, every field checked against `schema.WORLD` (E300-E305)."""
    from rmr.fleet.schema import WORLD, check_file, read_text
    text, problem = read_text(str(path))
    if problem is not None:
        raise WorldError([problem])
    checked = check_file(text, str(path), WORLD)
    if not checked.ok:
        raise WorldError(checked.diagnostics)
    return world_from_values(checked.values, str(path))


def world_from_dict(data: dict, source: str, text: str = "") -> World:
    """A world from already parsed TOML (`text`, when given, locates keys)."""
    from rmr.fleet.schema import WORLD, Checked, KeyLines, check_table
    out = Checked()
    values = check_table(data, WORLD, KeyLines(text), source, out)
    if not out.ok:
        raise WorldError(out.diagnostics)
    return world_from_values(values, source)


def world_from_values(values: dict, source: str) -> World:
    """A world from values that passed `schema.WORLD`."""
    areas: dict[str, Area] = {}
    for name, spec in values.get("areas", {}).items():
        areas[name] = Area(name, spec.get("x"), spec.get("y"))   # both or neither
    motion = values.get("motion", {})
    sensing = values.get("sensing", {})
    return World(areas=areas, open_areas=not areas, speed=motion.get("speed", 0.5),
                 moveto_seconds=motion.get("moveto_seconds", 1.0),
                 neighbors=sensing.get("neighbors", "none"), source=source)
