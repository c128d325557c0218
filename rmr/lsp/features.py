"""Editor features as plain functions over an `Analysis` (text + checked
program). They return lsprotocol values and never raise on odd input; a
request that cannot be served returns None or an empty list, except that a
refused rename raises `FeatureError` with the reason."""

from __future__ import annotations

import functools
import os
import re
from dataclasses import dataclass
from pathlib import Path

from lark import Lark, Token
from lark.exceptions import UnexpectedInput
from lsprotocol import types as T

from rmr.diagnostics import Diagnostic
from rmr.parser import ast as A
from rmr.parser.formatter import FormatError, Printer, format_source
from rmr.parser.parse import grammar_text
from rmr.lsp.analysis import Analysis
from rmr.lsp.positions import LineIndex
from rmr.typecheck import TYPES, PredicateInfo
from rmr.typecheck.checker import stdlib_actions

SOURCE = "rmr"
KEYWORDS = ("include", "type", "action", "ensures", "assert", "true", "false", "and", "or", "not")
KEYWORD_TOKENS = {k.upper(): k for k in KEYWORDS}
NAME_RE = re.compile(r"[a-z][A-Za-z0-9_]*\Z")
VAR_RE = re.compile(r"[A-Z_][A-Za-z0-9_]*\Z")


class FeatureError(Exception):
    """A request refused with a reason the user should see."""


# ------------------------------------------------------------------ diagnostics

def lsp_diagnostic(an: Analysis, d: Diagnostic) -> T.Diagnostic:
    related = []
    for n in d.notes:
        idx = an.index_of(n.span.file)
        if idx is not None:
            related.append(T.DiagnosticRelatedInformation(
                T.Location(an.uri_of(n.span.file), idx.range(n.span)), n.message))
    return T.Diagnostic(
        range=an.index.range(d.span), message=d.message, code=d.code, source=SOURCE,
        severity=T.DiagnosticSeverity.Warning if d.severity == "warning" else T.DiagnosticSeverity.Error,
        related_information=related or None,
        tags=[T.DiagnosticTag.Unnecessary] if d.code == "W005" else None)


def diagnostic_dict(index, d: Diagnostic, path: str, uri: str, related) -> dict:
    """`lsp_diagnostic` as the JSON the server publishes (built directly: a
    large file's thousands of diagnostics are not worth attrs objects).
    `related(file)` gives (uri, index) for a note in another file, or None."""
    def rng(r: T.Range) -> dict:
        return {"start": {"line": r.start.line, "character": r.start.character},
                "end": {"line": r.end.line, "character": r.end.character}}
    out = {"range": rng(index.range(d.span)),
           "severity": 2 if d.severity == "warning" else 1, "code": d.code, "source": SOURCE,
           "message": d.message}
    if d.code == "W005":
        out["tags"] = [1]
    rel = []
    for n in d.notes:
        if n.span.file == path:
            where = (uri, index)
        else:
            where = related(n.span.file)
            if where is None:
                continue
        note_uri, idx = where
        rel.append({"location": {"uri": note_uri, "range": rng(idx.range(n.span))},
                    "message": n.message})
    if rel:
        out["relatedInformation"] = rel
    return out


def diagnostics(an: Analysis) -> list[T.Diagnostic]:
    return [lsp_diagnostic(an, d) for d in an.diagnostics]


# ------------------------------------------------------------------ what is under the cursor

@dataclass(frozen=True)
class Symbol:
    kind: str                  # 'predicate', 'variable', 'constant', 'keyword'
    name: str
    token: Token


def symbol_at(an: Analysis, offset: int) -> Symbol | None:
    tok = an.token_at(offset)
    if tok is None:
        return None
    if tok.type == "VAR":
        return Symbol("variable", tok.value, tok)
    if tok.type == "NAME":
        i = an.token_index(tok)
        nxt = an.tokens[i + 1] if i + 1 < len(an.tokens) else None
        prev = an.tokens[i - 1] if i > 0 else None
        if (nxt is not None and nxt.type == "LPAR") or (prev is not None and prev.type in ("TYPE", "ACTION")):
            return Symbol("predicate", tok.value, tok)
        return Symbol("constant", tok.value, tok)
    if tok.type in KEYWORD_TOKENS:
        return Symbol("keyword", tok.value, tok)
    return None


