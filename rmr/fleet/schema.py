"""Typed fields of the run configuration: one table per TOML file kind.

Every value a run reads, from a TOML file or from a command-line option,
passes through a `Field` of one of the tables below: its kind (integer,
finite number, text, ...), its range and what it means. A file is checked by
`check_file(text, file, schema)`, which gives every problem as a
`Diagnostic` at the line of its key, with the codes of its file kind
(`RUN_CODES`: E207 for every problem of a run scenario or world file;
`SCENARIO_CODES`: E300-E305 for a physical scenario). An option is checked by the
same field (`Field.parse`), so a value refused in a file is refused on the
command line too, with the same words.

Invariant: a value that passes its field is of the Python type the fleet
uses (int, finite float, str, bool, dict) and inside its documented range;
nothing downstream converts or re-checks it.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from typing import Any

from rmr.diagnostics import Diagnostic
from rmr.source import Span

# Documented limits (docs/runtime.md, Limits): beyond them a run is refused.
MAX_ROBOTS = 100_000            # robots in one fleet
MAX_UNTIL_S = 10_000_000.0      # virtual seconds (about 116 days)
MAX_LATENCY_MS = 600_000        # 10 minutes
MAX_RTO_MS = 3_600_000          # 1 hour
MAX_CAPACITY = 10_000_000       # facts per robot
MAX_WORK_BUDGET = 1_000_000_000
MAX_SEED = 2 ** 63 - 1
MAX_WALL_S = 86_400.0           # one day
MAX_COUNT = 2 ** 31 - 1         # any other count limit
ROBOT_NAME = re.compile(r"[a-z][A-Za-z0-9_]{0,63}")


class Invalid(ValueError):
    """A value its field refuses; the message says what was expected."""


def _show(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


# ---------------------------------------------------------------- kinds


@dataclass(frozen=True)
class Field:
    """One key: what it holds, its range, what it is for (the docs say it)."""
    kind: str                   # int | number | text | bool | table | names | robots
    what: str = ""              # "a time in seconds", for messages and docs
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False       # lo itself excluded
    hi_open: bool = False
    choices: tuple = ()
    pattern: re.Pattern | None = None
    schema: dict | None = None  # kind "table": its keys; "names": each value's field
    required: bool = False
    together: tuple = ()        # kind "table": keys given all together or not at all

    def check(self, v: Any) -> Any:
        """The value, checked (ints of "number" become float); Invalid if not."""
        k = self.kind
        if k == "int":
            if not _is_int(v):
                raise Invalid(f"must be an integer{self._range()}, not {_show(v)}")
            self._in_range(v)
            return v
        if k == "number":
            if not (_is_int(v) or isinstance(v, float)) or isinstance(v, bool):
                raise Invalid(f"must be a finite number{self._range()}, not {_show(v)}")
            if not math.isfinite(v):
                raise Invalid(f"must be a finite number{self._range()}, not {_show(v)}")
            self._in_range(v)
            return float(v)
        if k == "text":
            if not isinstance(v, str):
                raise Invalid(f"must be a string{self._expected()}, not {_show(v)}")
            if self.choices and v not in self.choices:
                raise Invalid(f"must be {self._expected(lead='')}, not {_show(v)}")
            if self.pattern is not None and not self.pattern.fullmatch(v):
                raise Invalid(f"must be {self.what or 'a valid name'}, not {_show(v)}")
            if "\x00" in v or len(v) > 4096:
                raise Invalid(f"must be a short string without NUL, not {_show(v)}")
            return v
        if k == "bool":
            if not isinstance(v, bool):
                raise Invalid(f"must be true or false, not {_show(v)}")
            return v
        if k in ("table", "names"):
            if not isinstance(v, dict):
                raise Invalid(f"must be a table, not {_show(v)}")
            return v
        if k == "robots":
            if _is_int(v):
                if not 1 <= v <= MAX_ROBOTS:
                    raise Invalid(f"must be a count from 1 to {MAX_ROBOTS}, not {v}")
                return v
            if isinstance(v, list) and v:
                if len(v) > MAX_ROBOTS:
                    raise Invalid(f"names at most {MAX_ROBOTS} robots, not {len(v)}")
                for name in v:
                    if not (isinstance(name, str) and ROBOT_NAME.fullmatch(name)):
                        raise Invalid("robot names are RMR constants (a lowercase letter, "
                                      f"then letters, digits, `_`), not {_show(name)}")
                dup = sorted({n for n in v if v.count(n) > 1}) if len(v) < 5000 else \
                    ([] if len(set(v)) == len(v) else ["(some)"])
                if dup:
                    raise Invalid(f"names robot {dup[0]} more than once")
                return list(v)
            raise Invalid("must be a count of robots or a non-empty list of robot names, "
                          f"not {_show(v)}")
        raise AssertionError(k)

    def parse(self, text: str) -> Any:
        """A command-line value: the text converted to the field's kind, checked."""
        if self.kind == "int":
            if not re.fullmatch(r"\s*[-+]?[0-9]{1,30}\s*", text):
                raise Invalid(f"must be an integer{self._range()}, not {text!r}")
            v = int(text)
        elif self.kind == "number":
            try:
                v = float(text) if len(text) < 100 else None
                if v is None:
                    raise ValueError
            except ValueError:
                raise Invalid(f"must be a finite number{self._range()}, not {text!r}") from None
        elif self.kind == "robots":
            if not re.fullmatch(r"\s*[-+]?[0-9]{1,30}\s*", text):
                raise Invalid(f"must be a count from 1 to {MAX_ROBOTS}, not {text!r}")
            v = int(text)
        else:
            v = text
        return self.check(v)

    def _in_range(self, v) -> None:
        lo, hi = self.lo, self.hi
        if (lo is not None and (v < lo or (self.lo_open and v == lo))) or \
                (hi is not None and (v > hi or (self.hi_open and v == hi))):
            noun = {"int": " an integer", "number": " a finite number"}.get(self.kind, "")
            raise Invalid(f"must be{noun}{self._range()}, not {_show(v)}")

    def _range(self) -> str:
        lo, hi = self.lo, self.hi
        if lo is None and hi is None:
            return f" ({self.what})" if self.what else ""
        f = (lambda x: f"{x:g}") if self.kind == "number" else str
        if hi is None:
            bound = f"{'>' if self.lo_open else '>='} {f(lo)}"
        elif lo is None:
            bound = f"{'<' if self.hi_open else '<='} {f(hi)}"
        else:
            bound = (f"{f(lo)} {'<' if self.lo_open else '<='} x "
                     f"{'<' if self.hi_open else '<='} {f(hi)}")
        return f" {bound}" + (f" ({self.what})" if self.what else "")

    def _expected(self, lead: str = " ") -> str:
        if self.choices:
            return lead + " or ".join(f'"{c}"' for c in self.choices)
        return f" ({self.what})" if self.what and lead else ""


