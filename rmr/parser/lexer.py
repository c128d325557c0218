"""The RMR lexer.

Terminals are defined once, in grammar.lark; this module compiles them into
one maximal-munch scanner that also keeps comments (for the formatter and
the language server) and recovers from lexical errors: an invalid
character, an unterminated string or block comment is reported and skipped,
and lexing goes on.

Lines end at `\n`, `\r\n` or a lone `\r` (rmr.source.LINE_END), as in every
other stage; no token but whitespace and block comments spans a line end.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from lark import Token

from rmr.diagnostics import Diagnostic
from rmr.parser.ast import Comment, Span
from rmr.source import LINE_END

SKIP = {"WS"}
COMMENTS = {"LINE_COMMENT", "BLOCK_COMMENT"}


@dataclass(frozen=True, slots=True)
class LexResult:
    tokens: list[Token]          # significant tokens only, with positions
    comments: list[Comment]
    diagnostics: list[Diagnostic]


class Lexer:
    def __init__(self, terminals):
        keywords: dict[str, str] = {}
        patterns: list[tuple[str, str]] = []
        for term in terminals:
            regexp = term.pattern.to_regexp()
            if term.pattern.type == "str" and re.fullmatch(r"[a-z]+", term.pattern.value):
                keywords[term.pattern.value] = term.name
                continue
            patterns.append((term.name, regexp))
        # Longest literal/pattern first among the punctuation; comments before
        # `/`; floats before ints. Python's alternation is first-match, so
        # order the alternatives so that first match is the longest match.
        order = ["WS", "LINE_COMMENT", "BLOCK_COMMENT", "STRING", "FLOAT", "INT",
                 "LOLLI", "IMPLIES", "NE", "LE", "GE", "NAME", "VAR"]
        rank = {name: i for i, name in enumerate(order)}
        patterns.sort(key=lambda p: rank.get(p[0], len(order)))
        self.keywords = keywords
        self.master = re.compile("|".join(f"(?P<{n}>{r})" for n, r in patterns))
        self.names = {name for name, _ in patterns} | set(keywords.values())

    def lex(self, text: str, file: str) -> LexResult:
        comments: list[Comment] = []
        diags: list[Diagnostic] = []
        tokens = list(self.scan(text, file, comments, diags))
        return LexResult(tokens, comments, diags)

    def scan(self, text: str, file: str, comments: list, diags: list):
        """The significant tokens of `text`, one at a time (so a parser can
        drop them as it goes); comments and lexical diagnostics are appended
        to the lists given, in order, by the time the token after them is
        produced."""
        match = self.master.match
        keywords = self.keywords
        pos = 0
        line = 1
        line_start = 0
        n = len(text)
        while pos < n:
            m = match(text, pos)
            if m is None:
                ch = text[pos]
                col = pos - line_start + 1
                if ch == '"':
                    eol = LINE_END.search(text, pos)
                    end = n if eol is None else eol.start()
                    diags.append(Diagnostic(
                        "E002", "unterminated string: the line ends before the closing `\"`",
                        Span(file, line, col, line, col + (end - pos), pos, end)))
                    pos = end
                    continue
                shown = repr(ch) if not ch.isprintable() else f"`{ch}`"
                diags.append(Diagnostic(
                    "E001", f"invalid character {shown} (U+{ord(ch):04X})",
                    Span(file, line, col, line, col + 1, pos, pos + 1)))
                if ch == "\n":
                    line += 1
                    line_start = pos + 1
                pos += 1
                continue
            kind = m.lastgroup
            if kind == "SLASH" and text.startswith("/*", pos):
                m = None
                col = pos - line_start + 1
                diags.append(Diagnostic(
                    "E003", "unterminated block comment: `/*` is never closed by `*/`",
                    Span(file, line, col, line, col + 2, pos, pos + 2)))
                comments.append(Comment(text[pos:], Span(file, line, col, line, col, pos, n)))
                break
            value = m.group()
            end = m.end()
            col = pos - line_start + 1
            newlines = value.count("\n")
            last_end = value.rfind("\n") + 1           # offset in value after the last line end
            if "\r" in value:                          # rare: count `\r\n` once, a lone `\r` too
                ends = [m.end() for m in LINE_END.finditer(value)]
                newlines, last_end = len(ends), ends[-1]
            if newlines:
                end_line = line + newlines
                end_col = end - (pos + last_end) + 1
            else:
                end_line = line
                end_col = col + len(value)
            if kind in SKIP:
                pass
            elif kind in COMMENTS:
                comments.append(Comment(value, Span(file, line, col, end_line, end_col, pos, end)))
            else:
                if kind == "NAME":
                    kind = keywords.get(value, "NAME")
                yield Token(kind, value, pos, line, col, end_line, end_col, end)
            if newlines:
                line = end_line
                line_start = pos + last_end
            pos = end