def variable_occurrences(an: Analysis, offset: int, name: str) -> list[Token]:
    """Every occurrence of variable `name` in the statement around `offset`
    (a variable's scope is its statement; `_` is never one variable)."""
    if name == "_":
        return []
    lo, hi = an.statement_tokens(offset)
    return [t for t in an.tokens[lo:hi] if t.type == "VAR" and t.value == name]


def _tok_range(an: Analysis, tok: Token) -> T.Range:
    return an.index.range_of_offsets(tok.start_pos, tok.end_pos)


def _predicate(an: Analysis, name: str) -> PredicateInfo | None:
    return an.checked.predicates.get(name) if an.checked else None


# ------------------------------------------------------------------ hover

def _kinds(an: Analysis, info: PredicateInfo) -> list[str]:
    kinds = ["action" if info.is_action else ("persistent fact" if info.persistent else "temporary fact")]
    if an.checked and any(g.atom.name == info.name for g in an.checked.goals):
        kinds.append("goal")
    makers = [p.name for p in an.checked.predicates.values()
              if p.is_action and any(e.name == info.name for e in p.ensures)] if an.checked else []
    if makers:
        kinds.append("generated by " + ", ".join(f"`{m}`" for m in sorted(makers)))
    return kinds


def _where(an: Analysis, span: A.Span) -> str:
    name = os.path.basename(span.file)
    return f"{name}:{span.line}"


def hover(an: Analysis, pos: T.Position) -> T.Hover | None:
    offset = an.index.offset(pos)
    sym = symbol_at(an, offset)
    if sym is None:
        return None
    rng = _tok_range(an, sym.token)
    if sym.kind == "predicate":
        info = _predicate(an, sym.name)
        if info is None:
            return None
        lines = [f"```rmr\n{info.signature()}\n```", "**" + "**, **".join(_kinds(an, info)) + "**"]
        if info.decl is not None:
            origin = " (stdlib prelude)" if info.from_prelude else ""
            lines.append(f"declared at `{_where(an, info.decl.span)}`{origin}")
        else:
            first = f" (first at `{_where(an, info.first_use)}`)" if info.first_use else ""
            lines.append(f"signature inferred from use{first}")
        if info.ensures:
            p = Printer("")
            lines.append("ensures " + ", ".join(f"`{p.atom(e)}`" for e in info.ensures))
        if info.doc:
            lines.append(info.doc)
        return T.Hover(T.MarkupContent(T.MarkupKind.Markdown, "\n\n".join(lines)), rng)
    if sym.kind == "variable":
        ty = variable_type(an, offset, sym.name)
        first = variable_occurrences(an, offset, sym.name)
        text = f"```rmr\n{sym.name}: {ty or 'unknown'}\n```"
        if sym.name == "_":
            text += "\n\nanonymous: matches anything"
        elif first:
            line = an.index.position(first[0].start_pos).line + 1
            text += f"\n\nvariable of this statement, first at line {line}"
        return T.Hover(T.MarkupContent(T.MarkupKind.Markdown, text), rng)
    if sym.kind == "constant" and an.checked and sym.name in an.checked.const_types:
        return T.Hover(T.MarkupContent(
            T.MarkupKind.Markdown, f"```rmr\n{sym.name}: {an.checked.const_types[sym.name]}\n```\n\nconstant"), rng)
    return None


def variable_type(an: Analysis, offset: int, name: str) -> str | None:
    stmt = an.statement_at(offset)
    if stmt is None or an.checked is None:
        return None
    return an.checked.var_types.get(stmt.span, {}).get(name)


# ------------------------------------------------------------------ definition, references

def _location(an: Analysis, span: A.Span) -> T.Location | None:
    idx = an.index_of(span.file)
    if idx is None:
        return None
    return T.Location(an.uri_of(span.file), idx.range(span))