def Int(what="", lo=None, hi=MAX_COUNT, **kw) -> Field:
    return Field("int", what, lo, hi, **kw)


def Number(what="", lo=None, hi=None, **kw) -> Field:
    return Field("number", what, lo, hi, **kw)


def Text(what="", **kw) -> Field:
    return Field("text", what, **kw)


def Table(schema: dict, what="", **kw) -> Field:
    return Field("table", what, schema=schema, **kw)


def Names(each: Field, what="", **kw) -> Field:
    """A table of NAME = value entries, every value checked by `each`."""
    return Field("names", what, schema={"*": each}, **kw)


# ---------------------------------------------------------------- the tables

AREA_NAME = re.compile(r"[a-z][A-Za-z0-9_]{0,63}")

NETWORK = {
    "latency_ms": Int("mean radio latency in milliseconds", 0, MAX_LATENCY_MS),
    "loss": Number("datagram loss probability", 0.0, 1.0, hi_open=True),
    "duplication": Number("datagram duplication probability", 0.0, 1.0, hi_open=True),
    "rto_ms": Int("retransmission timeout in milliseconds", 1, MAX_RTO_MS),
}

LIMITS = {
    "in_flight_per_link": Int("fact messages unacknowledged on one link", 1),
    "in_flight": Int("fact messages unacknowledged in the whole fleet", 1),
    "firings_per_instant": Int("rule firings of the fleet at one virtual instant", 1),
    "wall_seconds": Number("wall-clock seconds a run may take", 0.0, MAX_WALL_S, lo_open=True),
}

COORD = 1e9                     # |x|, |y| of a logical area, metres
WORLD_AREA = Table({"x": Number("metres", -COORD, COORD), "y": Number("metres", -COORD, COORD)},
                   "an area, optionally with its position x, y", together=("x", "y"))
MOTION = {
    "speed": Number("metres per second", 1e-6, 1e6),
    "moveto_seconds": Number("seconds of a moveto from an unknown place", 0.0, MAX_UNTIL_S),
}
SENSING = {"neighbors": Text("who senses whom", choices=("none", "all"))}

# a logical world file (`--world FILE` without [arena])
WORLD = {
    "areas": Names(WORLD_AREA, "the areas a program may name"),
    "motion": Table(MOTION),
    "sensing": Table(SENSING),
}

