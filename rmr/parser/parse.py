"""Parsing: text -> `Program` plus diagnostics, never an exception.

The driver feeds lark's LALR interactive parser one statement at a time.
On a syntax error it reports what was expected in the user's words, then
skips to the next `.` (or, when a `.` is missing at a line end, ends the
statement there) and goes on, so one run reports every syntax error.
"""

from __future__ import annotations

import bisect
import contextvars
import functools
import gc
from importlib import resources

from lark import Lark, Token, Transformer
from lark.grammar import Rule
from lark.parse_tree_builder import ExpandSingleChild
from lark.parsers.lalr_analysis import Shift
from lark.exceptions import UnexpectedInput

from rmr.diagnostics import Diagnostic, Note
from rmr.parser import ast as A
from rmr.parser.ast import Span
from rmr.parser.lexer import Lexer
from rmr.source import LINE_END_BYTES

# The front end holds about 1.6 KB per statement at its peak (AST, types,
# lowering; bench/bench_bigfile.py), so the densest source (6-byte facts)
# of this size stays well under 1 GB. It bounds a program's files together
# (the checker adds up the includes), not only each file.
MAX_FILE_BYTES = 2 * 1024 * 1024
INT_MIN, INT_MAX = -(2**31), 2**31 - 1
# Nesting limits (docs/language.md, "Limits"). Every later stage walks the
# AST recursively, so the parser refuses a statement nested deeper than
# this (E011): each walk then stays far below Python's recursion limit.
MAX_EXPR_NESTING = 200          # operators on the path from an argument to a leaf
MAX_COMP_NESTING = 8            # comprehensions inside comprehensions (the bytecode's limit)

# How each terminal reads in a message.
HUMAN = {
    "DOT": "`.`", "COMMA": "`,`", "LPAR": "`(`", "RPAR": "`)`", "LBRACE": "`{`",
    "RBRACE": "`}`", "BAR": "`|`", "BANG": "`!`", "QUESTION": "`?`",
    "LOLLI": "`-o`", "IMPLIES": "`:-`", "EQ": "`=`", "NE": "`!=`", "LT": "`<`",
    "LE": "`<=`", "GT": "`>`", "GE": "`>=`", "PLUS": "`+`", "MINUS": "`-`",
    "STAR": "`*`", "SLASH": "`/`", "PERCENT": "`%`",
    "NAME": "a name", "VAR": "a variable", "INT": "a number", "FLOAT": "a number",
    "STRING": "a string", "INCLUDE": "`include`", "TYPE": "`type`",
    "ACTION": "`action`", "ENSURES": "`ensures`", "ASSERT": "`assert`",
    "TRUE": "`true`", "FALSE": "`false`", "AND": "`and`", "OR": "`or`", "NOT": "`not`",
    "$END": "the end of the file",
}
EXPR_START = {"VAR", "NAME", "INT", "FLOAT", "STRING", "TRUE", "FALSE", "LPAR", "MINUS", "NOT"}
OPERATORS = {"EQ", "NE", "LT", "LE", "GT", "GE", "PLUS", "MINUS", "STAR", "SLASH",
             "PERCENT", "AND", "OR"}


@functools.lru_cache(maxsize=1)
def grammar_text() -> str:
    return resources.files("rmr.parser").joinpath("grammar.lark").read_text(encoding="utf-8")


@functools.lru_cache(maxsize=1)
def _lark() -> Lark:
    return Lark(grammar_text(), parser="lalr", lexer="basic", transformer=_Build(),
                maybe_placeholders=False)


@functools.lru_cache(maxsize=1)
def _lexer() -> Lexer:
    return Lexer(_lark().terminals)


def lex(text: str, file: str = "<input>"):
    return _lexer().lex(text, file)


def decode_source(data: bytes, file: str) -> tuple[str | None, list[Diagnostic]]:
    """Bytes -> text, or a clean diagnostic for binary, non-UTF-8 or huge input."""
    if len(data) > MAX_FILE_BYTES:
        return None, [Diagnostic("E006", f"file is larger than {MAX_FILE_BYTES} bytes (2 MiB), the "
                                 "limit for a program's source", Span(file, 1, 1, 1, 1))]
    if b"\x00" in data:
        off = data.index(b"\x00")
        return None, [Diagnostic("E005", f"file contains a NUL byte at offset {off}; "
                                 "it looks binary, not RMR source", _byte_span(data, off, file))]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        return None, [Diagnostic("E005", f"file is not valid UTF-8 (byte 0x{data[e.start]:02x} "
                                 f"at offset {e.start})", _byte_span(data, e.start, file))]
    if text.startswith("\ufeff"):
        text = text[1:]
    return text, []