def definition(an: Analysis, pos: T.Position) -> list[T.Location]:
    offset = an.index.offset(pos)
    sym = symbol_at(an, offset)
    if sym is None:
        return []
    if sym.kind == "variable":
        occ = variable_occurrences(an, offset, sym.name)
        return [T.Location(an.uri, _tok_range(an, occ[0]))] if occ else []
    if sym.kind != "predicate" or an.checked is None:
        return []
    info = _predicate(an, sym.name)
    if info is not None and info.decl is not None:
        loc = _location(an, info.decl.name_span)
        return [loc] if loc else []
    # Undeclared: it is defined where it is produced.
    spans = [r.span for r in an.checked.references if r.name == sym.name and r.role in ("fact", "head")]
    if not spans and info is not None and info.first_use is not None:
        spans = [info.first_use]
    return [loc for loc in (_location(an, s) for s in spans) if loc]


def references(an: Analysis, pos: T.Position, include_declaration: bool = True) -> list[T.Location]:
    offset = an.index.offset(pos)
    sym = symbol_at(an, offset)
    if sym is None:
        return []
    if sym.kind == "variable":
        return [T.Location(an.uri, _tok_range(an, t)) for t in variable_occurrences(an, offset, sym.name)]
    if sym.kind != "predicate" or an.checked is None:
        return []
    out = []
    for r in an.checked.references:
        if r.name == sym.name and (include_declaration or r.role != "decl"):
            loc = _location(an, r.span)
            if loc is not None:
                out.append(loc)
    return out


def document_highlights(an: Analysis, pos: T.Position) -> list[T.DocumentHighlight]:
    return [T.DocumentHighlight(loc.range) for loc in references(an, pos) if loc.uri == an.uri]


# ------------------------------------------------------------------ rename

def prepare_rename(an: Analysis, pos: T.Position) -> T.Range | None:
    offset = an.index.offset(pos)
    sym = symbol_at(an, offset)
    if sym is None or sym.kind not in ("predicate", "variable") or sym.name == "_":
        return None
    if sym.kind == "predicate":
        info = _predicate(an, sym.name)
        if info is None or info.from_prelude:
            return None
        if info.decl is not None and not _may_edit(an, info.decl.span.file):
            raise FeatureError(f"`{sym.name}` is declared in {_shown(an, info.decl.span.file)}, "
                               "which this rename may not change")
    return _tok_range(an, sym.token)


def rename(an: Analysis, pos: T.Position, new_name: str) -> T.WorkspaceEdit | None:
    offset = an.index.offset(pos)
    sym = symbol_at(an, offset)
    if sym is None or sym.kind not in ("predicate", "variable") or sym.name == "_":
        raise FeatureError("only a predicate, an action or a variable can be renamed")
    if sym.kind == "variable":
        if not VAR_RE.match(new_name) or new_name == "_":
            raise FeatureError(f"`{new_name}` is not a variable name: start it with an uppercase "
                               "letter or `_`")
        if any(t.value == new_name for t in variable_occurrences(an, offset, new_name)):
            raise FeatureError(f"`{new_name}` is already a variable of this statement")
        edits = [T.TextEdit(_tok_range(an, t), new_name)
                 for t in variable_occurrences(an, offset, sym.name)]
        return T.WorkspaceEdit(changes={an.uri: edits})
    if not NAME_RE.match(new_name) or new_name in KEYWORDS:
        raise FeatureError(f"`{new_name}` is not a predicate name: start it with a lowercase "
                           "letter, and do not use a keyword")
    info = _predicate(an, sym.name)
    if info is None or an.checked is None:
        raise FeatureError(f"`{sym.name}` is not known to the checker")
    if info.from_prelude:
        raise FeatureError(f"`{sym.name}` is declared by the stdlib prelude and cannot be renamed")
    if new_name in an.checked.predicates:
        raise FeatureError(f"`{new_name}` is already a predicate of this program")
    if info.decl is not None and not _may_edit(an, info.decl.span.file):
        raise FeatureError(f"`{sym.name}` is declared in {_shown(an, info.decl.span.file)}, which "
                           "this rename may not change; rename it there, or declare your own")
    prelude = {m.path for m in an.checked.modules if m.is_prelude}
    changes: dict[str, list[T.TextEdit]] = {}
    for r in an.checked.references:
        if r.name == sym.name and r.span.file not in prelude:
            if not _may_edit(an, r.span.file):
                raise FeatureError(f"`{sym.name}` is also used in {_shown(an, r.span.file)}, "
                                   "which this rename may not change")
            loc = _location(an, r.span)
            if loc is not None:
                changes.setdefault(loc.uri, []).append(T.TextEdit(loc.range, new_name))
    return T.WorkspaceEdit(changes=changes)


