"""One analysed editor buffer: its text, tokens, AST and checked program.

The AST is the checker's own (`CheckedProgram.main`), so that the spans of
`var_types` and `references` are those of the statements the features walk.
"""

from __future__ import annotations

import bisect
import logging
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from lark import Token

from rmr.diagnostics import Diagnostic
from rmr.parser import ast as A
from rmr.parser.parse import lex, parse
from rmr.lsp.positions import UTF16, LineIndex
from rmr.typecheck import CheckedProgram
from rmr.typecheck.checker import check_program

log = logging.getLogger(__name__)
ReadFile = Callable[[str], "str | None"]


@dataclass
class Analysis:
    uri: str
    path: str                        # the file name the spans carry
    text: str
    index: LineIndex
    program: A.Program
    checked: CheckedProgram | None   # None only if the checker failed (a bug, logged)
    diagnostics: list[Diagnostic]    # of this file only
    # whether a rename or fix may change a file (the server: inside the workspace, not the stdlib)
    editable: Callable[[str], bool] = field(default=lambda path: True, repr=False)
    _indexes: dict[str, LineIndex] = field(default_factory=dict, repr=False)
    _tokens: list[Token] | None = field(default=None, repr=False)
    _token_starts: list[int] = field(default_factory=list, repr=False)

    @property
    def tokens(self) -> list[Token]:
        """The significant tokens, lexed on first use (diagnostics need none)."""
        if self._tokens is None:
            self._tokens = lex(self.text, self.path).tokens
            self._token_starts = [t.start_pos for t in self._tokens]
        return self._tokens

    # -- files of the program
    def is_here(self, file: str) -> bool:
        return file == self.path

    def uri_of(self, file: str) -> str:
        if file == self.path:
            return self.uri
        return Path(os.path.abspath(file)).as_uri()

    def index_of(self, file: str) -> LineIndex | None:
        if file == self.path:
            return self.index
        if file not in self._indexes:
            for m in self.checked.modules if self.checked else ():
                if m.path == file:
                    self._indexes[file] = LineIndex(m.program.text, self.index.encoding)
                    break
            else:
                return None
        return self._indexes[file]

    def modules(self):
        return self.checked.modules if self.checked else ()

    # -- tokens
    def token_at(self, offset: int) -> Token | None:
        """The token under the cursor; a cursor right after a word is on it."""
        tokens = self.tokens
        i = bisect.bisect_right(self._token_starts, offset) - 1
        near = [tokens[j] for j in (i, i - 1) if 0 <= j < len(tokens)
                and tokens[j].start_pos <= offset <= tokens[j].end_pos]
        for t in near:
            if t.type in ("NAME", "VAR"):
                return t
        return near[0] if near else None

    def token_index(self, tok: Token) -> int:
        self.tokens         # lexes if needed
        return bisect.bisect_left(self._token_starts, tok.start_pos)

    def statement_tokens(self, offset: int) -> tuple[int, int]:
        """Token index range [lo, hi) of the statement around `offset`: from
        after the previous `.` to its own `.` (included), complete or not."""
        tokens = self.tokens
        i = bisect.bisect_left(self._token_starts, offset)
        lo = i
        while lo > 0 and tokens[lo - 1].type != "DOT":
            lo -= 1
        hi = i
        while hi < len(tokens) and tokens[hi].type != "DOT":
            hi += 1
        return lo, min(hi + 1, len(tokens))

    def statement_at(self, offset: int) -> A.Statement | None:
        for s in self.program.statements:
            if s.span.start <= offset <= s.span.end:
                return s
        return None


def analyze(text: str, path: str, uri: str, read_file: ReadFile | None = None,
            encoding: str = UTF16, resolve=None) -> Analysis:
    """The full analysis of a text (the incremental one must agree with it)."""
    checked: CheckedProgram | None
    try:
        program, diags = parse(text, path)
        checked = check_program(program, diags, read_file=read_file, resolve=resolve)
        program = checked.main
        diags = list(checked.diagnostics)
    except Exception:            # noqa: BLE001 - the editor must keep working
        log.exception("the checker failed on %s; falling back to syntax only", path)
        checked = None
        program, diags = parse(text, path)
    if program is None:
        program, _ = parse(text, path)
    own = [d for d in diags if d.span.file == path]
    return Analysis(uri, path, text, LineIndex(text, encoding), program, checked, own)
