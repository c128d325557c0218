"""Source positions, shared by every stage.

Lines and columns count from 1, columns in code points (as lark does);
`start`/`end` are code-point offsets into the file text. The language server
converts to LSP's 0-based UTF-16 positions at its boundary.
"""

from __future__ import annotations

import re
from importlib import resources
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Span:
    file: str
    line: int
    col: int
    end_line: int
    end_col: int
    start: int = 0
    end: int = 0

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"

    def merge(self, other: "Span") -> "Span":
        """The smallest span covering both (same file)."""
        first, last = (self, other) if self.start <= other.start else (other, self)
        end = self if self.end >= other.end else other
        return Span(self.file, first.line, first.col, end.end_line, end.end_col,
                    first.start, end.end)

    def contains(self, line: int, col: int) -> bool:
        return (self.line, self.col) <= (line, col) <= (self.end_line, self.end_col)


# Line ends, one rule for every stage (lexer, spans, excerpts, formatter, the
# language server): `\r\n`, a lone `\r` and `\n` each end a line; nothing
# else does (not `\f`, `\v`, U+0085, U+2028 or U+2029, which str.splitlines
# would also split at).
LINE_END = re.compile(r"\r\n|\r|\n")
LINE_END_BYTES = re.compile(rb"\r\n|\r|\n")


def split_lines(text: str) -> list[str]:
    """The lines of `text` without their ends ("a\\n" is ["a", ""])."""
    return LINE_END.split(text)


def line_of(text: str, n: int) -> str | None:
    """Line `n` (from 1) of `text`, or None."""
    if n < 1:
        return None
    pos = 0
    for _ in range(n - 1):
        m = LINE_END.search(text, pos)
        if m is None:
            return None
        pos = m.end()
    m = LINE_END.search(text, pos)
    return text[pos:m.start() if m else len(text)]


def stdlib_dir() -> str:
    """The directory of the shipped stdlib (rmr.stdlib, from the top-level
    stdlib/ of the tree; inside site-packages after `pip install .`)."""
    return str(resources.files("rmr.stdlib"))
