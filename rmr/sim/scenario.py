"""Scenario files: the world a fleet runs in.

A scenario is a TOML file::

    seed = 1
    [arena]      width, height (m), grid (N of the planning grid, default 30)
    [[obstacle]] rect = [x0, y0, x1, y1]  or  polygon = [[x, y], ...]
    [areas.NAME] rect = [...] | polygon = [...] | center = [x, y], radius = r
    [robots]     profile, count, placement = "explicit" | "grid" | "random",
                 positions = [[x, y, theta], ...] (explicit),
                 region = [x0, y0, x1, y1] or area = "NAME" (grid, random),
                 spacing (grid), radius / max_speed / max_turn_rate /
                 control_rate (override the profile)
    [sensing]    range, position_noise, heading_noise, neighbor_noise,
                 position_bias_x, position_bias_y (a constant localization error)
    [radio]      range, loss, bandwidth (bytes/s), latency (s)
    [actions.NAME]  settings for the native of action NAME (any keys)

`load_scenario(path)` returns a `Scenario` or raises `ScenarioError`
carrying every diagnostic of the file (codes E300-E309).
"""

from __future__ import annotations

import math
import random
import re
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from rmr.diagnostics import Diagnostic
from rmr.fleet.schema import (MAX_SEED, Field, Int, Invalid, Number, Text, TomlError,
                              parse_toml)
from rmr.parser.ast import Span

# ---------------------------------------------------------------- geometry

Point = tuple[float, float]


@dataclass(frozen=True, slots=True)
class Polygon:
    """A simple polygon, vertices counter-clockwise."""
    vertices: tuple[Point, ...]

    @staticmethod
    def rect(x0: float, y0: float, x1: float, y1: float) -> "Polygon":
        return Polygon(((x0, y0), (x1, y0), (x1, y1), (x0, y1)))

    def contains(self, x: float, y: float) -> bool:
        inside = False
        vs = self.vertices
        j = len(vs) - 1
        for i in range(len(vs)):
            (xi, yi), (xj, yj) = vs[i], vs[j]
            if (yi > y) != (yj > y) and x < (xj - xi) * (y - yi) / (yj - yi) + xi:
                inside = not inside
            j = i
        return inside

    def distance(self, x: float, y: float) -> float:
        """Distance from (x, y) to the polygon: 0 inside."""
        if self.contains(x, y):
            return 0.0
        return min(_segment_distance(x, y, a, b) for a, b in self.edges())

    def edges(self):
        vs = self.vertices
        return [(vs[i], vs[(i + 1) % len(vs)]) for i in range(len(vs))]

    def bounds(self) -> tuple[float, float, float, float]:
        xs = [v[0] for v in self.vertices]
        ys = [v[1] for v in self.vertices]
        return min(xs), min(ys), max(xs), max(ys)

    def centroid(self) -> Point:
        xs = [v[0] for v in self.vertices]
        ys = [v[1] for v in self.vertices]
        return sum(xs) / len(xs), sum(ys) / len(ys)


def _segment_distance(x: float, y: float, a: Point, b: Point) -> float:
    ax, ay = a
    bx, by = b
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    t = 0.0 if length2 == 0 else max(0.0, min(1.0, ((x - ax) * dx + (y - ay) * dy) / length2))
    return math.hypot(x - (ax + t * dx), y - (ay + t * dy))


def _signed_area(vs) -> float:
    return 0.5 * sum(vs[i][0] * vs[(i + 1) % len(vs)][1] - vs[(i + 1) % len(vs)][0] * vs[i][1]
                     for i in range(len(vs)))