def _byte_span(data: bytes, off: int, file: str) -> Span:
    ends = [m.end() for m in LINE_END_BYTES.finditer(data, 0, off)]
    line = len(ends) + 1
    col = off - (ends[-1] if ends else 0) + 1
    return Span(file, line, col, line, col + 1, off, off + 1)


def parse_file(path: str, display: str | None = None) -> tuple[A.Program | None, list[Diagnostic]]:
    """Read and parse one file. Unreadable files are the caller's concern."""
    with open(path, "rb") as f:
        data = f.read(MAX_FILE_BYTES + 1)
    name = display or path
    text, diags = decode_source(data, name)
    if text is None:
        return None, diags
    return parse(text, name)


def parse(text: str, file: str = "<input>") -> tuple[A.Program, list[Diagnostic]]:
    return _parse(text, file, fast=True)


def parse_reference(text: str, file: str = "<input>") -> tuple[A.Program, list[Diagnostic]]:
    """`parse` without the fast path: every statement goes through lark's
    interactive parser. The fast path's specification (tests compare them)."""
    return _parse(text, file, fast=False)


def _parse(text: str, file: str, fast: bool) -> tuple[A.Program, list[Diagnostic]]:
    # The cyclic collector would re-scan the growing AST over and over (a
    # third of the time on a large file); an AST has no cycles to collect, so
    # it is paused while the tree is built and the previous setting restored.
    paused = gc.isenabled()
    gc.disable()
    try:
        return _parse_tree(text, file, fast)
    finally:
        if paused:
            gc.enable()


def _parse_tree(text: str, file: str, fast: bool) -> tuple[A.Program, list[Diagnostic]]:
    # Tokens are parsed a chunk of whole statements at a time and dropped:
    # memory holds the AST, never every token of a large file. Statements
    # parse independently (each from the start state, recovery stops at a
    # `.`), so chunking at a `.` changes nothing.
    comments: list[A.Comment] = []
    lex_diags: list[Diagnostic] = []
    diags: list[Diagnostic] = []
    lexical: list[int] = []                  # starts of lexical errors, sorted
    seen = 0
    token = _CTX.set(_Ctx(file, diags))
    statements = []
    try:
        for chunk in _chunks(_lexer().scan(text, file, comments, lex_diags), file, lex_diags):
            for d in lex_diags[seen:]:
                bisect.insort(lexical, d.span.start)
            seen = len(lex_diags)
            statements.extend(s for s in _statements(chunk, file, diags, lexical, fast)
                              if s is not None)
    finally:
        _CTX.reset(token)
    statements = _attach_docs(statements, comments)
    return A.Program(file, tuple(statements), tuple(comments), text), lex_diags + diags


CHUNK_TOKENS = 4096
MAX_SYNTAX_ERRORS = 200             # worded in full; past them bad statements are only skipped
MAX_STATEMENT_TOKENS = 100_000      # docs/language.md, "Limits" (E019)


def _chunks(tokens, file: str, lex_diags: list[Diagnostic]):
    """Lists of at least CHUNK_TOKENS tokens ending at a `.` (the last
    chunk: whatever remains). A statement of more than MAX_STATEMENT_TOKENS
    tokens is reported (E019) and skipped to its `.`, which bounds a chunk."""
    buf: list[Token] = []
    stmt = 0                                  # where the current statement starts in buf
    for tok in tokens:
        buf.append(tok)
        if tok.type == "DOT":
            stmt = len(buf)
            if stmt >= CHUNK_TOKENS:
                yield buf
                buf, stmt = [], 0
        elif len(buf) - stmt > MAX_STATEMENT_TOKENS:
            first = buf[stmt]
            lex_diags.append(Diagnostic(
                "E019", f"statement longer than {MAX_STATEMENT_TOKENS:,} tokens; it is skipped "
                "up to its `.`", Span(file, first.line, first.column, first.end_line,
                                       first.end_column, first.start_pos, first.end_pos)))
            del buf[stmt:]
            for tok in tokens:
                if tok.type == "DOT":
                    break
    if buf:
        yield buf


# ------------------------------------------------------------------ driver

