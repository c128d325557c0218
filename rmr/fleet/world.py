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
import tomllib
from dataclasses import dataclass, field
from pathlib import Path


class WorldError(ValueError):
    pass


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
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise WorldError(f"cannot read world file {path}: {e.strerror}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise WorldError(f"{path}: not a valid TOML world file: {e}") from None
    return world_from_dict(data, str(path))


def world_from_dict(data: dict, source: str) -> World:
    unknown = set(data) - {"areas", "motion", "sensing"}
    if unknown:
        raise WorldError(f"{source}: unknown world section(s): {', '.join(sorted(unknown))}")
    areas: dict[str, Area] = {}
    for name, spec in (data.get("areas") or {}).items():
        if isinstance(spec, dict):
            x, y = spec.get("x"), spec.get("y")
            if (x is None) != (y is None) or not all(
                    v is None or isinstance(v, (int, float)) for v in (x, y)):
                raise WorldError(f"{source}: area {name}: give both x and y as numbers")
            areas[name] = Area(name, None if x is None else float(x),
                               None if y is None else float(y))
        else:
            areas[name] = Area(name)
    motion = data.get("motion") or {}
    sensing = data.get("sensing") or {}
    speed = float(motion.get("speed", 0.5))
    seconds = float(motion.get("moveto_seconds", 1.0))
    if speed <= 0 or seconds < 0:
        raise WorldError(f"{source}: motion.speed must be positive and moveto_seconds >= 0")
    neighbors = sensing.get("neighbors", "none")
    if neighbors not in ("none", "all"):
        raise WorldError(f"{source}: sensing.neighbors is \"none\" or \"all\"")
    return World(areas=areas, open_areas=not areas, speed=speed, moveto_seconds=seconds,
                 neighbors=neighbors, source=source)
