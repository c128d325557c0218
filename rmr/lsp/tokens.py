"""What the full analysis (features.py) and the incremental one
(incremental.py) both put on the wire, so that they import this module and
not each other: the semantic-token legend and the classification of a
statement's tokens, and diagnostics as the JSON the server publishes."""

from __future__ import annotations

from lsprotocol import types as T

from rmr.diagnostics import Diagnostic

SOURCE = "rmr"

KEYWORDS = ("include", "type", "action", "ensures", "assert", "true", "false", "and", "or", "not")
KEYWORD_TOKENS = {k.upper(): k for k in KEYWORDS}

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
