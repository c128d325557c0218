"""The canonical layout of RMR source (`rmrc fmt`, and the language server's
formatting request).

Only a program without syntax errors is formatted; its AST decides the
layout, its comments are put back around it:

- `\n` line ends; one statement per line, at column 1; between statements, comments and
  blank lines are kept as they were (a run of blank lines becomes one);
- single spaces after commas and around operators and arrows, none inside
  brackets or between a name and `(`; literals keep their source spelling;
  parentheses only where precedence needs them;
- a rule that does not fit in `WIDTH` columns, or that has comments inside
  it, is broken one item per line:

      location(R, L),
      L = s
        -o moveto(R, middle),
           count(R, 1).

- a comment inside a rule stays with the item it is in or follows on the
  same line (written after that item's line), or with the item it stands
  above; another statement with comments inside it is kept verbatim.

Invariants (tested): parse(format(t)) equals parse(t) up to spans, every
comment is kept in order, and format(format(t)) == format(t).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

from rmr.diagnostics import Diagnostic
from rmr.parser import ast as A
from rmr.parser.parse import lex, parse

WIDTH = 80
HEAD_INDENT = "  "          # before the arrow of a broken rule
HEAD_CONT = " " * 5         # before the second and later head items: under the first

# Binding strength of each operator; a higher number binds tighter.
PREC = {"or": 1, "and": 2, "=": 4, "!=": 4, "<": 4, "<=": 4, ">": 4, ">=": 4,
        "+": 5, "-": 5, "*": 6, "/": 6, "%": 6}
NOT_PREC, NEG_PREC, ATOM_PREC = 3, 7, 8
COMPARISON = 4


class FormatError(Exception):
    """The text has syntax errors; `diagnostics` says which."""

    def __init__(self, diagnostics: list[Diagnostic]):
        super().__init__(f"{len(diagnostics)} syntax error(s)")
        self.diagnostics = diagnostics


def format_source(text: str, file: str = "<input>") -> str:
    """The canonical layout of `text`. Raises FormatError on syntax errors."""
    # the layout has `\n` line ends; `\r\n` and a lone `\r` end lines too (rmr.source)
    text = text.replace("\r\n", "\n").replace("\r", "\n")
    program, diags = parse(text, file)
    if diags:
        raise FormatError(diags)
    return _Formatter(program, text).run()


# ------------------------------------------------------------------ expressions

def _prec(e: A.Expr) -> int:
    if isinstance(e, A.BinOp):
        return PREC[e.op]
    if isinstance(e, A.UnOp):
        return NOT_PREC if e.op == "not" else NEG_PREC
    return ATOM_PREC


class Printer:
    """Prints AST nodes in the canonical spacing; literals as spelled in `text`."""

    def __init__(self, text: str):
        self.text = text

    def expr(self, e: A.Expr) -> str:
        """Iterative (an explicit stack, no recursion), so any depth the
        parser accepts prints."""
        values: list[str] = []
        todo: list[tuple[bool, A.Expr]] = [(False, e)]
        while todo:
            built, n = todo.pop()
            if isinstance(n, A.UnOp):
                if not built:
                    todo += ((True, n), (False, n.operand))
                    continue
                inner = values.pop()
                if _prec(n.operand) < (NOT_PREC if n.op == "not" else NEG_PREC):
                    inner = f"({inner})"
                if n.op == "not":
                    values.append("not " + inner)
                else:
                    # `-o` would lex as the linear arrow; `- -` stays two minus signs.
                    sep = " " if inner[:1] == "o" or inner[:1] == "-" else ""
                    values.append("-" + sep + inner)
            elif isinstance(n, A.BinOp):
                if not built:
                    todo += ((True, n), (False, n.right), (False, n.left))
                    continue
                right = values.pop()
                left = values.pop()
                p = PREC[n.op]
                left_tight = p + 1 if p == COMPARISON else p      # comparisons do not chain
                if _prec(n.left) < left_tight:
                    left = f"({left})"
                if _prec(n.right) <= p:
                    right = f"({right})"
                values.append(f"{left} {n.op} {right}")
            else:
                values.append(self.leaf(n))
        return values[0]

    def leaf(self, e: A.Expr) -> str:
        if isinstance(e, (A.Var, A.Const)):
            return e.name
        if isinstance(e, (A.Int, A.Float, A.Str)):
            return self.text[e.span.start:e.span.end]
        if isinstance(e, A.Bool):
            return "true" if e.value else "false"
        return "?"

    def wrap(self, e: A.Expr, needed: bool) -> str:
        s = self.expr(e)
        return f"({s})" if needed else s

    def atom(self, a: A.Atom) -> str:
        return f"{a.name}({', '.join(self.expr(x) for x in a.args)})"

    def body_item(self, item: A.BodyItem) -> str:
        if isinstance(item, A.BodyFact):
            return ("!" if item.persistent else "") + self.atom(item.atom)
        return self.expr(item.expr)

    def head_item(self, item: A.HeadItem) -> str:
        if isinstance(item, A.HeadFact):
            return ("!" if item.persistent else "") + self.atom(item.atom)
        names = ", ".join(v.name for v in item.vars)
        body = ", ".join(self.body_item(b) for b in item.body)
        head = ", ".join(self.head_item(h) for h in item.head)
        return f"{{{names} | {body} | {head}}}"

    def assert_arg(self, a: A.AssertArg) -> str:
        if isinstance(a, A.Atom):
            return self.atom(a)
        if isinstance(a, A.PersistentAtom):
            return "!" + self.atom(a.atom)
        return self.expr(a)

    def statement(self, s: A.Statement) -> str:
        if isinstance(s, A.Include):
            return f"include {self.text[s.path_span.start:s.path_span.end]}."
        if isinstance(s, A.TypeDecl):
            params = ", ".join(p.type_name if p.var is None else f"{p.type_name} {p.var}"
                               for p in s.params)
            out = ("type action " if s.is_action else "type ") + f"{s.name}({params})"
            if s.ensures:
                out += " ensures " + ", ".join(self.atom(a) for a in s.ensures)
            return out + "."
        if isinstance(s, A.Fact):
            mark = {"temporary": "", "persistent": "!", "goal": "?"}[s.kind]
            return mark + self.atom(s.atom) + "."
        if isinstance(s, A.Assertion):
            args = (s.start, s.finish, s.deadline, s.violation)
            return f"assert({', '.join(self.assert_arg(a) for a in args)})."
        raise AssertionError(f"not a one-line statement: {type(s).__name__}")

    def rule_line(self, r: A.Rule) -> str:
        arrow = "-o" if r.linear else ":-"
        body = ", ".join(self.body_item(b) for b in r.body)
        head = ", ".join(self.head_item(h) for h in r.head)
        return f"{body} {arrow} {head}."


# ------------------------------------------------------------------ layout

def _ends_in_line_comment(chunk: str) -> bool:
    """Whether the last line of an emitted chunk ends inside a `//` comment."""
    last = chunk.rsplit("\n", 1)[-1]
    lexed = lex(last)
    toks, comments = lexed.tokens, lexed.comments
    return bool(comments) and comments[-1].text.startswith("//") and (
        not toks or toks[-1].end_pos <= comments[-1].span.start)


@dataclass
class _Item:
    """A body or head item of a rule with the comments that travel with it."""
    node: object
    text: str
    leading: list          # own-line comment groups above it
    trailing: list         # comments after it on its line (or inside it)


class _Formatter:
    def __init__(self, program: A.Program, text: str):
        self.program = program
        self.text = text
        self.printer = Printer(text)
        self.comments = list(program.comments)
        tokens = lex(text, program.file).tokens
        self.token_ends = [t.end_pos for t in tokens]
        self.token_end_lines = [t.end_line for t in tokens]

    def _trails_code(self, c: A.Comment) -> bool:
        """A significant token ends on the line where the comment starts."""
        i = bisect.bisect_right(self.token_ends, c.span.start) - 1
        return i >= 0 and self.token_end_lines[i] == c.span.line

    def run(self) -> str:
        # Elements in source order: ('stmt', statement) and ('comment', comment),
        # the comments inside a statement belonging to it.
        statements = list(self.program.statements)
        inner: dict[int, list[A.Comment]] = {i: [] for i in range(len(statements))}
        elements: list[tuple[str, object]] = []
        starts = [s.span.start for s in statements]
        for c in self.comments:
            i = bisect.bisect_right(starts, c.span.start) - 1
            if i >= 0 and c.span.start < statements[i].span.end:
                inner[i].append(c)
            else:
                elements.append(("comment", c))
        elements += [("stmt", (i, s)) for i, s in enumerate(statements)]
        elements.sort(key=lambda e: e[1].span.start if e[0] == "comment" else e[1][1].span.start)

        out: list[str] = []
        prev = None                 # (kind, span) of the previous element
        for kind, el in elements:
            span = el.span if kind == "comment" else el[1].span
            if prev is not None:
                prev_kind, prev_span = prev
                gap = self.text[prev_span.end:span.start]
                after_line_comment = _ends_in_line_comment(out[-1])
                blank = gap.count("\n") >= 2 or (
                    # A `//` line right above a declaration would become its doc.
                    after_line_comment and kind == "stmt"
                    and isinstance(el[1], A.TypeDecl) and el[1].doc is None)
                if ("\n" not in gap and not after_line_comment
                        and not (prev_kind == "stmt" and kind == "stmt")):
                    out.append(" ")
                else:
                    out.append("\n\n" if blank else "\n")
            if kind == "comment":
                out.append(el.text)
            else:
                i, stmt = el
                out.append(self.statement(stmt, inner[i]))
            prev = (kind, span)
        return "".join(out) + "\n" if out else ""

    def statement(self, stmt: A.Statement, inner: list[A.Comment]) -> str:
        if isinstance(stmt, A.Rule):
            line = self.printer.rule_line(stmt)
            # Comments in or after the last item are written after the `.`.
            last_start = stmt.head[-1].span.start
            if all(c.span.start >= last_start for c in inner) and len(line) <= WIDTH:
                first, overflow = self._trailing(inner)
                return "\n".join([line + (" " + first if first else "")]
                                  + self._groups(overflow))
            return self.broken_rule(stmt, inner)
        if inner:
            return self.text[stmt.span.start:stmt.span.end]
        return self.printer.statement(stmt)

    def broken_rule(self, rule: A.Rule, inner: list[A.Comment]) -> str:
        p = self.printer
        items = ([_Item(b, p.body_item(b), [], []) for b in rule.body]
                 + [_Item(h, p.head_item(h), [], []) for h in rule.head])
        for c in inner:
            self._place(c, items)
        n_body = len(rule.body)
        arrow = "-o" if rule.linear else ":-"
        lines: list[str] = []
        for k, item in enumerate(items):
            last = k == len(items) - 1
            if k < n_body:
                indent = ""
                prefix = ""
                end = "," if k < n_body - 1 else ""
            elif k == n_body:
                indent = HEAD_INDENT
                prefix = HEAD_INDENT + arrow + " "
                end = "." if last else ","
            else:
                indent = HEAD_CONT
                prefix = HEAD_CONT
                end = "." if last else ","
            lines += [indent + g for g in self._groups(item.leading)]
            first, overflow = self._trailing(item.trailing)
            lines.append(prefix + item.text + end + (" " + first if first else ""))
            # Overflow comments sit where the next item's leading comments go.
            if overflow:
                nxt = "" if last else (HEAD_INDENT if k + 1 == n_body else
                                       HEAD_CONT if k + 1 > n_body else "")
                lines += [nxt + g for g in self._groups(overflow)]
        return "\n".join(lines)

    def _place(self, c: A.Comment, items: list[_Item]) -> None:
        for item in items:
            s = item.node.span
            if s.start <= c.span.start < s.end:
                item.trailing.append(c)
                return
        before = [it for it in items if it.node.span.end <= c.span.start]
        after = [it for it in items if it.node.span.start > c.span.start]
        if not before:          # inside the rule's opening bracket
            after[0].trailing.append(c)
        elif after and after[0].leading:    # keeps the order within the gap
            after[0].leading.append(c)
        elif self._trails_code(c) or not after:
            before[-1].trailing.append(c)
        else:
            after[0].leading.append(c)

    @staticmethod
    def _groups(comments: list[A.Comment]) -> list[str]:
        """Comments joined per source line (only the last of a line can be `//`)."""
        groups: list[list[A.Comment]] = []
        for c in comments:
            if groups and groups[-1][-1].span.end_line == c.span.line:
                groups[-1].append(c)
            else:
                groups.append([c])
        return [" ".join(c.text for c in g) for g in groups]

    def _trailing(self, comments: list[A.Comment]) -> tuple[str, list[A.Comment]]:
        """What fits after the item on its line: up to and including the first
        `//` comment; the rest overflows onto lines of their own."""
        taken: list[str] = []
        for i, c in enumerate(comments):
            taken.append(c.text)
            if c.text.startswith("//"):
                return " ".join(taken), comments[i + 1:]
        return " ".join(taken), []
