"""Positions: RMR spans carry code-point offsets (and 1-based lines counted
at `\\n`); LSP positions are a 0-based line and a column in the code units
of the encoding negotiated at `initialize` (UTF-8, UTF-16 or UTF-32).

Conversions go through offsets only, so the two line models never meet:
LSP lines end at `\\n`, `\\r\\n` or a lone `\\r` (the protocol's rule),
whatever the lexer counts. Every position the server sends or reads goes
through one `LineIndex` built with the session's encoding.
"""

from __future__ import annotations

import bisect
import re

from lsprotocol import types as T

from rmr.parser.ast import Span

UTF8, UTF16, UTF32 = "utf-8", "utf-16", "utf-32"
ENCODINGS = (UTF8, UTF16, UTF32)
_LINE_END = re.compile(r"\r\n|\r|\n")
UINTEGER_MAX = 2**31 - 1


def units(s: str, encoding: str = UTF16) -> int:
    """The length of `s` in code units of `encoding`."""
    if encoding == UTF32 or s.isascii():
        return len(s)
    if encoding == UTF16:
        return len(s) + sum(1 for ch in s if ord(ch) > 0xFFFF)
    return len(s.encode("utf-8", "surrogatepass"))


def _char_units(ch: str, encoding: str) -> int:
    o = ord(ch)
    if encoding == UTF32:
        return 1
    if encoding == UTF16:
        return 2 if o > 0xFFFF else 1
    return 1 if o < 0x80 else 2 if o < 0x800 else 3 if o < 0x10000 else 4


def choose_encoding(offered) -> str:
    """The first encoding the client offers that we know; UTF-16 (the
    protocol's default) when it offers none."""
    for e in offered or ():
        if isinstance(e, str) and e.lower() in ENCODINGS:
            return e.lower()
    return UTF16


def line_starts(text: str) -> list[int]:
    return [0] + [m.end() for m in _LINE_END.finditer(text)]


class LineIndex:
    """Offsets (code points) <-> LSP positions for one text, one encoding."""

    def __init__(self, text: str, encoding: str = UTF16, starts: list[int] | None = None):
        self.text = text
        self.encoding = encoding
        self.starts = starts if starts is not None else line_starts(text)

    def line_end(self, line0: int) -> int:
        """The offset where line `line0`'s text ends (before its line break)."""
        if line0 + 1 >= len(self.starts):
            return len(self.text)
        end = self.starts[line0 + 1]
        if self.text[end - 1] == "\n":
            end -= 1
            if end > self.starts[line0] and self.text[end - 1] == "\r":
                end -= 1
        else:
            end -= 1                 # a lone `\r`
        return end

    def line_text(self, line0: int) -> str:
        if not 0 <= line0 < len(self.starts):
            return ""
        return self.text[self.starts[line0]:self.line_end(line0)]

    def line_of(self, offset: int) -> int:
        return bisect.bisect_right(self.starts, offset) - 1

    # -- offsets <-> positions
    def position(self, offset: int) -> T.Position:
        offset = max(0, min(offset, len(self.text)))
        line0 = self.line_of(offset)
        start = self.starts[line0]
        return T.Position(line0, units(self.text[start:offset], self.encoding))

    def offset(self, pos: T.Position) -> int:
        """The offset of an LSP position. A column past the line's end means
        the end of the line; one inside a character means its start."""
        if pos.line >= len(self.starts):
            return len(self.text)
        start = self.starts[max(0, pos.line)]
        end = self.line_end(max(0, pos.line))
        want = pos.character
        if self.encoding == UTF32 or self.text.isascii():
            return min(start + want, end)
        n = 0
        for i in range(start, end):
            n += _char_units(self.text[i], self.encoding)
            if n > want:
                return i
        return end

    def range_of_offsets(self, start: int, end: int) -> T.Range:
        return T.Range(self.position(start), self.position(end))

    def range(self, span: Span) -> T.Range:
        return self.range_of_offsets(span.start, span.end)

    def full_range(self) -> T.Range:
        return T.Range(T.Position(0, 0), self.position(len(self.text)))

    def positions(self, offsets):
        """(line, character) of ascending offsets, in one pass: linear in the
        text walked, however long its lines (semantic tokens on one 70 KB
        line were quadratic when each offset re-measured its line)."""
        text, enc, starts = self.text, self.encoding, self.starts
        line0, at, col = -1, 0, 0
        for off in offsets:
            off = max(0, min(off, len(text)))
            if line0 < 0 or off < at or (line0 + 1 < len(starts) and off >= starts[line0 + 1]):
                line0 = bisect.bisect_right(starts, off) - 1
                at, col = starts[line0], 0
            col += units(text[at:off], enc)
            at = off
            yield line0, col