def _may_edit(an: Analysis, file: str) -> bool:
    """Never the stdlib (in a pip install it is inside site-packages); else
    what the server allows (open documents and the workspace)."""
    from rmr.typecheck import stdlib_dir
    real, std = os.path.realpath(file), os.path.realpath(stdlib_dir())
    if real == std or real.startswith(std + os.sep):
        return False
    return an.editable(file)


def _shown(an: Analysis, file: str) -> str:
    from rmr.typecheck import stdlib_dir
    real, std = os.path.realpath(file), os.path.realpath(stdlib_dir())
    if real.startswith(std + os.sep):
        return f"the stdlib module `{os.path.basename(file)}`"
    return f"`{file}` (outside the workspace)"


# ------------------------------------------------------------------ completion

def _snippet(info: PredicateInfo) -> str:
    names = info.param_names or (None,) * info.arity
    args = []
    for i, (ty, name) in enumerate(zip(info.types, names), start=1):
        placeholder = name or ("R" if i == 1 and ty == "robot" else ty.capitalize())
        args.append(f"${{{i}:{placeholder}}}")
    return f"{info.name}({', '.join(args)})"


@functools.lru_cache(maxsize=1)
def _grammar_parser() -> Lark:
    """The grammar's LALR tables without the AST callbacks: completion only
    asks which terminals may come next."""
    return Lark(grammar_text(), parser="lalr", lexer="basic", maybe_placeholders=False)


def _expected(tokens: list[Token]) -> set[str] | None:
    """Terminals that may come after `tokens` (one statement's prefix), or
    None when the prefix is already wrong."""
    ip = _grammar_parser().parse_interactive()
    try:
        for t in tokens:
            ip.feed_token(t)
    except UnexpectedInput:
        return None
    return set(ip.accepts())