@dataclass(frozen=True, slots=True)
class Area:
    """A named region; `area` values of a program name these."""
    name: str
    polygon: Polygon | None = None
    center: Point | None = None
    radius: float = 0.0
    exclusive: bool = False      # one robot at a time, granted by the deadline scheduler

    def contains(self, x: float, y: float) -> bool:
        if self.polygon is not None:
            return self.polygon.contains(x, y)
        cx, cy = self.center
        return math.hypot(x - cx, y - cy) <= self.radius

    def anchor(self) -> Point:
        """The point a robot sent to this area drives to."""
        return self.center if self.polygon is None else self.polygon.centroid()

    def bounds(self) -> tuple[float, float, float, float]:
        if self.polygon is not None:
            return self.polygon.bounds()
        cx, cy = self.center
        return cx - self.radius, cy - self.radius, cx + self.radius, cy + self.radius

    def distance(self, x: float, y: float) -> float:
        """Distance from (x, y) to the area: 0 inside."""
        if self.polygon is not None:
            return self.polygon.distance(x, y)
        cx, cy = self.center
        return max(0.0, math.hypot(x - cx, y - cy) - self.radius)


# ---------------------------------------------------------------- bodies

@dataclass(frozen=True, slots=True)
class RobotBody:
    """What the simulation needs of a robot profile."""
    profile: str
    radius: float            # m, the smallest circle wrapping the robot
    max_speed: float         # m/s, of each wheel
    max_turn_rate: float     # rad/s, turning in place at full wheel speed
    control_rate: float      # Hz, how often the controller (the VM) runs
    sensing_range: float     # m
    comm_range: float        # m
    bandwidth: float = 31250.0   # bytes/s


# Wheelbase as a share of the radius, for profiles that do not give a turn
# rate: a differential drive turns in place at 2 v_max / wheelbase.
WHEELBASE_PER_RADIUS = 1.4
SENSING_RANGE = 0.5          # m, assumed: no profile states one


def _body(profile: str, radius: float, max_speed: float, control_rate: float,
          comm_range: float, bandwidth: float) -> RobotBody:
    return RobotBody(profile, radius, max_speed,
                     2 * max_speed / (WHEELBASE_PER_RADIUS * radius), control_rate,
                     SENSING_RANGE, comm_range, bandwidth)


# The thesis' PiBot (§3.5.2): 7 cm radius, 1/60 s control period; the rest as
# robots/pibot.toml assumes it. Used when rmr.profiles cannot be imported.
PIBOT = _body("pibot", 0.07, 0.30, 60.0, 10.0, 250000 / 8)


def robot_body(profile: str) -> RobotBody | None:
    """The body of a named robot profile (robots/*.toml via rmr.profiles);
    None when there is no such profile."""
    try:
        from rmr import profiles
    except ImportError:
        return PIBOT if profile == "pibot" else None
    try:
        p = profiles.load(profile)
    except Exception:
        return None
    return _body(p.name, p.radius_m, p.max_speed_m_s, p.control_rate_hz, p.radio_range_m,
                 p.radio_bandwidth_bit_s / 8)


# ---------------------------------------------------------------- scenario

@dataclass(frozen=True, slots=True)
class Pose:
    x: float
    y: float
    theta: float = 0.0


@dataclass(frozen=True, slots=True)
class Sensing:
    range: float
    position_noise: float = 0.0   # std of the localization error, m
    heading_noise: float = 0.0    # std, rad
    neighbor_noise: float = 0.0   # std of each relative-position coordinate, m
    # a constant error of the localization (a miscalibrated beacon): what the
    # robot senses is its true position plus this, on top of the noise
    position_bias_x: float = 0.0  # m
    position_bias_y: float = 0.0  # m


@dataclass(frozen=True, slots=True)
class Radio:
    range: float
    loss: float = 0.0             # probability a message is lost
    bandwidth: float = 31250.0    # bytes/s a robot can send (802.15.4: 250 kbit/s)
    latency: float = 0.005        # s, from the end of transmission to delivery


@dataclass(frozen=True, slots=True)
class Scenario:
    name: str
    width: float
    height: float
    grid: int
    obstacles: tuple[Polygon, ...]
    areas: dict[str, Area]
    body: RobotBody
    initial_poses: tuple[Pose, ...]
    sensing: Sensing
    radio: Radio
    seed: int
    file: str = "<scenario>"
    # how the robots were placed, to place another number of them (--robots):
    # ("explicit" | "grid" | "random", region, area name or None, grid spacing)
    placement: tuple = ("explicit", None, None, None)
    # [actions.NAME] tables: settings handed to the native of action NAME
    actions: dict = field(default_factory=dict)

    @property
    def count(self) -> int:
        return len(self.initial_poses)

    @property
    def active_range(self) -> float:
        """R_a of thesis §4.2.1: min(communication, sensing) range."""
        return min(self.radio.range, self.sensing.range)

    def clearance(self, x: float, y: float) -> float:
        """Distance from (x, y) to the nearest obstacle or arena wall."""
        d = min(x, y, self.width - x, self.height - y)
        for ob in self.obstacles:
            d = min(d, ob.distance(x, y))
        return d


