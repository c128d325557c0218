"""Printing diagnostics: for people (source line, caret, notes) and for tools
(JSON lines). Every stage's CLI output goes through here."""

from __future__ import annotations

import json
import os
import re
from typing import Callable, Iterable

from rmr.diagnostics import Diagnostic
from rmr.source import line_of

MAX_EXCERPT_FILE = 16 * 1024 * 1024 + 1
_UNSAFE = re.compile("[\x00-\x08\x0a-\x1f\x7f-\x9f\u2028\u2029\u202a-\u202e\u2066-\u2069]")

SourceLookup = Callable[[str], "str | None"]


def _read(path: str) -> str | None:
    """The text of an RMR source file, or None: excerpts are shown only from
    readable, regular, UTF-8 files without NUL bytes, so a diagnostic about
    a binary or foreign file names it but never prints what is in it."""
    try:
        if not os.path.isfile(path):
            return None
        with open(path, "rb") as f:
            data = f.read(MAX_EXCERPT_FILE + 1)
    except (OSError, ValueError):
        return None
    if len(data) > MAX_EXCERPT_FILE or b"\0" in data:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def _line(text: str | None, n: int) -> str | None:
    """Line n as the lexer counts lines (rmr.source.LINE_END)."""
    return None if text is None else line_of(text, n)


def visible(s: str) -> str:
    """`s` safe for a terminal: control characters (but tab), C1 controls,
    line and paragraph separators and bidirectional overrides are shown as
    escapes (`\\x1b`, `\\u202e`), never raw."""
    if _UNSAFE.search(s) is None:
        return s
    return _UNSAFE.sub(_escape, s)


def _escape(m) -> str:
    c = ord(m.group())
    return f"\\x{c:02x}" if c < 0x100 else f"\\u{c:04x}"


def _display(path: str) -> str:
    """Paths inside the installed stdlib read as `<stdlib>/name.rmr`."""
    from rmr.source import stdlib_dir
    base = stdlib_dir()
    if path.startswith(base + os.sep):
        return "<stdlib>/" + path[len(base) + 1:]
    return path


def no_color() -> bool:
    """The user asked for no colour (https://no-color.org: NO_COLOR set and not empty)."""
    return bool(os.environ.get("NO_COLOR"))


def console(stderr: bool = False):
    """A rich console for tables and progress bars: colour and styles on a
    terminal, none at all (no escape codes) when NO_COLOR is set."""
    from rich.console import Console
    return Console(highlight=False, soft_wrap=True, stderr=stderr,
                   **({"color_system": None} if no_color() else {}))


class Renderer:
    """Human-readable output. `sources` maps a file to its text (falls back
    to reading the file), so unsaved text can be shown too. `color` is a
    request: NO_COLOR in the environment always wins."""

    def __init__(self, sources: dict[str, str] | None = None, color: bool = False):
        self.sources = dict(sources or {})
        self.color = color and not no_color()

    def text_of(self, path: str) -> str | None:
        if path not in self.sources:
            self.sources[path] = _read(path)
        return self.sources[path]

    def _paint(self, s: str, code: str) -> str:
        return f"\x1b[{code}m{s}\x1b[0m" if self.color else s

    def render(self, d: Diagnostic) -> str:
        sev = d.severity
        head = self._paint(f"{sev}[{d.code}]", "1;31" if sev == "error" else "1;33")
        out = [f"{visible(_display(d.span.file))}:{d.span.line}:{d.span.col}: {head}: "
               f"{visible(d.message)}"]
        out.extend(self._excerpt(d.span))
        for note in d.notes:
            out.append(f"  {visible(_display(note.span.file))}:{note.span.line}:{note.span.col}: "
                       f"{self._paint('note', '1;36')}: {visible(note.message)}")
            out.extend(self._excerpt(note.span))
        return "\n".join(out)

    def _excerpt(self, span) -> list[str]:
        src = _line(self.text_of(span.file), span.line)
        if src is None:
            return []
        gutter = f"{span.line:>4} | "
        width = (span.end_col - span.col) if span.end_line == span.line else len(src) - span.col + 1
        width = max(1, width)
        # the caret sits under the character as printed: an escaped control
        # character is as wide as its escape
        lead = "".join("\t" if ch == "\t" else " " * len(visible(ch)) for ch in src[:span.col - 1])
        width = len(visible(src[span.col - 1:span.col - 1 + width])) or width
        marks = "^" + "~" * (width - 1)
        return [gutter + visible(src),
                " " * (len(gutter) - 2) + "| " + lead + self._paint(marks, "1;32")]

    def render_all(self, diags: Iterable[Diagnostic]) -> str:
        return "\n".join(self.render(d) for d in diags)


CHECK_SCHEMA_VERSION = 1        # docs/check.schema.json; bump on an incompatible change


def to_json(d: Diagnostic) -> str:
    """One JSON object per diagnostic; ranges are 1-based, end exclusive."""
    def rng(s):
        return {"start": {"line": s.line, "col": s.col}, "end": {"line": s.end_line, "col": s.end_col}}
    return json.dumps({
        "schema_version": CHECK_SCHEMA_VERSION, "file": _display(d.span.file), "range": rng(d.span), "code": d.code,
        "severity": d.severity, "message": d.message,
        "notes": [{"file": _display(n.span.file), "range": rng(n.span), "message": n.message}
                  for n in d.notes],
    }, ensure_ascii=False)


def summary(diags: list[Diagnostic]) -> str:
    errors = sum(1 for d in diags if d.is_error)
    warnings = len(diags) - errors
    parts = []
    if errors:
        parts.append(f"{errors} error{'s' if errors != 1 else ''}")
    if warnings:
        parts.append(f"{warnings} warning{'s' if warnings != 1 else ''}")
    return ", ".join(parts) if parts else "no problems"
