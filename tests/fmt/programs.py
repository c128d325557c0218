"""Hypothesis strategies for random, syntactically valid RMR programs, laid
out with random whitespace and comments between the tokens. Shared by the
formatter and language-server property tests."""

from __future__ import annotations

import dataclasses

from hypothesis import strategies as st

from rmr.parser import ast as A

VARS = ["R", "A", "B", "N", "M", "X", "_", "_Y", "Long_Name1"]
NAMES = ["location", "count", "p", "q", "ready", "edge", "o", "moveto"]
CONSTS = ["s", "t", "middle", "r1", "o", "x_2"]
TYPES = ["robot", "int", "float", "area", "atom", "bool", "string"]
COMMENT_TEXT = st.text(alphabet="abc xyz🤖é-/*!.(),", max_size=12).filter(
    lambda s: "*/" not in s and not s.endswith("/") and not s.startswith("*"))


@st.composite
def gap(draw, newline: bool = False):
    """Whitespace and comments between two tokens; never empty, so tokens
    cannot run together."""
    parts = []
    for _ in range(draw(st.integers(0, 2))):
        kind = draw(st.sampled_from(["space", "newline", "block", "line", "blank"]))
        if kind == "space":
            parts.append(" ")
        elif kind == "newline":
            parts.append("\n  ")
        elif kind == "blank":
            parts.append("\n\n")
        elif kind == "block":
            parts.append(f" /*{draw(COMMENT_TEXT)}*/ ")
        else:
            parts.append(f" //{draw(COMMENT_TEXT)}\n")
    if newline:
        parts.append("\n")
    return "".join(parts) or draw(st.sampled_from([" ", "\n", "  "]))


class Writer:
    """Joins tokens with drawn gaps."""

    def __init__(self, draw):
        self.draw = draw
        self.out: list[str] = []

    def tok(self, *toks: str):
        for t in toks:
            if self.out:
                self.out.append(self.draw(gap()))
            self.out.append(t)

    def text(self) -> str:
        return "".join(self.out)


def _literal(draw) -> str:
    return draw(st.sampled_from(["0", "3", "42", "2147483647", "1.5", "0.50", "2e3",
                                 '"hi"', '"a\\"b"', "true", "false"]))


def expr(draw, w: Writer, depth: int = 0):
    kind = draw(st.sampled_from(["var", "const", "lit", "bin", "un", "paren"]
                                if depth < 3 else ["var", "const", "lit"]))
    if kind == "var":
        w.tok(draw(st.sampled_from(VARS)))
    elif kind == "const":
        w.tok(draw(st.sampled_from(CONSTS)))
    elif kind == "lit":
        w.tok(_literal(draw))
    elif kind == "un":
        w.tok(draw(st.sampled_from(["-", "not"])))
        if draw(st.booleans()):
            w.tok("(")
            expr(draw, w, depth + 1)
            w.tok(")")
        else:
            w.tok(draw(st.sampled_from(VARS + ["3", "1.5"])))
    elif kind == "paren":
        w.tok("(")
        expr(draw, w, depth + 1)
        w.tok(")")
    else:
        # Operands are parenthesised so that any operator may join them.
        w.tok("(")
        expr(draw, w, depth + 1)
        w.tok(")")
        w.tok(draw(st.sampled_from(["=", "!=", "<", "<=", ">", ">=", "+", "-", "*", "/", "%",
                                    "and", "or"])))
        w.tok("(")
        expr(draw, w, depth + 1)
        w.tok(")")


def term(draw, w: Writer):
    kind = draw(st.sampled_from(["var", "const", "lit"]))
    if kind == "var":
        w.tok(draw(st.sampled_from(VARS)))
    elif kind == "const":
        w.tok(draw(st.sampled_from(CONSTS)))
    else:
        w.tok(_literal(draw))


def atom(draw, w: Writer, pattern: bool):
    w.tok(draw(st.sampled_from(NAMES)), "(")
    n = draw(st.integers(0, 3))
    for i in range(n):
        if i:
            w.tok(",")
        if pattern:
            term(draw, w)
        else:
            expr(draw, w)
    w.tok(")")


def body(draw, w: Writer):
    for i in range(draw(st.integers(1, 4))):
        if i:
            w.tok(",")
        kind = draw(st.sampled_from(["fact", "bang", "guard"]))
        if kind == "guard":
            expr(draw, w)
        else:
            if kind == "bang":
                w.tok("!")
            atom(draw, w, pattern=True)


def head(draw, w: Writer, depth: int = 0):
    for i in range(draw(st.integers(1, 3))):
        if i:
            w.tok(",")
        kind = draw(st.sampled_from(["fact", "bang", "comp"] if depth == 0 else ["fact", "bang"]))
        if kind == "comp":
            w.tok("{")
            for j in range(draw(st.integers(1, 2))):
                if j:
                    w.tok(",")
                w.tok(draw(st.sampled_from(VARS[:-3])))
            w.tok("|")
            body(draw, w)
            w.tok("|")
            head(draw, w, depth + 1)
            w.tok("}")
        else:
            if kind == "bang":
                w.tok("!")
            atom(draw, w, pattern=False)


def statement(draw) -> str:
    w = Writer(draw)
    kind = draw(st.sampled_from(["fact", "persistent", "goal", "rule", "rule", "rule",
                                 "type", "include", "assert"]))
    if kind in ("fact", "persistent", "goal"):
        if kind != "fact":
            w.tok("!" if kind == "persistent" else "?")
        atom(draw, w, pattern=True)     # a fact is parsed as a one-item body
    elif kind == "rule":
        body(draw, w)
        w.tok(draw(st.sampled_from(["-o", ":-"])))
        head(draw, w)
    elif kind == "type":
        w.tok("type")
        is_action = draw(st.booleans())
        if is_action:
            w.tok("action")
        w.tok(draw(st.sampled_from(NAMES)), "(")
        for i in range(draw(st.integers(0, 3))):
            if i:
                w.tok(",")
            w.tok(draw(st.sampled_from(TYPES)))
            if draw(st.booleans()):
                w.tok(draw(st.sampled_from(VARS[:-3])))
        w.tok(")")
        if is_action and draw(st.booleans()):
            w.tok("ensures")
            atom(draw, w, pattern=True)
    elif kind == "include":
        w.tok("include", '"lib.rmr"')
    else:
        w.tok("assert", "(")
        for i in range(4):
            if i:
                w.tok(",")
            if i == 2:
                w.tok(draw(st.sampled_from(["10", "2.5", "D"])))
            else:
                atom(draw, w, pattern=False)
        w.tok(")")
    w.tok(".")
    return w.text()


@st.composite
def programs(draw, own_lines: bool = True) -> str:
    """A valid program. With `own_lines`, every statement starts a line (so
    that which `//` comments document a declaration is a matter of layout)."""
    out = [draw(st.sampled_from(["", "// header\n", "/* header */\n"]))]
    for _ in range(draw(st.integers(0, 8))):
        out.append(statement(draw))
        out.append(draw(gap(newline=own_lines)))
    return "".join(out)


def strip_spans(node):
    """An AST as nested tuples, without source positions."""
    if isinstance(node, A.Program):
        return tuple(strip_spans(s) for s in node.statements)
    if dataclasses.is_dataclass(node):
        return (type(node).__name__,) + tuple(
            strip_spans(getattr(node, f.name)) for f in dataclasses.fields(node)
            if f.name != "span" and not f.name.endswith("_span"))
    if isinstance(node, tuple):
        return tuple(strip_spans(x) for x in node)
    return node