class ScenarioError(Exception):
    def __init__(self, diagnostics: list[Diagnostic]):
        self.diagnostics = diagnostics
        super().__init__("\n".join(f"{d.span}: error[{d.code}]: {d.message}" for d in diagnostics))


_TOP_KEYS = {"name", "seed", "arena", "obstacle", "areas", "robots", "sensing", "radio",
             "actions"}
# Robots one physical scenario may hold (E309 beyond): about 10 KB of
# simulator state per robot (bodies, sensing, navigation) besides its VM, so
# 20 000 robots stay near 200 MB and start in seconds. Placement itself is
# near-linear to MAX_ROBOTS (bench/bench_scale.py).
MAX_SCENE_ROBOTS = 20_000
MAX_ARENA_M = 100_000.0           # m, the largest arena side (and any length in it)
MAX_REPORTED = 100                # placement problems reported before the rest are skipped


# The scalar fields of a scenario, one table (the file kind's schema; the
# geometry — rect, polygon, center, positions, region — is checked by
# `shape` and the placement code, which need the arena). A key of a section
# that is neither here nor in _GEOMETRY_KEYS is unknown (E301).
FIELDS = {
    "arena": {
        "width": Number("m", 0.0, MAX_ARENA_M, lo_open=True),
        "height": Number("m", 0.0, MAX_ARENA_M, lo_open=True),
        "grid": Int("cells per side of the planning grid", 2, 4096),
    },
    "area": {
        "radius": Number("m", 0.0, MAX_ARENA_M, lo_open=True),
        "exclusive": Field("bool"),
    },
    "robots": {
        "profile": Text("a robot profile name"),
        "count": Int("robots", 1),
        "placement": Text(choices=("explicit", "grid", "random")),
        "area": Text("an area of the scenario"),
        "spacing": Number("m", 0.0, MAX_ARENA_M, lo_open=True),
        "radius": Number("m", 0.001, 10.0),
        "max_speed": Number("m/s", 0.001, 100.0),
        "max_turn_rate": Number("rad/s", 0.001, 1000.0),
        "control_rate": Number("Hz", 0.1, 1000.0),
    },
    "sensing": {
        "range": Number("m", 0.0, MAX_ARENA_M, lo_open=True),
        "position_noise": Number("std, m", 0.0, 1.0),
        "heading_noise": Number("std, rad", 0.0, math.pi),
        "neighbor_noise": Number("std, m", 0.0, 1.0),
        "position_bias_x": Number("m", -10.0, 10.0),
        "position_bias_y": Number("m", -10.0, 10.0),
    },
    "radio": {
        "range": Number("m", 0.0, MAX_ARENA_M, lo_open=True),
        "loss": Number("a probability: a radio that loses every message delivers nothing",
                       0.0, 1.0, hi_open=True),
        "bandwidth": Number("bytes/s", 1.0, 1e12),
        "latency": Number("s", 0.0, 3600.0),
    },
}
_GEOMETRY_KEYS = {"obstacle": {"rect", "polygon"}, "area": {"rect", "polygon", "center"},
                  "robots": {"positions", "region"}}
_SECTION_KEYS = {name: set(FIELDS.get(name, {})) | _GEOMETRY_KEYS.get(name, set())
                 for name in ("arena", "obstacle", "area", "robots", "sensing", "radio")}


