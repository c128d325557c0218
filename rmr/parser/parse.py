"""Parsing: text -> `Program` plus diagnostics, never an exception.

The driver feeds lark's LALR interactive parser one statement at a time.
On a syntax error it reports what was expected in the user's words, then
skips to the next `.` (or, when a `.` is missing at a line end, ends the
statement there) and goes on, so one run reports every syntax error.
"""

from __future__ import annotations

import bisect
import functools
from importlib import resources

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedInput

from rmr.diagnostics import Diagnostic, Note
from rmr.parser import ast as A
from rmr.parser.ast import Span
from rmr.parser.lexer import Lexer

MAX_FILE_BYTES = 16 * 1024 * 1024
INT_MIN, INT_MAX = -(2**31), 2**31 - 1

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
    return Lark(grammar_text(), parser="lalr", lexer="basic", propagate_positions=True,
                maybe_placeholders=False)


@functools.lru_cache(maxsize=1)
def _lexer() -> Lexer:
    return Lexer(_lark().terminals)


def lex(text: str, file: str = "<input>"):
    return _lexer().lex(text, file)


def decode_source(data: bytes, file: str) -> tuple[str | None, list[Diagnostic]]:
    """Bytes -> text, or a clean diagnostic for binary, non-UTF-8 or huge input."""
    if len(data) > MAX_FILE_BYTES:
        return None, [Diagnostic("E006", f"file is {len(data)} bytes; the limit is {MAX_FILE_BYTES}",
                                 Span(file, 1, 1, 1, 1))]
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
    line = data.count(b"\n", 0, off) + 1
    col = off - (data.rfind(b"\n", 0, off) + 1) + 1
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
    lexed = lex(text, file)
    diags = list(lexed.diagnostics)
    builder = _Builder(file, diags)
    statements: list[A.Statement] = []
    lexical = sorted(d.span.start for d in lexed.diagnostics)
    for tree in _statements(lexed.tokens, file, diags, lexical):
        stmt = builder.statement(tree)
        if stmt is not None:
            statements.append(stmt)
    statements = _attach_docs(statements, lexed.comments)
    return A.Program(file, tuple(statements), tuple(lexed.comments), text), diags


# ------------------------------------------------------------------ driver

def _statements(tokens: list[Token], file: str, diags: list[Diagnostic], lexical: list[int]):
    """Yield one parse tree per well-formed statement, reporting the rest.
    A syntax error in a statement that holds a lexical error is not
    reported: the lexical error already explains it."""
    def explained(start: int, i: int) -> bool:
        lo = tokens[start].start_pos
        hi = tokens[i].start_pos if i < len(tokens) else len(tokens) and tokens[-1].end_pos
        k = bisect.bisect_left(lexical, lo)
        return k < len(lexical) and lexical[k] <= hi

    parser = _lark()
    i, n = 0, len(tokens)
    while i < n:
        ip = parser.parse_interactive()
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
                        yield tree
                    failed = None     # restart at tok, which starts a statement
                    break
                if not explained(start, i):
                    diags.append(_syntax_error(tokens, start, i, choices, file))
                failed = True
                break
            i += 1
            if tok.type == "DOT":
                break
        if failed is None:
            continue
        if failed:
            while i < n and tokens[i].type != "DOT":
                i += 1
            i += 1
            continue
        if tokens[i - 1].type != "DOT":
            if not explained(start, n):
                diags.append(_syntax_error(tokens, start, n, _expected(ip), file))
            continue
        tree = _finish(ip)
        if tree is not None:
            yield tree


def _finish(ip):
    try:
        return ip.feed_eof()
    except UnexpectedInput:
        return None


def _reparse(tokens: list[Token]):
    """Parse one statement's tokens afresh (after a recovered error)."""
    ip = _lark().parse_interactive()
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


# ------------------------------------------------------------------ tree -> AST