# the options of a run; a run scenario file (`rmr run FILE.toml`) has the
# same keys, plus the world's tables inline
RUN = {
    "program": Text("the .rmr or .rmrb file to run, relative to the scenario", required=True),
    "robots": Field("robots", "a count (robots r1..rN) or a list of names"),
    "seed": Int("the seed of every random choice", 0, MAX_SEED),
    "until": Number("virtual seconds", 0.0, MAX_UNTIL_S),
    "world": Text("a world or physical scenario file, relative to the scenario"),
    "profile": Text("a robot profile name (robots/*.toml)",
                    pattern=re.compile(r"[A-Za-z0-9_][A-Za-z0-9_-]{0,63}")),
    "capacity": Int("facts per robot", 1, MAX_CAPACITY),
    "work_budget": Int("matching and firing steps per event", 1, MAX_WORK_BUDGET),
    "network": Table(NETWORK),
    "limits": Table(LIMITS),
    **WORLD,
}


# the code of each kind of problem, per file kind
RUN_CODES = {"unreadable": "E207", "unknown": "E207", "missing": "E207", "invalid": "E207",
             "name": "E207"}
SCENARIO_CODES = {"unreadable": "E300", "unknown": "E301", "missing": "E302",
                  "invalid": "E303", "name": "E305"}


# ---------------------------------------------------------------- locating keys


class KeyLines:
    """The line of a key in TOML text: under its `[table]` header, as a
    dotted key, or inline in its parent's `name = { ... }` line."""

    _HEADER = re.compile(r'^\s*\[\[?\s*([^\]]*?)\s*\]\]?\s*(?:#.*)?$')

    def __init__(self, text: str):
        self.lines = text.split("\n")
        self._tables: list[tuple[int, tuple[str, ...]]] = []   # (line index, header path)
        for i, ln in enumerate(self.lines):
            m = self._HEADER.match(ln)
            if m:
                self._tables.append((i, _split_key(m.group(1))))

    def line(self, path: tuple[str, ...]) -> int:
        """1-based line of `path` (a key path); the nearest enclosing line found."""
        path = tuple(path)
        for cut in range(len(path), 0, -1):
            found = self._find(path[:cut])
            if found:
                return found
        return 1

    def _find(self, path: tuple[str, ...]) -> int | None:
        # `[a.b]` header itself
        for i, hdr in self._tables:
            if hdr == path:
                return i + 1
        # `key = ...` under the header of its parent (or dotted from an ancestor)
        for split in range(len(path) - 1, -1, -1):
            table, rest = path[:split], path[split:]
            for start, end in self._ranges(table):
                for i in range(start, end):
                    k = self._key_of(self.lines[i])
                    if k is not None and k[:len(rest)] == rest:
                        return i + 1
        return None

    def _ranges(self, table: tuple[str, ...]):
        bounds = [i for i, _ in self._tables] + [len(self.lines)]
        if not table:
            yield 0, bounds[0]
        for n, (i, hdr) in enumerate(self._tables):
            if hdr == table:
                yield i + 1, bounds[n + 1]

    @staticmethod
    def _key_of(line: str) -> tuple[str, ...] | None:
        m = re.match(r'^\s*((?:[A-Za-z0-9_-]+|"[^"]*"|\'[^\']*\')'
                     r'(?:\s*\.\s*(?:[A-Za-z0-9_-]+|"[^"]*"|\'[^\']*\'))*)\s*=', line)
        return _split_key(m.group(1)) if m else None


def _split_key(text: str) -> tuple[str, ...]:
    parts = re.findall(r'"([^"]*)"|\'([^\']*)\'|([A-Za-z0-9_-]+)', text)
    return tuple(a or b or c for a, b, c in parts)


# ---------------------------------------------------------------- checking


@dataclass
class Checked:
    """A file's values (only those that passed) and its diagnostics."""
    values: dict = field(default_factory=dict)
    diagnostics: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.diagnostics


def _key_text(path) -> str:
    return ".".join(path)


def check_table(data: dict, schema: dict, keys: KeyLines, file: str, out: Checked,
                path: tuple[str, ...] = (), codes: dict = RUN_CODES) -> dict:
    """The values of `data` that pass `schema`; a diagnostic for every other."""
    def report(kind, p, message):
        code = codes[kind]
        ln = keys.line(p)
        width = len(keys.lines[ln - 1]) if 0 < ln <= len(keys.lines) else 1
        out.diagnostics.append(Diagnostic(code, message, Span(file, ln, 1, ln, max(2, width + 1))))

    values = {}
    where = f" in [{_key_text(path)}]" if path else ""
    for key, v in data.items():
        f = schema.get(key, schema.get("*"))
        p = path + (key,)
        if f is None:
            known = ", ".join(sorted(k for k in schema if k != "*"))
            report("unknown", p, f"unknown key `{key}`{where} (known: {known})")
            continue
        if "*" in schema and not AREA_NAME.fullmatch(key):
            report("name", p, f"`{key}`{where} is not an RMR constant (a lowercase letter, "
                   "then letters, digits, `_`)")
            continue
        try:
            value = f.check(v)
        except Invalid as e:
            report("invalid", p, f"`{key}`{where} {e}")
            continue
        if f.kind == "table":
            given = [k for k in f.together if k in value]
            if given and len(given) != len(f.together):
                report("invalid", p, f"`{key}`{where} gives {', '.join(given)} but not "
                       f"{', '.join(k for k in f.together if k not in value)}: give "
                       f"{' and '.join(f.together)} together, or none of them")
                continue
            value = check_table(value, f.schema, keys, file, out, p, codes)
        elif f.kind == "names":
            value = check_table(value, f.schema, keys, file, out, p, codes)
        values[key] = value
    for key, f in schema.items():
        if f.required and key not in data:
            report("missing", path, f"missing `{key}`{where} ({f.what})")
    return values