def _statements(tokens: list[Token], file: str, diags: list[Diagnostic], lexical: list[int],
                fast: bool = True) -> list:
    """One result per statement (None for a statement whose callbacks
    rejected it), reporting the syntax errors. With `fast`, statements
    that parse cleanly go through `_fast_run`; a statement that does not
    is parsed again from its first token by `_reference_statement`."""
    out: list = []
    i, n = 0, len(tokens)
    ctx = _CTX.get()
    while i < n:
        if fast:
            i = _fast_run(tokens, i, n, diags, out)
            if i >= n:
                break
        if ctx.syntax_errors >= MAX_SYNTAX_ERRORS:
            # Wording a syntax error costs lark's `accepts` (a parser copy per
            # terminal); past the limit a bad statement is only skipped.
            if ctx.syntax_errors == MAX_SYNTAX_ERRORS:
                ctx.syntax_errors += 1
                diags.append(Diagnostic("E004", f"more than {MAX_SYNTAX_ERRORS} syntax errors; "
                                        "statements that do not parse are skipped from here on "
                                        "without a message", _tok_span(tokens[i], file)))
            while i < n and tokens[i].type != "DOT":
                i += 1
            i += 1
            continue
        before = len(diags)
        i = _reference_statement(tokens, i, file, diags, lexical, out)
        ctx.syntax_errors += len(diags) > before
    return out


def _reference_statement(tokens: list[Token], i: int, file: str, diags: list[Diagnostic],
                         lexical: list[int], out: list) -> int:
    """Parse the statement at tokens[i] with lark's interactive parser,
    appending its result to `out` and reporting its syntax error; return
    where the next statement starts. A syntax error in a statement that
    holds a lexical error is not reported: the lexical error already
    explains it."""
    n = len(tokens)

    def explained(start: int, i: int) -> bool:
        lo = tokens[start].start_pos
        hi = tokens[i].start_pos if i < len(tokens) else len(tokens) and tokens[-1].end_pos
        k = bisect.bisect_left(lexical, lo)
        return k < len(lexical) and lexical[k] <= hi

    ip = _lark().parse_interactive()
    _CTX.get().new_statement()
    start = i
    failed = False
    while i < n:
        tok = tokens[i]
        try:
            ip.feed_token(tok)
        except UnexpectedInput:
            prev = tokens[i - 1] if i > start else None
            choices = _expected(ip)
            if (prev is not None and tok.line > prev.end_line and "DOT" in choices):
                # A statement ended at a line end without its `.`.
                diags.append(Diagnostic("E007", "expected `.` to end the statement",
                                        _after(prev, file)))
                tree = _reparse(tokens[start:i] + [_dot_after(prev)])
                if tree is not None:
                    out.append(tree)
                return i          # restart at tok, which starts a statement
            if not explained(start, i):
                diags.append(_syntax_error(tokens, start, i, choices, file))
            failed = True
            break
        i += 1
        if tok.type == "DOT":
            break
    if failed:
        while i < n and tokens[i].type != "DOT":
            i += 1
        return i + 1
    if tokens[i - 1].type != "DOT":
        if not explained(start, n):
            diags.append(_syntax_error(tokens, start, n, _expected(ip), file))
        return i
    tree = _finish(ip)
    if tree is not None:
        out.append(tree)
    return i


# The fast path. lark's `ParserState.feed_token` is the reference LALR
# driver; `_fast_run` is the same automaton (lark's own parse table and the
# very callbacks lark built from `_Build`) without its per-token overhead.
# A statement's run is deterministic, so where the reference would parse a
# statement without error, `_fast_run` makes the same shifts and
# reductions, calling the same callbacks with the same children, in the
# same order. At the first statement that hits an error (or the end of the
# tokens before its `.`), it undoes that statement's side effects (the
# diagnostics its callbacks added) and hands it to `_reference_statement`,
# so every syntax error is still found and worded by the reference path.

class _Tables:
    __slots__ = ("actions", "rules", "start", "end", "chains")

    def __init__(self, actions, rules, start, end):
        self.actions = actions     # state -> {terminal: code}; code >= 0 shifts to
        self.rules = rules         # state code, code < 0 reduces rules[~code]
        self.start = start
        self.end = end
        # terminal -> {below * len(actions) + top: (top', code')}, filled as met:
        # see `_unit_chain`.
        self.chains = {t: {} for row in actions for t in row}


