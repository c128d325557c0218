"""Positions: RMR spans count lines from 1 and columns in code points from 1;
LSP counts lines from 0 and columns in UTF-16 code units. Lines end at `\\n`
(as in the lexer; a `\\r` before it is part of the line)."""

from __future__ import annotations

import bisect
import re

from lsprotocol import types as T

from rmr.parser.ast import Span


def _utf16_len(s: str) -> int:
    return len(s) + sum(1 for ch in s if ord(ch) > 0xFFFF)


class LineIndex:
    def __init__(self, text: str):
        self.text = text
        self.starts = [0] + [m.end() for m in re.finditer("\n", text)]

    def line_text(self, line0: int) -> str:
        if line0 >= len(self.starts):
            return ""
        start = self.starts[line0]
        end = self.starts[line0 + 1] - 1 if line0 + 1 < len(self.starts) else len(self.text)
        return self.text[start:end]

    # -- offsets (code points) <-> LSP positions
    def position(self, offset: int) -> T.Position:
        offset = max(0, min(offset, len(self.text)))
        line0 = bisect.bisect_right(self.starts, offset) - 1
        start = self.starts[line0]
        return T.Position(line0, _utf16_len(self.text[start:offset]))

    def offset(self, pos: T.Position) -> int:
        """The code-point offset of an LSP position, clamped to the text."""
        if pos.line >= len(self.starts):
            return len(self.text)
        start = self.starts[max(0, pos.line)]
        line = self.line_text(max(0, pos.line))
        units = 0
        for i, ch in enumerate(line):
            if units >= pos.character:
                return start + i
            units += 2 if ord(ch) > 0xFFFF else 1
        return start + len(line)

    # -- spans (line, col from 1, code points) -> LSP ranges
    def point(self, line: int, col: int) -> T.Position:
        text = self.line_text(line - 1)
        return T.Position(max(0, line - 1), _utf16_len(text[:max(0, col - 1)]))

    def range(self, span: Span) -> T.Range:
        return T.Range(self.point(span.line, span.col), self.point(span.end_line, span.end_col))

    def range_of_offsets(self, start: int, end: int) -> T.Range:
        return T.Range(self.position(start), self.position(end))

    def full_range(self) -> T.Range:
        return T.Range(T.Position(0, 0), self.position(len(self.text)))


def utf16_len(s: str) -> int:
    return _utf16_len(s)