class _Reader:
    """Collects diagnostics; finds the line of a key for the span."""

    def __init__(self, text: str, file: str):
        self.lines = text.split("\n")          # TOML's lines: only \n ends one
        self.file = file
        self.diags: list[Diagnostic] = []

    def line_of(self, section: str | None, key: str | None, index: int = 0) -> int:
        start = 0
        if section is not None:
            pat = re.compile(r"^\s*\[+\s*" + re.escape(section).replace(r"\.", r"\s*\.\s*") + r"\s*\]+")
            hits = [i for i, ln in enumerate(self.lines) if pat.match(ln)]
            if not hits:
                return 1
            start = hits[min(index, len(hits) - 1)]
            if key is None:
                return start + 1
        if key is None:
            return 1
        kpat = re.compile(r"^\s*" + re.escape(key) + r"\s*=")
        for i in range(start + (1 if section else 0), len(self.lines)):
            ln = self.lines[i]
            if section is not None and re.match(r"^\s*\[", ln):
                break
            if kpat.match(ln):
                return i + 1
        return start + 1

    def error(self, code: str, message: str, section: str | None = None,
              key: str | None = None, index: int = 0, line: int | None = None, col: int = 1):
        ln = line if line is not None else self.line_of(section, key, index)
        width = len(self.lines[ln - 1]) if 0 < ln <= len(self.lines) else 1
        self.diags.append(Diagnostic(code, message, Span(self.file, ln, col, ln, max(col, width + 1))))