def _unit_chain(tables: _Tables, below: int, top: int, t: str) -> tuple:
    """Where a run of one-child `?rule` reductions ends. With `top` on the
    stack above `below` and lookahead `t`, while the action is such a
    reduction, it replaces `top` by the goto from `below` (which stays, as
    the stack's height does); return the last `top` and the action that
    ends the run. A function of (below, top, t) only, so `_fast_run`
    remembers it."""
    actions, rules = tables.actions, tables.rules
    code = actions[top].get(t)
    while code is not None and code < 0 and rules[~code][1] is None:
        top = rules[~code][2][below]
        code = actions[top].get(t)
    return top, code


@functools.lru_cache(maxsize=1)
def _tables() -> _Tables:
    """lark's parse table re-encoded for `_fast_run`: terminal names as
    plain `str` keys, a reduction as (size, callback, goto by state).
    A one-child `?rule` reduction, whose callback (`ExpandSingleChild`)
    returns that child unchanged, has callback None: the driver only
    changes the state."""
    inner = _lark().parser.parser.parser       # lark's _Parser: the table and callbacks
    table, callbacks = inner.parse_table, inner.callbacks
    assert all(isinstance(r, Rule) for r in callbacks)    # no terminal callbacks
    nstates = max(table.states) + 1
    assert sorted(table.states) == list(range(nstates))
    goto: dict[str, list] = {}
    for state, row in table.states.items():
        for sym, (action, arg) in row.items():
            if not sym.isupper():
                assert action is Shift
                goto.setdefault(str(sym), [None] * nstates)[state] = arg
    rules: list = []
    index: dict = {}
    actions: list = [None] * nstates
    for state, row in table.states.items():
        codes = {}
        for sym, (action, arg) in row.items():
            if not sym.isupper():
                continue
            if action is Shift:
                assert sym != "$END"
                codes[str(sym)] = arg
            else:
                if arg not in index:
                    size = len(arg.expansion)
                    cb = callbacks[arg]
                    if size == 1 and type(cb) is ExpandSingleChild:
                        cb = None
                    index[arg] = len(rules)
                    rules.append((size, cb, goto[str(arg.origin.name)]))
                codes[str(sym)] = ~index[arg]
        actions[state] = codes
    return _Tables(actions, rules, table.start_states["start"], table.end_states["start"])


def _fast_run(tokens: list[Token], i: int, n: int, diags: list[Diagnostic], out: list) -> int:
    """Parse statements from tokens[i] while they parse cleanly, appending
    their results to `out`; return the index of the first statement that
    does not (its callbacks' diagnostics removed again), or n."""
    tables = _tables()
    actions, rules, start_state, end_state = tables.actions, tables.rules, tables.start, tables.end
    chains, nstates = tables.chains, len(actions)
    ctx = _CTX.get()
    while i < n:
        start = i
        mark = len(diags)
        ctx.new_statement()
        states = [start_state]
        values: list = []
        done = False
        while i < n:
            tok = tokens[i]
            t = tok.type
            i += 1
            code = actions[states[-1]].get(t)
            while True:
                if code is None:
                    del diags[mark:]
                    return start
                if code >= 0:
                    states.append(code)
                    values.append(tok)
                    break
                size, cb, goto = rules[~code]
                if cb is None:                 # a run of one-child `?rule` reductions
                    key = states[-2] * nstates + states[-1]
                    hit = chains[t].get(key)
                    if hit is None:
                        hit = chains[t][key] = _unit_chain(tables, states[-2], states[-1], t)
                    states[-1], code = hit
                    continue
                if size:
                    children = values[-size:]
                    del values[-size:]
                    del states[-size:]
                else:
                    children = []
                values.append(cb(children))
                states.append(goto[states[-1]])
                code = actions[states[-1]].get(t)
            if t == "DOT":
                done = True
                break
        if not done:
            del diags[mark:]
            return start
        while True:                            # feed the end of the statement
            code = actions[states[-1]].get("$END")
            if code is None or code >= 0:
                del diags[mark:]
                return start
            size, cb, goto = rules[~code]
            if cb is None:
                states[-1] = goto[states[-2]]
            else:
                if size:
                    children = values[-size:]
                    del values[-size:]
                    del states[-size:]
                else:
                    children = []
                values.append(cb(children))
                states.append(goto[states[-1]])
            if states[-1] == end_state:
                out.append(values[-1])
                break
    return i