class _Builder:
    def __init__(self, file: str, diags: list[Diagnostic]):
        self.file = file
        self.diags = diags

    def span(self, node) -> Span:
        if isinstance(node, Token):
            return _tok_span(node, self.file)
        m = node.meta
        return Span(self.file, m.line, m.column, m.end_line, m.end_column, m.start_pos, m.end_pos)

    def error(self, code, message, span, notes=()):
        self.diags.append(Diagnostic(code, message, span, tuple(notes)))

    # -- statements
    def statement(self, tree: Tree):
        node = tree.children[0] if tree.data == "start" else tree
        kind = node.data
        return getattr(self, "stmt_" + kind)(node)

    def stmt_include_stmt(self, t):
        s = t.children[1]
        return A.Include(_unquote(s.value), self.span(t), self.span(s))

    def stmt_type_decl(self, t):
        kids = [k for k in t.children if not (isinstance(k, Token) and
                                              k.type in ("TYPE", "LPAR", "RPAR", "DOT"))]
        is_action = False
        params: tuple[A.Param, ...] = ()
        ensures: tuple[A.Atom, ...] = ()
        name_tok = None
        for k in kids:
            if isinstance(k, Tree) and k.data == "action_kw":
                is_action = True
            elif isinstance(k, Token) and k.type == "NAME":
                name_tok = k
            elif isinstance(k, Tree) and k.data == "params":
                params = tuple(self.param(p) for p in k.children if isinstance(p, Tree))
            elif isinstance(k, Tree) and k.data == "ensures":
                ensures = tuple(self.atom(a) for a in k.children if isinstance(a, Tree))
        return A.TypeDecl(name_tok.value, params, is_action, ensures, self.span(t),
                          self.span(name_tok))

    def param(self, p):
        idents = [c.children[0] for c in p.children]
        type_tok = idents[0]
        var = None
        if type_tok.type == "VAR":
            self.error("E047", f"`{type_tok.value}` is written like a variable; type names are "
                       "lowercase (robot, int, float, bool, atom, area, string)", self.span(type_tok))
        if len(idents) > 1:
            vtok = idents[1]
            if vtok.type != "VAR":
                self.error("E047", f"parameter name `{vtok.value}` must be a variable "
                           f"(start it with an uppercase letter: `{vtok.value.capitalize()}`)",
                           self.span(vtok))
            var = vtok.value
        return A.Param(type_tok.value, var, self.span(p))

    def stmt_goal_stmt(self, t):
        atom = self.atom(t.children[1])
        return A.Fact(atom, "goal", self.span(t))

    def stmt_assert_stmt(self, t):
        args = [c for c in t.children if not isinstance(c, Token)
                or c.type not in ("ASSERT", "LPAR", "RPAR", "COMMA", "DOT")]
        start, finish, deadline, violation = (self.assert_arg(a) for a in args)
        return A.Assertion(start, finish, deadline, violation, self.span(t))

    def assert_arg(self, a):
        if isinstance(a, Tree) and a.data == "atom":
            return self.atom(a)
        if isinstance(a, Tree) and a.data == "persistent_atom":
            return A.PersistentAtom(self.atom(a.children[1]), self.span(a))
        return self.expr(a)

    def stmt_clause(self, t):
        body_t = t.children[0]
        body = tuple(self.body_item(c) for c in body_t.children if isinstance(c, Tree)
                     or c.type != "COMMA")
        if len(t.children) == 2:            # body DOT: an initial fact
            if len(body) == 1 and isinstance(body[0], A.BodyFact):
                item = body[0]
                return A.Fact(item.atom, "persistent" if item.persistent else "temporary",
                              self.span(t))
            self.error("E008", "a statement without `-o` or `:-` must be a single fact",
                       self.span(t))
            return None
        for item in body:
            if isinstance(item, A.BodyFact):
                self.check_pattern(item.atom)
        arrow_t, head_t = t.children[1], t.children[2]
        arrow = arrow_t.children[0]
        head = tuple(self.head_item(c) for c in head_t.children if isinstance(c, Tree))
        return A.Rule(body, head, arrow.type == "LOLLI", self.span(t), self.span(arrow))

    # -- rule parts
    def body_item(self, c):
        if isinstance(c, Tree) and c.data == "atom":
            atom = self.atom(c)
            return A.BodyFact(atom, False, atom.span)
        if isinstance(c, Tree) and c.data == "persistent_atom":
            atom = self.atom(c.children[1])
            return A.BodyFact(atom, True, self.span(c))
        e = self.expr(c)
        return A.Guard(e, e.span)

    def check_pattern(self, atom: A.Atom):
        for arg in atom.args:
            if not isinstance(arg, A.TERMS) and not A.is_negative_literal(arg):
                self.error("E009", f"argument of `{atom.name}` in a rule body must be a variable, "
                           "constant or literal; bind the value with a guard (`X = ...`)", arg.span)

    def head_item(self, c):
        if c.data == "atom":
            atom = self.atom(c)
            return A.HeadFact(atom, False, atom.span)
        if c.data == "persistent_atom":
            return A.HeadFact(self.atom(c.children[1]), True, self.span(c))
        return self.comprehension(c)

    def comprehension(self, c):
        parts = [k for k in c.children if isinstance(k, Tree)]
        vars_t, body_t, head_t = parts
        cvars = []
        for ident in vars_t.children:
            if not isinstance(ident, Tree):
                continue
            tok = ident.children[0]
            if tok.type != "VAR":
                self.error("E047", f"`{tok.value}` is lowercase, so it is a constant; the list "
                           "before the first `|` names the comprehension's variables",
                           self.span(tok))
            cvars.append(A.Var(tok.value, self.span(tok)))
        body = tuple(self.body_item(k) for k in body_t.children if isinstance(k, Tree)
                     or k.type != "COMMA")
        for item in body:
            if isinstance(item, A.BodyFact):
                self.check_pattern(item.atom)
        head = tuple(self.head_item(k) for k in head_t.children if isinstance(k, Tree))
        return A.Comprehension(tuple(cvars), body, head, self.span(c))

    def atom(self, t) -> A.Atom:
        name = t.children[0]
        args: tuple = ()
        for k in t.children[1:]:
            if isinstance(k, Tree) and k.data == "args":
                args = tuple(self.expr(e) for e in k.children
                             if not (isinstance(e, Token) and e.type == "COMMA"))
        return A.Atom(name.value, args, self.span(t), self.span(name))

    # -- expressions
    def expr(self, t) -> A.Expr:
        if isinstance(t, Token):
            return self._leaf(t)
        kind = t.data
        if kind == "binop":
            left, op, right = t.children
            op_tok = op.children[0] if isinstance(op, Tree) else op
            return A.BinOp(op_tok.value, self.expr(left), self.expr(right), self.span(t),
                           self.span(op_tok))
        if kind == "unop":
            op, operand = t.children
            return A.UnOp(op.value, self.expr(operand), self.span(t))
        if kind in ("var", "const", "int_lit", "float_lit", "string_lit", "true_lit", "false_lit"):
            return self._leaf(t.children[0])
        if kind == "primary" or len(t.children) == 3:      # ( expr )
            inner = [k for k in t.children if not isinstance(k, Token)
                     or k.type not in ("LPAR", "RPAR")]
            return self.expr(inner[0])
        raise AssertionError(f"unexpected expression node {kind}")

    def _leaf(self, tok: Token) -> A.Expr:
        span = self.span(tok)
        ty = tok.type
        if ty == "VAR":
            return A.Var(tok.value, span)
        if ty == "NAME":
            return A.Const(tok.value, span)
        if ty == "INT":
            value = int(tok.value)
            if value > INT_MAX + 1:   # INT_MAX + 1 is fine under unary minus; checked there
                self.error("E010", f"integer {tok.value} does not fit in 32 bits", span)
                value = 0
            return A.Int(value, span)
        if ty == "FLOAT":
            value = float(tok.value)
            if value > 3.4028234663852886e38:
                self.error("E010", f"float {tok.value} is not finite in binary32", span)
                value = 0.0
            return A.Float(value, span)
        if ty == "STRING":
            return A.Str(_unquote(tok.value), span)
        if ty in ("TRUE", "FALSE"):
            return A.Bool(ty == "TRUE", span)
        raise AssertionError(f"unexpected token {ty}")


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
