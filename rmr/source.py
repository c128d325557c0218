"""Source positions, shared by every stage.

Lines and columns count from 1, columns in code points (as lark does);
`start`/`end` are code-point offsets into the file text. The language server
converts to LSP's 0-based UTF-16 positions at its boundary.
"""

from __future__ import annotations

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