def _finish(ip):
    try:
        return ip.feed_eof()
    except UnexpectedInput:
        return None


def _reparse(tokens: list[Token]):
    """Parse one statement's tokens afresh (after a recovered error)."""
    ip = _lark().parse_interactive()
    _CTX.get().new_statement()
    try:
        for tok in tokens:
            ip.feed_token(tok)
        return ip.feed_eof()
    except UnexpectedInput:
        return None


def _dot_after(tok: Token) -> Token:
    return Token("DOT", ".", tok.end_pos, tok.end_line, tok.end_column, tok.end_line,
                 tok.end_column, tok.end_pos)


def _expected(ip) -> set[str]:
    """Terminals that can really come next (exact, unlike the LALR table's
    merged lookaheads); used on the error path only."""
    return set(ip.accepts())


def _after(tok: Token, file: str) -> Span:
    return Span(file, tok.end_line, tok.end_column, tok.end_line, tok.end_column + 1,
                tok.end_pos, tok.end_pos)


def _tok_span(tok: Token, file: str) -> Span:
    return Span(file, tok.line, tok.column, tok.end_line, tok.end_column, tok.start_pos, tok.end_pos)


def _describe(tok: Token | None) -> str:
    if tok is None:
        return "the end of the file"
    if tok.type in ("NAME", "VAR", "INT", "FLOAT", "STRING"):
        return f"`{tok.value}`"
    return HUMAN.get(tok.type, f"`{tok.value}`")


def _expected_words(choices: set[str]) -> str:
    words: list[str] = []
    seen = set()
    if {"VAR", "NAME", "INT"} <= choices:
        words.append("an expression")
        choices = choices - EXPR_START
    if choices & OPERATORS and len(choices & OPERATORS) > 3:
        words.append("an operator")
        choices = choices - OPERATORS
    for c in sorted(choices, key=_choice_order):
        w = HUMAN.get(c, c)
        if w not in seen:
            seen.add(w)
            words.append(w)
    if not words:
        return "nothing more"
    if len(words) == 1:
        return words[0]
    return ", ".join(words[:-1]) + " or " + words[-1]


_ORDER = ["RPAR", "COMMA", "DOT", "LOLLI", "IMPLIES", "RBRACE", "BAR", "LPAR"]


def _choice_order(c: str):
    return (_ORDER.index(c) if c in _ORDER else len(_ORDER), c)


def _open_brackets(tokens: list[Token], start: int, end: int):
    """The unclosed brackets before tokens[end], innermost last, each with
    what it opens ("the argument list of `location`", ...)."""
    stack: list[tuple[Token, str]] = []
    for j in range(start, end):
        t = tokens[j]
        if t.type == "LPAR":
            before = tokens[j - 1] if j > start else None
            if before is not None and before.type == "NAME":
                what = f"the argument list of `{before.value}`"
            elif before is not None and before.type == "ASSERT":
                what = "the arguments of `assert`"
            else:
                what = "the parenthesis"
            stack.append((t, what))
        elif t.type == "LBRACE":
            stack.append((t, "the comprehension"))
        elif t.type in ("RPAR", "RBRACE") and stack:
            stack.pop()
    return stack


def _syntax_error(tokens, start, i, choices, file) -> Diagnostic:
    tok = tokens[i] if i < len(tokens) else None
    prev = tokens[i - 1] if i > start else None
    span = _tok_span(tok, file) if tok is not None else (
        _after(prev, file) if prev is not None else Span(file, 1, 1, 1, 1))
    found = _describe(tok)
    # A capitalised name used as a predicate: `Location(R, s)`.
    if tok is not None and tok.type == "LPAR" and prev is not None and prev.type == "VAR":
        return Diagnostic("E047", f"`{prev.value}` starts with an uppercase letter, so it is a "
                          "variable; predicate and action names start with a lowercase letter",
                          _tok_span(prev, file))
    if i == start:
        return Diagnostic("E004", "expected a statement (a fact, a rule, `type`, `?goal`, "
                          f"`assert` or `include`), found {found}", span)
    stack = _open_brackets(tokens, start, i)
    if stack:
        opener, what = stack[-1]
        closer = "RPAR" if opener.type == "LPAR" else "RBRACE"
        if closer in choices:
            others = choices - {closer}
            lead = "`,` or " if "COMMA" in others else ""
            msg = f"expected {lead}{HUMAN[closer]} to close {what}, found {found}"
            note = (Note(_tok_span(opener, file), f"{what} opens here"),)
            return Diagnostic("E004", msg, span, note)
    if not stack and "DOT" in choices and (choices & {"LOLLI", "IMPLIES", "COMMA"}):
        return Diagnostic("E004", f"expected `,`, `-o`, `:-` or `.` to end the statement, "
                          f"found {found}", span)
    if not stack and choices == {"DOT"}:
        return Diagnostic("E004", f"expected `.` to end the statement, found {found}", span)
    return Diagnostic("E004", f"expected {_expected_words(choices)}, found {found}", span)


