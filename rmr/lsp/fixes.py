"""Quick fixes, keyed by diagnostic code (the registry in rmr/diagnostics/codes.py).

Each fixer takes the analysis and one of its diagnostics and returns the
code actions that repair it; `code_actions` serves the editor's request for
the diagnostics it sends back."""

from __future__ import annotations

import re
from typing import Callable

from lsprotocol import types as T

from rmr.diagnostics import Diagnostic
from rmr.parser import ast as A
from rmr.lsp.analysis import Analysis

Fixer = Callable[[Analysis, Diagnostic], list[T.CodeAction]]
FIXERS: dict[str, Fixer] = {}


def fixes(*codes: str):
    def register(fn: Fixer) -> Fixer:
        for c in codes:
            FIXERS[c] = fn
        return fn
    return register


def _action(an: Analysis, d: Diagnostic, title: str, edits: list[T.TextEdit],
            preferred: bool = True) -> T.CodeAction:
    from rmr.lsp.features import lsp_diagnostic
    return T.CodeAction(title=title, kind=T.CodeActionKind.QuickFix,
                        diagnostics=[lsp_diagnostic(an, d)], is_preferred=preferred,
                        edit=T.WorkspaceEdit(changes={an.uri: edits}))


def _insert(an: Analysis, offset: int, text: str) -> T.TextEdit:
    p = an.index.position(offset)
    return T.TextEdit(T.Range(p, p), text)


def _span_text(an: Analysis, d: Diagnostic) -> str:
    return an.text[d.span.start:d.span.end]


def _declaration_point(an: Analysis, before: int) -> int:
    """Where a new declaration goes: the start of the line of the first
    statement at or after the includes and declarations, before `before`."""
    point = 0
    for s in an.program.statements:
        if isinstance(s, (A.Include, A.TypeDecl)) and s.span.end <= before:
            point = s.span.end
    if point == 0:
        return 0
    nl = an.text.find("\n", point)
    return len(an.text) if nl < 0 else nl + 1


def _include_point(an: Analysis) -> int:
    """After the last include, or at the top of the file."""
    ends = [s.span.end for s in an.program.statements if isinstance(s, A.Include)]
    if not ends:
        return 0
    nl = an.text.find("\n", ends[-1])
    return len(an.text) if nl < 0 else nl + 1


@fixes("E007")
def _missing_dot(an, d):
    return [_action(an, d, "Insert `.`", [_insert(an, d.span.start, ".")])]


@fixes("E004")
def _missing_dot_at_end(an, d):
    """The last statement of the file has no `.` (mid-file, E007 says so)."""
    expected, _, found = d.message.partition(", found ")
    if found != "the end of the file" or "`.`" not in expected:
        return []
    return [_action(an, d, "Insert `.` at the end of the statement", [_insert(an, d.span.start, ".")])]


@fixes("W005")
def _singleton(an, d):
    name = _span_text(an, d)
    if not name or name.startswith("_"):
        return []
    rng = an.index.range(d.span)
    return [_action(an, d, f"Rename `{name}` to `_{name}`", [T.TextEdit(rng, "_" + name)]),
            _action(an, d, f"Replace `{name}` by `_`", [T.TextEdit(rng, "_")], preferred=False)]


@fixes("E047")
def _wrong_case(an, d):
    word = _span_text(an, d)
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", word or ""):
        return []
    if word[0].isupper():
        new = word[0].lower() + word[1:]
    elif word[0].islower():
        new = word[0].upper() + word[1:]
    else:
        return []
    return [_action(an, d, f"Write `{new}`", [T.TextEdit(an.index.range(d.span), new)])]


@fixes("E002")
def _unterminated_string(an, d):
    return [_action(an, d, "Close the string", [_insert(an, d.span.end, '"')])]


@fixes("E003")
def _unterminated_comment(an, d):
    return [_action(an, d, "Close the comment at the end of the file",
                    [_insert(an, len(an.text), " */")])]


@fixes("W004")
def _duplicate_declaration(an, d):
    for s in an.program.statements:
        if isinstance(s, A.TypeDecl) and (s.name_span == d.span or s.span == d.span):
            end = s.span.end
            if an.text[end:end + 1] == "\n":
                end += 1
            return [_action(an, d, f"Remove the repeated declaration of `{s.name}`",
                            [T.TextEdit(an.index.range_of_offsets(s.span.start, end), "")])]
    return []


def _inferred_declaration(an: Analysis, name: str) -> str:
    info = an.checked.predicates.get(name) if an.checked else None
    types = info.types if info is not None else ("robot",)
    return f"type action {name}({', '.join(types)})."


@fixes("E043")
def _undeclared_action(an, d):
    name = _span_text(an, d)
    out = []
    m = re.search(r'add `include "([^"]+)"\.`', d.message)
    if m:
        point = _include_point(an)
        out.append(_action(an, d, f'Add `include "{m.group(1)}".`',
                           [_insert(an, point, f'include "{m.group(1)}".\n')]))
        decl = _inferred_declaration(an, name)
        out.append(_action(an, d, f"Declare `{name}` here: `{decl}`",
                           [_insert(an, _declaration_point(an, d.span.start), decl + "\n")],
                           preferred=False))
        return out
    # Used before its declaration in this file: move the declaration up.
    decl = next((s for s in an.program.statements
                 if isinstance(s, A.TypeDecl) and s.name == name and s.span.start > d.span.start), None)
    user = an.statement_at(d.span.start)
    if decl is not None and user is not None:
        end = decl.span.end + (1 if an.text[decl.span.end:decl.span.end + 1] == "\n" else 0)
        line_start = an.text.rfind("\n", 0, user.span.start) + 1
        text = an.text[decl.span.start:decl.span.end] + "\n"
        out.append(_action(an, d, f"Move the declaration of `{name}` above its first use", [
            _insert(an, line_start, text),
            T.TextEdit(an.index.range_of_offsets(decl.span.start, end), "")]))
    else:
        point = _declaration_point(an, d.span.start)
        out.append(_action(an, d, f"Declare `{name}` as an action",
                           [_insert(an, point, _inferred_declaration(an, name) + "\n")]))
    return out


@fixes("W001")
def _derived_never_used(an, d):
    """A head fact nothing reads is often an action that was never declared."""
    name = _span_text(an, d)
    info = an.checked.predicates.get(name) if an.checked else None
    if info is None or info.is_action or info.decl is not None:
        return []
    point = _declaration_point(an, d.span.start)
    decl = _inferred_declaration(an, name)
    return [_action(an, d, f"Declare `{name}` as an action: `{decl}`",
                    [_insert(an, point, decl + "\n")], preferred=False)]


def code_actions(an: Analysis, rng: T.Range, context_diagnostics: list[T.Diagnostic]) -> list[T.CodeAction]:
    """Fixes for our diagnostics that the editor sent (or that overlap `rng`)."""
    wanted = {(d.code, d.range.start.line, d.range.start.character) for d in context_diagnostics}
    out = []
    for d in an.diagnostics:
        r = an.index.range(d.span)
        key = (d.code, r.start.line, r.start.character)
        overlaps = not (_before(r.end, rng.start) or _before(rng.end, r.start))
        if key in wanted or (not context_diagnostics and overlaps):
            fixer = FIXERS.get(d.code)
            if fixer is not None:
                out += fixer(an, d)
    return out


def _before(a: T.Position, b: T.Position) -> bool:
    return (a.line, a.character) < (b.line, b.character)


__all__ = ["FIXERS", "code_actions"]