def _show(v) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def parse_scenario(text: str, file: str = "<scenario>") -> tuple[Scenario | None, list[Diagnostic]]:
    r = _Reader(text, file)
    try:
        data = parse_toml(text)
    except TomlError as e:
        r.error("E300", f"not a valid TOML file: {e.message}", line=e.line, col=e.col)
        return None, r.diags

    for k in data:
        if k not in _TOP_KEYS:
            r.error("E301", f"unknown key `{k}` (expected one of {', '.join(sorted(_TOP_KEYS))})",
                    key=k, section=k if isinstance(data[k], dict) else None)

    def table(name: str, required: bool) -> dict:
        t = data.get(name, {})
        if not isinstance(t, dict):
            r.error("E303", f"`{name}` must be a table `[{name}]`", key=name)
            return {}
        if required and name not in data:
            r.error("E302", f"missing table `[{name}]`")
        for k in t:
            if k not in _SECTION_KEYS[name]:
                r.error("E301", f"unknown key `{k}` in [{name}] (expected one of "
                        f"{', '.join(sorted(_SECTION_KEYS[name]))})", name, k)
        return t

    def number(t: dict, section: str, key: str, default=None, index: int = 0,
               table: str | None = None):
        """t[key] checked by its field FIELDS[table or section][key]; the
        default (E302 when None) if absent, and after an error."""
        if key not in t:
            if default is None:
                r.error("E302", f"missing `{key}` in [{section}]", section, None, index)
            return default
        try:
            return FIELDS[table or section][key].check(t[key])
        except Invalid as e:
            r.error("E303", f"`{key}` in [{section}] {e}", section, key, index)
            return default

    seed = data.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed <= MAX_SEED:
        r.error("E303", f"`seed` must be an integer from 0 to {MAX_SEED}, not {_show(seed)}",
                key="seed")
        seed = 0
    name = data.get("name", Path(file).stem)
    if not isinstance(name, str):
        r.error("E303", "`name` must be a string", key="name")
        name = Path(file).stem

    arena = table("arena", True)
    width = number(arena, "arena", "width", 1.5)
    height = number(arena, "arena", "height", 1.5)
    grid = number(arena, "arena", "grid", 30)

    def shape(t: dict, section: str, index: int, allow_circle: bool):
        """A Polygon, or (center, radius) for a circle; None after an error."""
        kinds = [k for k in ("rect", "polygon", "center") if k in t]
        if len(kinds) != 1:
            what = "`rect`, `polygon` or `center` + `radius`" if allow_circle else "`rect` or `polygon`"
            r.error("E304", f"[{section}] needs exactly one of {what}", section, None, index)
            return None
        kind = kinds[0]
        v = t[kind]
        if kind == "rect":
            if not (isinstance(v, list) and len(v) == 4 and all(_is_num(c) for c in v)):
                r.error("E304", f"`rect` must be [x0, y0, x1, y1], not {v!r}", section, kind, index)
                return None
            x0, y0, x1, y1 = map(float, v)
            if x1 <= x0 or y1 <= y0:
                r.error("E304", f"`rect` {v!r} is empty: it needs x0 < x1 and y0 < y1",
                        section, kind, index)
                return None
            poly = Polygon.rect(x0, y0, x1, y1)
        elif kind == "polygon":
            if not (isinstance(v, list) and len(v) >= 3 and all(
                    isinstance(p, list) and len(p) == 2 and all(_is_num(c) for c in p) for p in v)):
                r.error("E304", "`polygon` must be a list of at least 3 [x, y] points",
                        section, kind, index)
                return None
            vs = tuple((float(p[0]), float(p[1])) for p in v)
            a = _signed_area(vs)
            if abs(a) < 1e-12:
                r.error("E304", "`polygon` has no area", section, kind, index)
                return None
            poly = Polygon(vs if a > 0 else tuple(reversed(vs)))
        else:
            if not allow_circle:
                r.error("E304", "obstacles are `rect` or `polygon`", section, kind, index)
                return None
            if not (isinstance(v, list) and len(v) == 2 and all(_is_num(c) for c in v)):
                r.error("E304", f"`center` must be [x, y], not {v!r}", section, kind, index)
                return None
            rad = number(t, section, "radius", None, index, table="area")
            if rad is None:
                return None
            return (float(v[0]), float(v[1])), rad
        x0, y0, x1, y1 = poly.bounds()
        if x0 < 0 or y0 < 0 or x1 > width or y1 > height:
            r.error("E304", f"[{section}] lies outside the {width} m x {height} m arena",
                    section, kind, index)
        return poly

    obstacles: list[Polygon] = []
    obs_data = data.get("obstacle", [])
    if not isinstance(obs_data, list) or not all(isinstance(o, dict) for o in obs_data):
        r.error("E303", "obstacles are written as `[[obstacle]]` tables", key="obstacle")
        obs_data = []
    for i, o in enumerate(obs_data):
        for k in o:
            if k not in _SECTION_KEYS["obstacle"]:
                r.error("E301", f"unknown key `{k}` in [[obstacle]]", "obstacle", k, i)
        p = shape(o, "obstacle", i, allow_circle=False)
        if p is not None:
            obstacles.append(p)

    areas: dict[str, Area] = {}
    areas_data = data.get("areas", {})
    if not isinstance(areas_data, dict):
        r.error("E303", "areas are written as `[areas.NAME]` tables", key="areas")
        areas_data = {}
    for aname, a in areas_data.items():
        sec = f"areas.{aname}"
        if not re.fullmatch(r"[a-z][A-Za-z0-9_]*", aname):
            r.error("E305", f"area name `{aname}` is not an RMR constant (lowercase letter first, "
                    "then letters, digits, `_`)", sec)
            continue
        if not isinstance(a, dict):
            r.error("E303", f"area `{aname}` must be a table", sec)
            continue
        for k in a:
            if k not in _SECTION_KEYS["area"]:
                r.error("E301", f"unknown key `{k}` in [{sec}]", sec, k)
        exclusive = number(a, sec, "exclusive", False, table="area")
        s = shape({k: v for k, v in a.items() if k != "exclusive"}, sec, 0, allow_circle=True)
        if isinstance(s, Polygon):
            areas[aname] = Area(aname, polygon=s, exclusive=exclusive)
        elif s is not None:
            areas[aname] = Area(aname, center=s[0], radius=s[1], exclusive=exclusive)

    actions: dict[str, dict] = {}
    actions_data = data.get("actions", {})
    if not isinstance(actions_data, dict) or not all(isinstance(v, dict)
                                                     for v in actions_data.values()):
        r.error("E303", "native action settings are written as `[actions.NAME]` tables",
                key="actions", section="actions" if isinstance(actions_data, dict) else None)
    else:
        actions = {k: dict(v) for k, v in actions_data.items()}

    robots = table("robots", True)
    profile = number(robots, "robots", "profile", "pibot")
    body = robot_body(profile)
    if body is None:
        r.error("E307", f"unknown robot profile `{profile}`", "robots", "profile")
        body = PIBOT
    overrides = {}
    for k in ("radius", "max_speed", "max_turn_rate", "control_rate"):
        if k in robots:
            v = number(robots, "robots", k, None)
            if v is not None:
                overrides[k] = v
    if overrides:
        body = RobotBody(**{**{f: getattr(body, f) for f in body.__slots__}, **overrides})

    sensing_t = table("sensing", False)
    sensing = Sensing(
        range=number(sensing_t, "sensing", "range", body.sensing_range),
        position_noise=number(sensing_t, "sensing", "position_noise", 0.0),
        heading_noise=number(sensing_t, "sensing", "heading_noise", 0.0),
        neighbor_noise=number(sensing_t, "sensing", "neighbor_noise", 0.0),
        position_bias_x=number(sensing_t, "sensing", "position_bias_x", 0.0),
        position_bias_y=number(sensing_t, "sensing", "position_bias_y", 0.0))
    radio_t = table("radio", False)
    radio = Radio(
        range=number(radio_t, "radio", "range", body.comm_range),
        loss=number(radio_t, "radio", "loss", 0.0),
        bandwidth=number(radio_t, "radio", "bandwidth", body.bandwidth),
        latency=number(radio_t, "radio", "latency", 0.005))

    count = (None if "count" not in robots and "positions" in robots
             else number(robots, "robots", "count", None))
    placement = number(robots, "robots", "placement",
                       "explicit" if "positions" in robots else "random")
    if "placement" in robots and placement != robots["placement"]:
        placement = None                                  # refused above
    if count is not None and count > MAX_SCENE_ROBOTS:
        r.error("E309", f"`count` in [robots] must be at most {MAX_SCENE_ROBOTS} (the "
                f"simulator's limit), not {count}", "robots", "count")
        count = None
    spacing = robots.get("spacing", None)
    if spacing is not None:
        spacing = number(robots, "robots", "spacing", None)

    if r.diags:
        return None, r.diags

    region: tuple[float, float, float, float] = (0.0, 0.0, width, height)
    if "area" in robots:
        an = number(robots, "robots", "area", None)
        if an is None:
            return None, r.diags
        if an not in areas:
            r.error("E305", f"[robots] area `{an}` is not defined (areas: "
                    f"{', '.join(sorted(areas)) or 'none'})", "robots", "area")
            return None, r.diags
        region = areas[an].bounds()
        region_test = areas[an].contains
    elif "region" in robots:
        v = robots["region"]
        if not (isinstance(v, list) and len(v) == 4 and all(_is_num(c) for c in v)) or \
                v[2] <= v[0] or v[3] <= v[1] or v[0] < 0 or v[1] < 0 or v[2] > width \
                or v[3] > height:
            r.error("E304", f"`region` must be [x0, y0, x1, y1] inside the arena with x0 < x1, "
                    f"y0 < y1, not {_show(v)}", "robots", "region")
            return None, r.diags
        region = tuple(map(float, v))
        region_test = None
    else:
        region_test = None

    partial = Scenario(name, width, height, grid, tuple(obstacles), areas, body, (), sensing,
                       radio, seed, file)
    poses: list[Pose] = []
    R = body.radius
    if placement == "explicit":
        ps = robots.get("positions")
        if not isinstance(ps, list) or not ps or not all(
                isinstance(p, list) and len(p) in (2, 3) and all(_is_num(c) for c in p) for p in ps):
            r.error("E302" if ps is None else "E303",
                    "explicit placement needs `positions = [[x, y, theta], ...]`, one robot "
                    "at least", "robots", "positions" if ps is not None else None)
            return None, r.diags
        if len(ps) > MAX_SCENE_ROBOTS:
            r.error("E309", f"{len(ps)} positions: the simulator runs at most "
                    f"{MAX_SCENE_ROBOTS} robots", "robots", "positions")
            return None, r.diags
        if count is not None and count != len(ps):
            r.error("E306", f"`count` is {count} but {len(ps)} positions are given",
                    "robots", "count")
        poses = [Pose(float(p[0]), float(p[1]), float(p[2]) if len(p) == 3 else 0.0) for p in ps]
        hashed: dict[tuple[int, int], list[int]] = {}       # cells of side 2R
        for i, p in enumerate(poses):
            if len(r.diags) >= MAX_REPORTED:
                break
            if not (0.0 <= p.x <= width and 0.0 <= p.y <= height):
                r.error("E306", f"robot {i} at ({p.x}, {p.y}) is outside the {width} m x "
                        f"{height} m arena", "robots", "positions")
                continue
            if partial.clearance(p.x, p.y) < R:
                r.error("E306", f"robot {i} at ({p.x}, {p.y}) overlaps an obstacle or the arena "
                        "wall", "robots", "positions")
            cx, cy = int(p.x // (2 * R)), int(p.y // (2 * R))
            for j in sorted(j for a in (cx - 1, cx, cx + 1) for b in (cy - 1, cy, cy + 1)
                            for j in hashed.get((a, b), ())):
                if math.hypot(p.x - poses[j].x, p.y - poses[j].y) < 2 * R:
                    r.error("E306", f"robots {j} and {i} overlap (closer than 2 x radius "
                            f"= {2 * R} m)", "robots", "positions")
            hashed.setdefault((cx, cy), []).append(i)
    else:
        if count is None:
            return None, r.diags
        rng = random.Random(seed)
        if placement == "grid":
            poses = _grid_placement(partial, count, region, region_test,
                                    robots.get("spacing", 3 * R))
            if poses is None:
                r.error("E306", f"{count} robots do not fit on a grid in the placement region",
                        "robots", "count")
        else:
            poses = _random_placement(partial, count, region, region_test, rng)
            if poses is None:
                r.error("E306", f"could not place {count} robots collision-free and connected "
                        f"(active range {partial.active_range} m) in the placement region",
                        "robots", "count")
    if r.diags:
        return None, r.diags
    return Scenario(name, width, height, grid, tuple(obstacles), areas, body, tuple(poses),
                    sensing, radio, seed, file,
                    (placement, region, robots.get("area"), robots.get("spacing", 3 * R)),
                    actions), []


def with_count(sc: Scenario, count: int, seed: int | None = None) -> Scenario | None:
    """The scenario with `count` robots placed the way its file places them
    (grid or random, same region); None when they do not fit. Explicit
    placements cannot change their count (None unless it is the same).
    A random placement with another `seed` than the file's is drawn anew."""
    import dataclasses
    if count == sc.count and (seed is None or seed == sc.seed or sc.placement[0] != "random"):
        return sc
    kind, region, area, spacing = sc.placement
    if kind == "explicit" or region is None:
        return None
    test = sc.areas[area].contains if area else None
    if kind == "grid":
        poses = _grid_placement(sc, count, region, test, spacing)
    else:
        poses = _random_placement(sc, count, region, test,
                                  random.Random(sc.seed if seed is None else seed))
    return None if poses is None else dataclasses.replace(sc, initial_poses=tuple(poses))


def _grid_placement(sc: Scenario, count, region, region_test, spacing) -> list[Pose] | None:
    """Row by row from the region's corner, `spacing` apart, skipping points
    too close to a wall or obstacle. O(points visited), and the points
    visited are bounded: a region with fewer lattice points than robots is
    refused at once."""
    if not _is_num(spacing) or spacing < 2 * sc.body.radius:
        return None
    x0, y0, x1, y1 = region
    R = sc.body.radius
    nx = int((x1 - x0 - 2 * R) / spacing + 1e-9) + 1 if x1 - x0 >= 2 * R else 0
    ny = int((y1 - y0 - 2 * R) / spacing + 1e-9) + 1 if y1 - y0 >= 2 * R else 0
    if nx * ny < count:
        return None
    poses = []
    y = y0 + R
    while y <= y1 - R + 1e-9 and len(poses) < count:
        x = x0 + R
        while x <= x1 - R + 1e-9 and len(poses) < count:
            if sc.clearance(x, y) >= R and (region_test is None or region_test(x, y)):
                poses.append(Pose(round(x, 6), round(y, 6), 0.0))
            x += spacing
        y += spacing
    return poses if len(poses) == count else None


# tries of random placement: per robot, and in all (per robot placed), so that
# a region too crowded to fill fails in time linear in the count
TRIES_PER_ROBOT = 500
TRIES_IN_ALL_PER_ROBOT = 50
ANCHOR_FAILS = 8                  # tries around one anchor that hit a robot before it is dropped
DROP_ANCHORS_ABOVE = 1000         # ... in scenes of more robots (smaller ones: the thesis' draw)


def _overlaps(hashed, x: float, y: float, cx: int, cy: int, R: float) -> bool:
    """Some robot of the 3 x 3 cells around (cx, cy) is closer than 2R to (x, y)."""
    d2 = 4 * R * R
    for u in (cx - 1, cx, cx + 1):
        for v in (cy - 1, cy, cy + 1):
            for p in hashed.get((u, v), ()):
                dx, dy = x - p.x, y - p.y
                if dx * dx + dy * dy < d2:
                    return True
    return False


def _random_placement(sc: Scenario, count, region, region_test, rng: random.Random,
                      attempts: int = 200) -> list[Pose] | None:
    """Collision-free (pairwise >= 2R) and connected: each robot after the
    first is placed within R_a of an earlier one, so the R_a-graph is
    connected, which implies §4.2.1's "no isolated robot".

    Near-linear: the overlap test looks only at the robots in the 3 x 3
    cells (of side 2R) around a candidate (a spatial hash), and the tries
    are bounded in all; a region whose area cannot hold `count` discs of
    radius R (densest packing) is refused at once."""
    R = sc.body.radius
    Ra = sc.active_range
    x0, y0, x1, y1 = region
    if count * 2 * math.sqrt(3) * R * R > max(0.0, x1 - x0) * max(0.0, y1 - y0):
        return None
    cell = 2 * R
    budget = TRIES_IN_ALL_PER_ROBOT * count + 200_000
    drop = count > DROP_ANCHORS_ABOVE
    for _ in range(attempts):
        poses: list[Pose] = []
        hashed: dict[tuple[int, int], list[Pose]] = {}
        # anchors with room left: one that failed ANCHOR_FAILS tries is
        # dropped (until then the draws are those of a plain uniform anchor)
        open_ids: list[int] = []
        fails: list[int] = []
        ok = True
        for k in range(count):
            for _try in range(TRIES_PER_ROBOT):
                budget -= 1
                if budget < 0:
                    return None
                j = -1
                if k == 0:
                    x, y = rng.uniform(x0 + R, x1 - R), rng.uniform(y0 + R, y1 - R)
                else:
                    if not open_ids:
                        break
                    j = rng.randrange(len(open_ids))
                    anchor = poses[open_ids[j]]
                    d, a = rng.uniform(2 * R, Ra), rng.uniform(-math.pi, math.pi)
                    x, y = anchor.x + d * math.cos(a), anchor.y + d * math.sin(a)
                if not (x0 + R <= x <= x1 - R and y0 + R <= y <= y1 - R) or \
                        (region_test is not None and not region_test(x, y)) or \
                        sc.clearance(x, y) < R:
                    continue                  # geometry, not crowding: the anchor stays
                cx, cy = int(x // cell), int(y // cell)
                if _overlaps(hashed, x, y, cx, cy, R):
                    if drop and j >= 0:
                        a_id = open_ids[j]
                        fails[a_id] += 1
                        if fails[a_id] >= ANCHOR_FAILS:
                            open_ids[j] = open_ids[-1]
                            open_ids.pop()
                    continue
                pose = Pose(x, y, rng.uniform(-math.pi, math.pi))
                open_ids.append(len(poses))
                fails.append(0)
                poses.append(pose)
                hashed.setdefault((cx, cy), []).append(pose)
                break
            else:
                ok = False
            if len(poses) <= k:
                ok = False
                break
        if ok:
            return poses
    return None


def load_scenario(path: str | Path) -> Scenario:
    from rmr.fleet.schema import read_text
    text, problem = read_text(str(path), "E300")
    if problem is not None:
        raise ScenarioError([problem])
    sc, diags = parse_scenario(text, str(path))
    if sc is None:
        raise ScenarioError(diags)
    return sc


def shipped_scenario(name: str) -> Path:
    """The path of a scenario shipped in `rmr.samples` (e.g. "testbed")."""
    p = resources.files("rmr.samples") / f"{name}.toml"
    return Path(str(p))