# ------------------------------------------------------------------ tokens -> AST
#
# The AST is built by callbacks run inside the LALR parser (no parse tree is
# materialised). A node's span runs from its first child to its last.

_CTX: contextvars.ContextVar = contextvars.ContextVar("rmr_parse_ctx")


class _Ctx:
    __slots__ = ("file", "diags", "depth", "too_deep", "syntax_errors")

    def __init__(self, file, diags):
        self.file = file
        self.diags = diags
        self.syntax_errors = 0
        self.depth: dict[int, tuple] = {}      # id(node) -> (node, nesting), this statement
        self.too_deep = None                   # the first E011/E013 of this statement

    def new_statement(self):
        self.depth.clear()
        self.too_deep = None


def _nesting(node) -> int:
    hit = _CTX.get().depth.get(id(node))
    return hit[1] if hit is not None and hit[0] is node else 0


def _nested(node, depth: int, limit: int, code: str, what: str):
    """Record `node`'s nesting; the first node of a statement past `limit`
    is reported, and the statement is dropped when it ends."""
    ctx = _CTX.get()
    ctx.depth[id(node)] = (node, depth)
    if depth > limit and ctx.too_deep is None:
        ctx.too_deep = Diagnostic(code, what, node.span)
    return node


def _statement(node):
    """A finished statement, or None when it nests too deeply."""
    ctx = _CTX.get()
    if ctx.too_deep is not None:
        ctx.diags.append(ctx.too_deep)
        ctx.new_statement()
        return None
    ctx.new_statement()
    return node


class _Seq(tuple):
    """A list-like intermediate (args, params, body...) that knows its span."""
    span: Span

    def __new__(cls, items, span):
        obj = super().__new__(cls, items)
        obj.span = span
        return obj


class _Params(_Seq):
    pass


class _Ensures(_Seq):
    pass


class _Args(_Seq):
    pass


class _Body(_Seq):
    pass


class _Head(_Seq):
    pass


class _Vars(_Seq):
    pass


class _ActionKw:
    __slots__ = ("span",)

    def __init__(self, span):
        self.span = span


def _sp(x) -> Span:
    if isinstance(x, Token):                   # _tok_span(x, file), inlined
        return Span(_CTX.get().file, x.line, x.column, x.end_line, x.end_column,
                    x.start_pos, x.end_pos)
    return x.span


def _over(first, last) -> Span:
    """The span from `first`'s start to `last`'s end: `_sp(first)` and
    `_sp(last)` combined, without building either."""
    if isinstance(first, Token):
        file, line, col, start = _CTX.get().file, first.line, first.column, first.start_pos
    else:
        a = first.span
        file, line, col, start = a.file, a.line, a.col, a.start
    if isinstance(last, Token):
        return Span(file, line, col, last.end_line, last.end_column, start, last.end_pos)
    b = last.span
    return Span(file, line, col, b.end_line, b.end_col, start, b.end)


def _error(code, message, span, notes=()):
    _CTX.get().diags.append(Diagnostic(code, message, span, tuple(notes)))