MAX_TOML_DEPTH = 32              # nested arrays / inline tables in a run file


class TomlError(ValueError):
    def __init__(self, message: str, line: int, col: int) -> None:
        super().__init__(message)
        self.message, self.line, self.col = message, line, col


def _too_deep(text: str) -> tuple[int, int] | None:
    """(line, col) where `[`/`{` nesting first exceeds MAX_TOML_DEPTH outside
    strings and comments (tomllib recurses per level), else None."""
    depth, line, col, quote, i, n = 0, 1, 0, "", 0, len(text)
    while i < n:
        c = text[i]
        col += 1
        if c == "\n":
            line, col = line + 1, 0
            if quote in ('"', "'"):
                quote = ""
        elif quote:
            if text.startswith(quote, i):
                i += len(quote) - 1
                quote = ""
            elif c == "\\" and quote[0] == '"':
                i += 1
        elif c == "#":
            while i + 1 < n and text[i + 1] != "\n":
                i += 1
        elif c in "\"'":
            quote = c * 3 if text.startswith(c * 3, i) else c
            i += len(quote) - 1
        elif c in "[{":
            depth += 1
            if depth > MAX_TOML_DEPTH:
                return line, col
        elif c in "]}":
            depth = max(0, depth - 1)
        i += 1
    return None


def parse_toml(text: str) -> dict:
    """tomllib.loads, bounded: TomlError (with line and column) for bad
    syntax and for nesting deeper than MAX_TOML_DEPTH."""
    deep = _too_deep(text)
    if deep is not None:
        raise TomlError(f"values nested deeper than {MAX_TOML_DEPTH} levels", *deep)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"\(at line (\d+), column (\d+)\)", str(e))
        line, col = (int(m.group(1)), int(m.group(2))) if m else (1, 1)
        msg = re.sub(r"\s*\(at line \d+, column \d+\)", "", str(e))
        msg = re.sub(r"\s*\(at end of document\)", " at the end of the file", msg)
        raise TomlError(msg, line, col) from None
    except RecursionError:
        raise TomlError("values nested too deeply", 1, 1) from None
    except ValueError as e:         # e.g. an integer of over 4,300 digits (int() refuses it)
        line = next((n for n, ln in enumerate(text.split("\n"), 1)
                     if re.search(r"\d{4000}", ln)), 1)
        raise TomlError(f"a value that cannot be read ({str(e).split(';')[0]})", line, 1) from None


def check_file(text: str, file: str, schema: dict, codes: dict = RUN_CODES) -> Checked:
    """Parse TOML `text` and check it against `schema`."""
    out = Checked()
    try:
        data = parse_toml(text)
    except TomlError as e:
        out.diagnostics.append(Diagnostic(codes["unreadable"], f"not a valid TOML file: "
                                          f"{e.message}", Span(file, e.line, e.col, e.line,
                                                               e.col + 1)))
        return out
    out.values = check_table(data, schema, KeyLines(text), file, out, codes=codes)
    return out


def read_text(path: str, code: str = "E207") -> tuple[str | None, Diagnostic | None]:
    """The UTF-8 text of a run file, or a diagnostic saying why it cannot be read."""
    try:
        with open(path, "rb") as f:
            raw = f.read(16 * 1024 * 1024 + 1)
    except OSError as e:
        return None, Diagnostic(code, f"cannot read {path}: {e.strerror or e}",
                                Span(path, 1, 1, 1, 2))
    if len(raw) > 16 * 1024 * 1024:
        return None, Diagnostic(code, f"{path} is larger than 16 MiB", Span(path, 1, 1, 1, 2))
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        return None, Diagnostic(code, f"{path} is not UTF-8 text (not a TOML file)",
                                Span(path, 1, 1, 1, 2))
    if "\x00" in text:
        return None, Diagnostic(code, f"{path} contains NUL bytes (not a TOML file)",
                                Span(path, 1, 1, 1, 2))
    return text, None