def completion(an: Analysis, pos: T.Position) -> T.CompletionList:
    offset = an.index.offset(pos)
    if _in_comment_or_string(an, offset):
        return T.CompletionList(is_incomplete=False, items=[])
    line_start = an.index.starts[min(pos.line, len(an.index.starts) - 1)]
    m = re.search(r"[A-Za-z0-9_]*\Z", an.text[line_start:offset])
    word_start = offset - (len(m.group()) if m else 0)
    prefix = an.text[word_start:offset]
    lo, _ = an.statement_tokens(word_start)
    before = [t for t in an.tokens[lo:] if t.end_pos <= word_start]
    expected = _expected(before)
    if expected is None:
        expected = {"NAME", "VAR", *KEYWORD_TOKENS}
    in_head = any(t.type in ("LOLLI", "IMPLIES") for t in before) or (
        before[:1] and before[0].type == "ASSERT")
    in_type = bool(before) and before[0].type == "TYPE" and not any(t.type == "ENSURES" for t in before)
    depth = sum(1 for t in before if t.type == "LPAR") - sum(1 for t in before if t.type == "RPAR")
    items: list[T.CompletionItem] = []
    replace = an.index.range_of_offsets(word_start, offset)

    def add(label, kind, detail=None, insert=None, snippet=False, doc=None, extra_edits=None, sort="5",
            rng=None):
        items.append(T.CompletionItem(
            label=label, kind=kind, detail=detail, documentation=doc,
            text_edit=T.TextEdit(rng or replace, insert or label),
            insert_text_format=T.InsertTextFormat.Snippet if snippet else T.InsertTextFormat.PlainText,
            additional_text_edits=extra_edits, sort_text=sort + label))

    if before and before[-1].type == "INCLUDE":
        # The file name being typed may have its opening quote already.
        quote = an.text.rfind('"', before[-1].end_pos, offset)
        start = quote if quote >= 0 else word_start
        typed = an.text[start:offset].lstrip('"')
        rng = an.index.range_of_offsets(start, offset)
        for name in _includable(an):
            if name.startswith(typed):
                add(f'"{name}"', T.CompletionItemKind.File, "include", insert=f'"{name}".',
                    sort="1", rng=rng)
        return T.CompletionList(is_incomplete=False, items=items)
    if in_type and depth >= 1 and "NAME" in expected:
        for ty in TYPES:
            add(ty, T.CompletionItemKind.TypeParameter, "type", sort="1")
        return T.CompletionList(is_incomplete=False, items=_filter(items, prefix))
    if "VAR" in expected:
        seen = set()
        for t in before:
            if t.type == "VAR" and t.value != "_" and t.value not in seen:
                seen.add(t.value)
                ty = variable_type(an, offset, t.value)
                add(t.value, T.CompletionItemKind.Variable, ty or "variable", sort="0")
    if "NAME" in expected and not in_type and an.checked is not None:
        atom_position = depth == 0 or (before and before[0].type == "ASSERT" and depth == 1)
        if atom_position or (before and before[-1].type in ("BANG", "QUESTION", "LBRACE", "BAR")):
            for info in an.checked.predicates.values():
                if info.is_action and not in_head:
                    continue
                kind = T.CompletionItemKind.Function if info.is_action else T.CompletionItemKind.Struct
                add(info.name, kind, info.signature(), insert=_snippet(info), snippet=True,
                    doc=info.doc, sort="2" if not info.from_prelude else "3")
            if in_head:
                _stdlib_actions(an, add)
        if depth >= 1:
            for c, ty in sorted(an.checked.const_types.items()):
                add(c, T.CompletionItemKind.Constant, ty, sort="1")
    for tok, word in KEYWORD_TOKENS.items():
        if tok in expected:
            add(word, T.CompletionItemKind.Keyword, "keyword", sort="4")
    return T.CompletionList(is_incomplete=False, items=_filter(items, prefix))


def _includable(an: Analysis) -> list[str]:
    """.rmr files next to this one, then the stdlib modules (not the prelude)."""
    from rmr.typecheck import stdlib_dir
    names: list[str] = []
    here = os.path.dirname(an.path) if os.path.isabs(an.path) else ""
    for d in (here, stdlib_dir()):
        try:
            found = sorted(os.listdir(d)) if d else []
        except OSError:
            found = []
        for n in found:
            if n.endswith(".rmr") and n != "prelude.rmr" and n != os.path.basename(an.path) \
                    and n not in names:
                names.append(n)
    return names


def _in_comment_or_string(an: Analysis, offset: int) -> bool:
    if any(c.span.start < offset <= c.span.end and not (
            c.text.startswith("/*") and c.text.endswith("*/") and offset == c.span.end)
            for c in an.program.comments):
        return True
    tok = an.token_at(offset)
    return tok is not None and tok.type == "STRING" and tok.start_pos < offset < tok.end_pos


def _stdlib_actions(an: Analysis, add) -> None:
    """Actions of stdlib modules that are not included: completing one adds its include."""
    included = {m.path.rsplit("/", 1)[-1] for m in an.modules()}
    at = T.Range(T.Position(0, 0), T.Position(0, 0))
    for name, module in sorted(stdlib_actions().items()):
        if module in included or (an.checked and name in an.checked.predicates):
            continue
        add(name, T.CompletionItemKind.Function, f"action from the stdlib module {module}",
            insert=name + "(${1:R})", snippet=True, sort="6",
            extra_edits=[T.TextEdit(at, f'include "{module}".\n')])


def _filter(items: list[T.CompletionItem], prefix: str) -> list[T.CompletionItem]:
    seen, out = set(), []
    for it in items:
        if it.label.startswith(prefix) and it.label not in seen:
            seen.add(it.label)
            out.append(it)
    return out


# ------------------------------------------------------------------ symbols

def _short(text: str, width: int = 60) -> str:
    return text if len(text) <= width else text[:width - 1] + "…"