class _Build(Transformer):
    """LALR callbacks: one method per grammar rule (see grammar.lark)."""

    def start(self, c):
        return _statement(c[0])

    def include_stmt(self, c):
        return A.Include(_unquote(c[1].value), _over(c[0], c[-1]), _sp(c[1]))

    def type_decl(self, c):
        is_action = any(isinstance(k, _ActionKw) for k in c)
        name = next(k for k in c if isinstance(k, Token) and k.type == "NAME")
        params = next((k for k in c if isinstance(k, _Params)), ())
        ensures = next((k for k in c if isinstance(k, _Ensures)), ())
        return A.TypeDecl(name.value, tuple(params), is_action, tuple(ensures),
                          _over(c[0], c[-1]), _sp(name))

    def action_kw(self, c):
        return _ActionKw(_sp(c[0]))

    def params(self, c):
        items = [k for k in c if isinstance(k, A.Param)]
        return _Params(items, _over(c[0], c[-1]))

    def ident(self, c):
        return c[0]

    def param(self, c):
        type_tok = c[0]
        var = None
        if type_tok.type == "VAR":
            _error("E047", f"`{type_tok.value}` is written like a variable; type names are "
                   "lowercase (robot, int, float, bool, atom, area, string)", _sp(type_tok))
        if len(c) > 1:
            vtok = c[1]
            if vtok.type != "VAR":
                _error("E047", f"parameter name `{vtok.value}` must be a variable "
                       f"(start it with an uppercase letter: `{vtok.value.capitalize()}`)",
                       _sp(vtok))
            var = vtok.value
        return A.Param(type_tok.value, var, _over(c[0], c[-1]))

    def ensures(self, c):
        return _Ensures([k for k in c if isinstance(k, A.Atom)], _over(c[0], c[-1]))

    def goal_stmt(self, c):
        return A.Fact(c[1], "goal", _over(c[0], c[-1]))

    def assert_stmt(self, c):
        args = [k for k in c if not isinstance(k, Token)
                or k.type not in ("ASSERT", "LPAR", "RPAR", "COMMA", "DOT")]
        start, finish, deadline, violation = args
        return A.Assertion(start, finish, deadline, violation, _over(c[0], c[-1]))

    def clause(self, c):
        body = c[0]
        span = _over(c[0], c[-1])
        if len(c) == 2:                        # body DOT: an initial fact
            if len(body) == 1 and isinstance(body[0], A.BodyFact):
                item = body[0]
                return A.Fact(item.atom, "persistent" if item.persistent else "temporary", span)
            _error("E008", "a statement without `-o` or `:-` must be a single fact", span)
            return None
        for item in body:
            if isinstance(item, A.BodyFact):
                _check_pattern(item.atom)
        arrow, head = c[1], c[2]
        return A.Rule(tuple(body), tuple(head), arrow.type == "LOLLI", span, _sp(arrow))

    def arrow(self, c):
        return c[0]

    def body(self, c):
        items = [_body_item(k) for k in c if not (isinstance(k, Token) and k.type == "COMMA")]
        return _Body(items, _over(c[0], c[-1]))

    def head(self, c):
        items = [_head_item(k) for k in c if not (isinstance(k, Token) and k.type == "COMMA")]
        return _Head(items, _over(c[0], c[-1]))

    def persistent_atom(self, c):
        return A.PersistentAtom(c[1], _over(c[0], c[-1]))

    def comprehension(self, c):
        cvars, body, head = c[1], c[3], c[5]
        for item in body:
            if isinstance(item, A.BodyFact):
                _check_pattern(item.atom)
        node = A.Comprehension(tuple(cvars), tuple(body), tuple(head), _over(c[0], c[-1]))
        inner = max((_nesting(h) for h in head if isinstance(h, A.Comprehension)), default=0)
        return _nested(node, 1 + inner, MAX_COMP_NESTING, "E013",
                       f"comprehensions nested more than {MAX_COMP_NESTING} deep")

    def comp_vars(self, c):
        out = []
        for tok in c:
            if tok.type == "COMMA":
                continue
            if tok.type != "VAR":
                _error("E047", f"`{tok.value}` is lowercase, so it is a constant; the list "
                       "before the first `|` names the comprehension's variables", _sp(tok))
            out.append(A.Var(tok.value, _sp(tok)))
        return _Vars(out, _over(c[0], c[-1]))

    def atom(self, c):
        name = c[0]
        args = next((k for k in c if isinstance(k, _Args)), ())
        return A.Atom(name.value, tuple(args), _over(c[0], c[-1]), _sp(name))

    def args(self, c):
        return _Args([k for k in c if not (isinstance(k, Token) and k.type == "COMMA")],
                     _over(c[0], c[-1]))

    # -- expressions
    def binop(self, c):
        left, op, right = c
        node = A.BinOp(op.value, left, right, _over(left, right), _sp(op))
        return _nested(node, 1 + max(_nesting(left), _nesting(right)), MAX_EXPR_NESTING, "E011",
                       f"expression nested more than {MAX_EXPR_NESTING} operators deep; "
                       "bind parts of it to variables in guards (`Y1 = ...`)")

    def comp_op(self, c):
        return c[0]

    def unop(self, c):
        op, operand = c
        node = A.UnOp(op.value, operand, _over(op, operand))
        return _nested(node, 1 + _nesting(operand), MAX_EXPR_NESTING, "E011",
                       f"expression nested more than {MAX_EXPR_NESTING} operators deep; "
                       "bind parts of it to variables in guards (`Y1 = ...`)")

    def primary(self, c):                      # ( expr )
        return c[1]

    def var(self, c):
        return A.Var(c[0].value, _sp(c[0]))

    def const(self, c):
        return A.Const(c[0].value, _sp(c[0]))

    def int_lit(self, c):
        tok = c[0]
        value = int(tok.value)
        if value > INT_MAX + 1:   # INT_MAX + 1 is fine under unary minus; the checker checks
            _error("E010", f"integer {tok.value} does not fit in 32 bits", _sp(tok))
            value = 0
        return A.Int(value, _sp(tok))

    def float_lit(self, c):
        tok = c[0]
        value = float(tok.value)
        if value > 3.4028234663852886e38:
            _error("E010", f"float {tok.value} is not finite in binary32", _sp(tok))
            value = 0.0
        return A.Float(value, _sp(tok))

    def string_lit(self, c):
        return A.Str(_unquote(c[0].value), _sp(c[0]))

    def true_lit(self, c):
        return A.Bool(True, _sp(c[0]))

    def false_lit(self, c):
        return A.Bool(False, _sp(c[0]))


def _body_item(k):
    if isinstance(k, A.Atom):
        return A.BodyFact(k, False, k.span)
    if isinstance(k, A.PersistentAtom):
        return A.BodyFact(k.atom, True, k.span)
    return A.Guard(k, k.span)


def _head_item(k):
    if isinstance(k, A.Atom):
        return A.HeadFact(k, False, k.span)
    if isinstance(k, A.PersistentAtom):
        return A.HeadFact(k.atom, True, k.span)
    return k                                  # a Comprehension


def _check_pattern(atom: A.Atom):
    for arg in atom.args:
        if not isinstance(arg, A.TERMS) and not A.is_negative_literal(arg):
            _error("E009", f"argument of `{atom.name}` in a rule body must be a variable, "
                   "constant or literal; bind the value with a guard (`X = ...`)", arg.span)


def _unquote(s: str) -> str:
    body = s[1:-1]
    out, i = [], 0
    while i < len(body):
        ch = body[i]
        if ch == "\\" and i + 1 < len(body):
            nxt = body[i + 1]
            out.append({"n": "\n", "t": "\t"}.get(nxt, nxt))
            i += 2
        else:
            out.append(ch)
            i += 1
    return "".join(out)


def _attach_docs(statements, comments):
    """A `//` comment block directly above a type declaration is its doc."""
    by_end_line = {c.span.end_line: c for c in comments if c.text.startswith("//")}
    out = []
    for s in statements:
        if isinstance(s, A.TypeDecl):
            lines = []
            ln = s.span.line - 1
            while ln in by_end_line:
                lines.append(by_end_line[ln].text[2:].strip())
                ln -= 1
            if lines:
                s = A.TypeDecl(s.name, s.params, s.is_action, s.ensures, s.span, s.name_span,
                               "\n".join(reversed(lines)))
        out.append(s)
    return out


# ------------------------------------------------------------------ fragments (the language server)

def parse_lexed(tokens: list[Token], comments: list, lexical_diags: list[Diagnostic], file: str,
                text: str = "") -> tuple[A.Program, list[Diagnostic]]:
    """`parse` of tokens already lexed, whatever positions they carry.

    Every `.` ends a statement, so the tokens after one parse alike wherever
    they are fed from: the language server re-parses only the statements an
    edit touches, with positions that place them in its own coordinates."""
    paused = gc.isenabled()
    gc.disable()
    try:
        diags = list(lexical_diags)
        lexical = sorted(d.span.start for d in lexical_diags)
        token = _CTX.set(_Ctx(file, diags))
        try:
            statements = [s for s in _statements(tokens, file, diags, lexical) if s is not None]
        finally:
            _CTX.reset(token)
        statements = _attach_docs(statements, comments)
        return A.Program(file, tuple(statements), tuple(comments), text), diags
    finally:
        if paused:
            gc.enable()