def document_symbols(an: Analysis) -> list[T.DocumentSymbol]:
    p = Printer(an.text)
    out = []
    for s in an.program.statements:
        rng = an.index.range(s.span)
        sel = rng
        if isinstance(s, A.Include):
            name, kind, detail = s.path, T.SymbolKind.File, "include"
            sel = an.index.range(s.path_span)
        elif isinstance(s, A.TypeDecl):
            name = s.name
            kind = T.SymbolKind.Function if s.is_action else T.SymbolKind.Struct
            detail = _short(p.statement(s))
            sel = an.index.range(s.name_span)
        elif isinstance(s, A.Fact):
            mark = {"temporary": "", "persistent": "!", "goal": "?"}[s.kind]
            name = _short(mark + p.atom(s.atom))
            kind = T.SymbolKind.Event if s.kind == "goal" else (
                T.SymbolKind.Constant if s.kind == "persistent" else T.SymbolKind.Variable)
            detail = {"temporary": "fact", "persistent": "persistent fact", "goal": "goal"}[s.kind]
            sel = an.index.range(s.atom.name_span)
        elif isinstance(s, A.Rule):
            name = _short(p.rule_line(s))
            kind, detail = T.SymbolKind.Method, "linear rule" if s.linear else "persistent rule"
        else:
            name = _short(p.statement(s))
            kind, detail = T.SymbolKind.Property, "time assertion"
        out.append(T.DocumentSymbol(name=name, kind=kind, range=rng, selection_range=sel, detail=detail))
    return out


def workspace_symbols(analyses: list[Analysis], query: str,
                      extra_programs: list[A.Program] = ()) -> list[T.WorkspaceSymbol]:
    """Declarations and undeclared predicates of the open programs (and any
    other parsed workspace files), whose name contains `query`."""
    q = query.lower()
    out, seen = [], set()

    def add(name, kind, uri, rng, container):
        key = (name, uri, rng.start.line)
        if q in name.lower() and key not in seen:
            seen.add(key)
            out.append(T.WorkspaceSymbol(name=name, kind=kind, location=T.Location(uri, rng),
                                         container_name=container))

    for an in analyses:
        for m in an.modules():
            idx = an.index_of(m.path)
            for s in m.program.statements:
                if isinstance(s, A.TypeDecl) and idx is not None:
                    add(s.name, T.SymbolKind.Function if s.is_action else T.SymbolKind.Struct,
                        an.uri_of(m.path), idx.range(s.name_span), m.path.rsplit("/", 1)[-1])
        if an.checked:
            for info in an.checked.predicates.values():
                if info.decl is None and info.first_use is not None:
                    loc = _location(an, info.first_use)
                    if loc:
                        add(info.name, T.SymbolKind.Struct, loc.uri, loc.range, "inferred")
    for prog in extra_programs:
        idx = LineIndex(prog.text)
        for s in prog.statements:
            if isinstance(s, A.TypeDecl):
                add(s.name, T.SymbolKind.Function if s.is_action else T.SymbolKind.Struct,
                    Path(prog.file).resolve().as_uri(), idx.range(s.name_span), prog.file.rsplit("/", 1)[-1])
    return out


# ------------------------------------------------------------------ semantic tokens

TOKEN_TYPES = ["variable", "enumMember", "function", "method", "operator", "keyword",
               "number", "string", "comment", "type"]
TOKEN_MODIFIERS = ["declaration", "defaultLibrary", "persistent", "goal"]
_TT = {n: i for i, n in enumerate(TOKEN_TYPES)}
_TM = {n: 1 << i for i, n in enumerate(TOKEN_MODIFIERS)}
LEGEND = T.SemanticTokensLegend(token_types=TOKEN_TYPES, token_modifiers=TOKEN_MODIFIERS)


TOKEN_INDEX = _TT


def classify(toks, preds) -> list[tuple[int, int, str, int]]:
    """(start, end, token type, modifiers) of the significant tokens. Only
    the tokens of one statement are looked at together, so a run of whole
    statements can be classified alone (the incremental analysis does)."""
    spans: list[tuple[int, int, str, int]] = []
    in_type = after_ensures = False
    depth = 0
    for i, t in enumerate(toks):
        nxt = toks[i + 1] if i + 1 < len(toks) else None
        prev = toks[i - 1] if i > 0 else None
        kind, mods = None, 0
        if t.type == "TYPE":
            in_type, after_ensures, depth = True, False, 0
        if t.type == "ENSURES":
            after_ensures = True
        if t.type == "LPAR":
            depth += 1
        elif t.type == "RPAR":
            depth -= 1
        if t.type == "VAR":
            kind = "variable"
        elif t.type == "NAME":
            is_decl_name = prev is not None and prev.type in ("TYPE", "ACTION")
            if is_decl_name or (nxt is not None and nxt.type == "LPAR"):
                info = preds.get(t.value)
                kind = "method" if info is not None and info.is_action else "function"
                if is_decl_name:
                    mods |= _TM["declaration"]
                if info is not None and info.from_prelude:
                    mods |= _TM["defaultLibrary"]
                if info is not None and info.persistent:
                    mods |= _TM["persistent"]
                if prev is not None and prev.type == "QUESTION":
                    mods |= _TM["goal"]
            elif in_type and not after_ensures and depth == 1:
                kind = "type"
            else:
                kind = "enumMember"
        elif t.type == "BANG":
            kind, mods = "operator", _TM["persistent"]
        elif t.type == "QUESTION":
            kind, mods = "operator", _TM["goal"]
        elif t.type in KEYWORD_TOKENS:
            kind = "keyword"
        elif t.type in ("INT", "FLOAT"):
            kind = "number"
        elif t.type == "STRING":
            kind = "string"
        if t.type == "DOT":
            in_type = False
        if kind is not None:
            spans.append((t.start_pos, t.end_pos, kind, mods))
    return spans


def semantic_tokens(an: Analysis) -> T.SemanticTokens:
    """Classified tokens (comments included), in document order, LSP-encoded;
    a token over several lines is split at each line end."""
    from rmr.lsp.incremental import encode_tokens
    preds = an.checked.predicates if an.checked else {}
    spans = classify(an.tokens, preds)
    spans += [(c.span.start, c.span.end, "comment", 0) for c in an.program.comments]
    spans.sort()
    data, _, _ = encode_tokens(an.text, spans, an.index.encoding)
    return T.SemanticTokens(data=data)


# ------------------------------------------------------------------ folding, formatting

def folding_ranges(an: Analysis) -> list[T.FoldingRange]:
    out = []

    def lines(span):
        r = an.index.range(span)
        return r.start.line, r.end.line

    for s in an.program.statements:
        first, last = lines(s.span)
        if last > first:
            out.append(T.FoldingRange(start_line=first, end_line=last,
                                      kind=T.FoldingRangeKind.Region))
    run: list[A.Comment] = []

    def flush():
        if len(run) >= 2:
            out.append(T.FoldingRange(start_line=lines(run[0].span)[0],
                                      end_line=lines(run[-1].span)[1],
                                      kind=T.FoldingRangeKind.Comment))
        run.clear()

    for c in an.program.comments:
        if c.text.startswith("/*") and lines(c.span)[1] > lines(c.span)[0]:
            flush()
            out.append(T.FoldingRange(start_line=lines(c.span)[0], end_line=lines(c.span)[1],
                                      kind=T.FoldingRangeKind.Comment))
        elif c.text.startswith("//"):
            if run and lines(c.span)[0] != lines(run[-1].span)[0] + 1:
                flush()
            run.append(c)
    flush()
    includes = [s for s in an.program.statements if isinstance(s, A.Include)]
    if len(includes) >= 2 and lines(includes[-1].span)[0] > lines(includes[0].span)[0]:
        out.append(T.FoldingRange(start_line=lines(includes[0].span)[0],
                                  end_line=lines(includes[-1].span)[1],
                                  kind=T.FoldingRangeKind.Imports))
    return sorted(out, key=lambda r: (r.start_line, r.end_line))


def formatting(an: Analysis) -> list[T.TextEdit] | None:
    """The whole document in the `rmrc fmt` layout; None when it has syntax errors."""
    try:
        formatted = format_source(an.text, an.path)
    except FormatError:
        return None
    if formatted == an.text:
        return []
    return [T.TextEdit(an.index.full_range(), formatted)]
