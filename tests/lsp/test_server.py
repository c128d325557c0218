"""End to end: `rmr lsp` in a subprocess, driven by pytest-lsp."""

from __future__ import annotations

import asyncio
import pytest
from lsprotocol import types as T
from pytest_lsp import LanguageClient

from rmr.lsp.features import LEGEND
from rmr.parser.formatter import format_source
from rmr.parser.parse import lex
from tests.lsp.conftest import FIXTURES, ROOT, Doc

pytestmark = pytest.mark.asyncio
SAMPLES = sorted(ROOT.glob("samples/*.rmr"))


def codes(diags):
    return sorted(d.code for d in diags)


async def open_text(client, name: str, text: str) -> Doc:
    doc = Doc(client, FIXTURES / name, text)
    await doc.open()
    return doc


# ------------------------------------------------------------------ diagnostics

async def test_diagnostics_carry_code_range_and_warning_severity(client: LanguageClient):
    doc = Doc(client, FIXTURES / "corridor.rmr")
    diags = await doc.open()
    assert codes(diags) == ["W002"]
    (d,) = diags
    assert d.severity == T.DiagnosticSeverity.Warning and d.source == "rmr"
    assert d.range == T.Range(doc.pos("left(R)"), doc.pos("left(R)", 4))


async def test_diagnostics_have_related_locations(client: LanguageClient):
    doc = await open_text(client, "mismatch.rmr", "type count(robot, int).\ncount(r1, s).\n")
    (d,) = client.diagnostics[doc.uri]
    assert d.code == "E041" and d.severity == T.DiagnosticSeverity.Error
    assert d.range == T.Range(doc.pos("s)"), doc.pos("s)", 1))
    (rel,) = d.related_information
    assert rel.location.uri == doc.uri
    assert rel.location.range == T.Range(doc.pos("int"), doc.pos("int", 3))


async def test_several_syntax_errors_at_once(client: LanguageClient):
    doc = Doc(client, FIXTURES / "syntax_errors.rmr")
    diags = await doc.open()
    by_line = {d.range.start.line: d for d in diags if d.code.startswith("E")}
    assert by_line[1].code == "E004" and by_line[1].range.start == doc.pos(") -o")
    assert by_line[2].code == "E007"
    assert by_line[4].code == "E004" and "`)`" in by_line[4].message
    assert by_line[4].related_information, "the note says where the bracket opens"
    assert by_line[5].code == "E047" and by_line[5].range == T.Range(doc.pos("Location"),
                                                                       doc.pos("Location", 8))
    # The statements between the errors are still understood.
    symbols = await client.text_document_document_symbol_async(T.DocumentSymbolParams(doc.ident()))
    names = [s.name for s in symbols]
    assert "location(R, s)" in names and "ok(R)" in names and "ready(R, R)" in names


async def test_edit_sequence_through_invalid_states(client: LanguageClient):
    doc = await open_text(client, "typing.rmr", "location(R, s).\n")
    assert list(client.diagnostics[doc.uri]) == []
    rule = "location(R, L), L = s -o moveto(R, middle)."
    seen_errors = False
    # Type the rule a few characters at a time; the server answers throughout.
    for i in range(0, len(rule), 4):
        end = len(doc.text)
        diags = await doc.edit_and_wait(end, end, rule[i:i + 4])
        seen_errors |= any(d.severity == T.DiagnosticSeverity.Error for d in diags)
        hover = await client.text_document_hover_async(T.HoverParams(doc.ident(), doc.pos("location")))
        assert hover is not None and "type location(robot, area)." in hover.contents.value
    assert seen_errors
    assert doc.text.endswith(rule)
    assert [d for d in client.diagnostics[doc.uri] if d.severity == T.DiagnosticSeverity.Error] == []
    # Delete the closing parenthesis, then put it back.
    at = doc.text.rindex(")")
    diags = await doc.edit_and_wait(at, at + 1, "")
    assert "E004" in codes(diags)
    diags = await doc.edit_and_wait(at, at, ")")
    assert "E004" not in codes(diags)


async def test_changes_are_debounced(slow_client: LanguageClient):
    client = slow_client
    doc = Doc(client, FIXTURES / "burst.rmr", "p(r1).\n")
    await doc.open()
    waiter = client.wait_for_notification(T.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    for ch in "q(r1":
        doc.edit(len(doc.text), len(doc.text), ch)
    params = await asyncio.wait_for(waiter, 20)
    # One burst of edits, one publication, for the final version.
    assert params.version == doc.version
    assert [d.code for d in params.diagnostics] == ["E004"]
    again = client.wait_for_notification(T.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    with pytest.raises(asyncio.TimeoutError):
        await asyncio.wait_for(again, 1.0)


async def test_editing_an_included_file_rechecks_the_including_one(client: LanguageClient):
    main = Doc(client, FIXTURES / "corridor.rmr")
    await main.open()
    areas = Doc(client, FIXTURES / "areas.rmr")
    await areas.open()
    assert codes(client.diagnostics[main.uri]) == ["W002"]
    at = areas.text.index("type left(robot)") + len("type left(robot")
    areas.edit(at, at, ", int")
    # The including file is re-checked against the unsaved include buffer.
    for _ in range(400):
        if "E040" in codes(client.diagnostics[main.uri]):
            break
        await asyncio.sleep(0.05)
    assert "E040" in codes(client.diagnostics[main.uri])


# ------------------------------------------------------------------ hover

async def test_hover_action_from_prelude(client: LanguageClient):
    doc = Doc(client, FIXTURES / "corridor.rmr")
    await doc.open()
    h = await client.text_document_hover_async(T.HoverParams(doc.ident(), doc.pos("moveto(R, middle)", 2)))
    text = h.contents.value
    assert "type action moveto(robot R, area A) ensures location(R, A)." in text
    assert "**action**" in text and "prelude.rmr:" in text
    assert "ensures `location(R, A)`" in text
    assert "Move the robot to an area of the world" in text
    assert h.range == T.Range(doc.pos("moveto(R, middle)"), doc.pos("moveto(R, middle)", 6))


async def test_hover_kinds_docs_and_variable_types(client: LanguageClient):
    doc = Doc(client, FIXTURES / "corridor.rmr")
    await doc.open()
    h = await client.text_document_hover_async(T.HoverParams(doc.ident(), doc.pos("?location", 1)))
    assert "temporary fact" in h.contents.value and "goal" in h.contents.value
    assert "generated by `moveto`" in h.contents.value
    h = await client.text_document_hover_async(T.HoverParams(doc.ident(), doc.pos("report(R, late)")))
    assert "type action report(robot R, atom Why)." in h.contents.value
    assert "Tell the operator something went wrong." in h.contents.value
    assert "areas.rmr:" in h.contents.value
    h = await client.text_document_hover_async(T.HoverParams(doc.ident(), doc.pos("L = s", 0)))
    assert "L: area" in h.contents.value
    counting = Doc(client, FIXTURES / "counting.rmr")
    await counting.open()
    h = await client.text_document_hover_async(T.HoverParams(counting.ident(), counting.pos("M = N")))
    assert "M: int" in h.contents.value
    h = await client.text_document_hover_async(T.HoverParams(counting.ident(), counting.pos("!id(R", 1)))
    assert "persistent fact" in h.contents.value and "signature inferred from use" in h.contents.value
    h = await client.text_document_hover_async(T.HoverParams(counting.ident(), counting.pos("type count", 1)))
    assert h is None


# ------------------------------------------------------------------ definition, references

async def test_definition_across_prelude_includes_and_variables(client: LanguageClient):
    doc = Doc(client, FIXTURES / "corridor.rmr")
    await doc.open()
    (loc,) = await client.text_document_definition_async(
        T.DefinitionParams(doc.ident(), doc.pos("moveto(R, t)")))
    assert loc.uri.endswith("/stdlib/prelude.rmr")
    prelude = (ROOT / "stdlib" / "prelude.rmr").read_text().splitlines()
    assert prelude[loc.range.start.line][loc.range.start.character:loc.range.end.character] == "moveto"
    (loc,) = await client.text_document_definition_async(
        T.DefinitionParams(doc.ident(), doc.pos("left(R)")))
    assert loc.uri == (FIXTURES / "areas.rmr").as_uri() and loc.range.start.line == 3
    (loc,) = await client.text_document_definition_async(
        T.DefinitionParams(doc.ident(), doc.pos("L = middle")))
    assert loc.range.start == doc.pos("location(R, L), L = middle", 12)


async def test_references_of_predicates_and_of_variables_within_their_rule(client: LanguageClient):
    doc = Doc(client, FIXTURES / "corridor.rmr")
    await doc.open()
    refs = await client.text_document_references_async(T.ReferenceParams(
        context=T.ReferenceContext(include_declaration=True), text_document=doc.ident(),
        position=doc.pos("location(R, s)")))
    uris = {r.uri for r in refs}
    assert doc.uri in uris and any(u.endswith("/stdlib/prelude.rmr") for u in uris)
    here = [r for r in refs if r.uri == doc.uri]
    assert len(here) == doc.text.count("location(")
    no_decl = await client.text_document_references_async(T.ReferenceParams(
        context=T.ReferenceContext(include_declaration=False), text_document=doc.ident(),
        position=doc.pos("location(R, s)")))
    assert len(no_decl) == len(refs) - 1
    refs = await client.text_document_references_async(T.ReferenceParams(
        context=T.ReferenceContext(include_declaration=True), text_document=doc.ident(),
        position=doc.pos("L = s -o moveto(R, t)")))
    line = doc.pos("L = s -o moveto(R, t)").line
    assert len(refs) == 2 and {r.range.start.line for r in refs} == {line}


# ------------------------------------------------------------------ rename

async def test_rename_predicate_across_files_and_refuse_prelude(client: LanguageClient):
    doc = Doc(client, FIXTURES / "corridor.rmr")
    await doc.open()
    rng = await client.text_document_prepare_rename_async(
        T.PrepareRenameParams(doc.ident(), doc.pos("left(R)", 1)))
    assert rng == T.Range(doc.pos("left(R)"), doc.pos("left(R)", 4))
    edit = await client.text_document_rename_async(
        T.RenameParams(doc.ident(), doc.pos("left(R)", 1), "departed"))
    assert set(edit.changes) == {doc.uri, (FIXTURES / "areas.rmr").as_uri()}
    assert "departed(R)" in doc.apply(edit.changes[doc.uri])
    prep = await client.text_document_prepare_rename_async(
        T.PrepareRenameParams(doc.ident(), doc.pos("moveto(R, t)")))
    assert prep is None
    with pytest.raises(Exception, match="stdlib prelude"):
        await client.text_document_rename_async(
            T.RenameParams(doc.ident(), doc.pos("moveto(R, t)"), "go"))
    with pytest.raises(Exception, match="not a predicate name"):
        await client.text_document_rename_async(
            T.RenameParams(doc.ident(), doc.pos("left(R)"), "Departed"))


async def test_rename_variable_within_its_rule(client: LanguageClient):
    doc = Doc(client, FIXTURES / "corridor.rmr")
    await doc.open()
    target = "location(R, L), L = s -o moveto(R, t)."
    edit = await client.text_document_rename_async(
        T.RenameParams(doc.ident(), doc.pos(target, 12), "Where"))
    after = doc.apply(edit.changes[doc.uri])
    assert "location(R, Where), Where = s -o moveto(R, t)." in after
    assert after.count("Where") == 2
    assert "location(R, L), L = s -o moveto(R, middle)." in after
    with pytest.raises(Exception, match="not a variable name"):
        await client.text_document_rename_async(T.RenameParams(doc.ident(), doc.pos(target, 12), "w"))


# ------------------------------------------------------------------ completion

async def completion_labels(client, doc, pos):
    result = await client.text_document_completion_async(T.CompletionParams(doc.ident(), pos))
    items = result.items if isinstance(result, T.CompletionList) else result
    return {i.label: i for i in items}


async def test_completion_in_an_incomplete_rule(client: LanguageClient):
    text = (FIXTURES / "corridor.rmr").read_text() + "location(R, Here), Here = s -o mo"
    doc = await open_text(client, "incomplete.rmr", text)
    items = await completion_labels(client, doc, doc.pos("-o mo", 5))
    assert "moveto" in items
    assert items["moveto"].text_edit.new_text == "moveto(${1:R}, ${2:A})"
    assert items["moveto"].insert_text_format == T.InsertTextFormat.Snippet
    assert "report" not in items, "the typed prefix filters"
    items = await completion_labels(client, doc, doc.pos("-o mo", 3))
    assert items["report"].text_edit.new_text == "report(${1:R}, ${2:Why})"
    assert "location" in items and "left" in items
    # Variables bound earlier in the rule, inside the argument list.
    doc.edit(len(doc.text), len(doc.text), "veto(R, ")
    items = await completion_labels(client, doc, doc.pos("moveto(R, ", 10, nth=doc.text.count("moveto(R, ") - 1))
    assert {"R", "Here"} <= set(items)
    assert items["Here"].detail in ("area", "variable")
    assert "middle" in items and items["middle"].kind == T.CompletionItemKind.Constant


async def test_completion_of_keywords_stdlib_and_no_actions_in_bodies(client: LanguageClient):
    doc = await open_text(client, "blank.rmr", "\n")
    items = await completion_labels(client, doc, T.Position(0, 0))
    assert {"type", "include", "assert"} <= set(items)
    assert {"location", "neighbor", "position"} <= set(items)
    assert "moveto" not in items, "an action is not a fact of a body"
    doc.edit(0, 0, "// loc")
    assert await completion_labels(client, doc, doc.pos("loc", 3)) == {}, "nothing inside a comment"
    doc.edit(0, len(doc.text), "type action go(r")
    items = await completion_labels(client, doc, doc.pos("(r", 2))
    assert "robot" in items and items["robot"].kind == T.CompletionItemKind.TypeParameter
    doc.edit(0, len(doc.text), "include ")
    items = await completion_labels(client, doc, doc.pos("include ", 8))
    assert {'"areas.rmr"', '"formation.rmr"'} <= set(items)
    assert items['"formation.rmr"'].text_edit.new_text == '"formation.rmr".'
    doc.edit(len(doc.text), len(doc.text), '"form')
    items = await completion_labels(client, doc, doc.pos('"form', 5))
    assert set(items) == {'"formation.rmr"'}
    assert doc.apply([items['"formation.rmr"'].text_edit]) == 'include "formation.rmr".'
    doc.edit(0, len(doc.text), "p(R) -o form")
    items = await completion_labels(client, doc, doc.pos("form", 4))
    assert "form_line" in items
    (edit,) = items["form_line"].additional_text_edits
    assert edit.new_text == 'include "formation.rmr".\n'


# ------------------------------------------------------------------ symbols

async def test_document_and_workspace_symbols(client: LanguageClient):
    doc = Doc(client, FIXTURES / "corridor.rmr")
    await doc.open()
    symbols = await client.text_document_document_symbol_async(T.DocumentSymbolParams(doc.ident()))
    kinds = {s.name: s.kind for s in symbols}
    assert kinds["moveto"] == T.SymbolKind.Function
    assert kinds["?location(R, middle)"] == T.SymbolKind.Event
    assert kinds["location(R, L), L = s -o moveto(R, middle)."] == T.SymbolKind.Method
    assert kinds["areas.rmr"] == T.SymbolKind.File
    assertion = [s for s in symbols if s.detail == "time assertion"]
    assert len(assertion) == 1 and assertion[0].range.start.line == doc.pos("assert(").line
    found = await client.workspace_symbol_async(T.WorkspaceSymbolParams(query="rep"))
    assert any(s.name == "report" and s.location.uri.endswith("areas.rmr") for s in found)
    found = await client.workspace_symbol_async(T.WorkspaceSymbolParams(query="count"))
    assert any(s.name == "count" and s.location.uri.endswith("counting.rmr") for s in found), \
        "files of the workspace that are not open are searched too"


# ------------------------------------------------------------------ semantic tokens

def decode_tokens(doc: Doc, data: list[int]):
    """(text, type, modifiers) per token."""
    out, line, char = [], 0, 0
    lines = doc.text.split("\n")
    for i in range(0, len(data), 5):
        dl, dc, length, ty, mods = data[i:i + 5]
        line += dl
        char = char + dc if dl == 0 else dc
        units = lines[line].encode("utf-16-le")
        text = units[2 * char:2 * (char + length)].decode("utf-16-le")
        names = {m for j, m in enumerate(LEGEND.token_modifiers) if mods & (1 << j)}
        out.append((text, LEGEND.token_types[ty], names))
    return out


async def test_semantic_tokens(client: LanguageClient):
    doc = Doc(client, FIXTURES / "corridor.rmr")
    await doc.open()
    result = await client.text_document_semantic_tokens_full_async(T.SemanticTokensParams(doc.ident()))
    toks = decode_tokens(doc, result.data)
    kinds = {}
    for text, ty, mods in toks:
        kinds.setdefault((text, ty), mods)
    assert ("R", "variable") in kinds and ("s", "enumMember") in kinds
    assert ("location", "function") in kinds and ("moveto", "method") in kinds
    assert "defaultLibrary" in kinds[("moveto", "method")]
    assert "goal" in kinds[("?", "operator")]
    assert ("type", "keyword") in kinds and ("include", "keyword") in kinds
    assert ("robot", "type") in kinds and ("10", "number") in kinds
    assert ('"areas.rmr"', "string") in kinds
    comments = [t for t, ty, _ in toks if ty == "comment"]
    assert comments[0].startswith("// The thesis")
    assert "   or it reports. */" in comments, "a block comment is one token per line"


async def test_utf16_positions_with_non_bmp_characters(client: LanguageClient):
    doc = Doc(client, FIXTURES / "unicode.rmr")
    await doc.open()
    result = await client.text_document_semantic_tokens_full_async(T.SemanticTokensParams(doc.ident()))
    toks = decode_tokens(doc, result.data)
    assert ("label", "function", set()) in toks
    assert ('"🤖 robot"', "string", set()) in toks
    h = await client.text_document_hover_async(T.HoverParams(doc.ident(), doc.pos("X -o")))
    assert h.range == T.Range(doc.pos("X -o"), doc.pos("X -o", 1))
    (w,) = [d for d in client.diagnostics[doc.uri] if d.code == "W005"] or [None]
    assert w is None or w.range.start == doc.pos("Y =")


# ------------------------------------------------------------------ formatting, code actions, folding

async def test_formatting_uses_the_formatter(client: LanguageClient):
    doc = Doc(client, FIXTURES / "corridor.rmr")
    await doc.open()
    edits = await client.text_document_formatting_async(T.DocumentFormattingParams(
        doc.ident(), T.FormattingOptions(tab_size=4, insert_spaces=True)))
    assert doc.apply(edits) == format_source(doc.text)
    bad = Doc(client, FIXTURES / "syntax_errors.rmr")
    await bad.open()
    edits = await client.text_document_formatting_async(T.DocumentFormattingParams(
        bad.ident(), T.FormattingOptions(tab_size=4, insert_spaces=True)))
    assert not edits
    assert any("syntax errors" in m.message for m in client.messages)


async def fixes_for(client, doc, code):
    diags = [d for d in client.diagnostics[doc.uri] if d.code == code]
    assert diags, f"no {code} in {client.diagnostics[doc.uri]}"
    return await client.text_document_code_action_async(T.CodeActionParams(
        doc.ident(), diags[0].range, T.CodeActionContext(diagnostics=diags)))


async def test_quick_fixes_keyed_by_code(client: LanguageClient):
    doc = await open_text(client, "fixes.rmr", "!id(r1, 1).\nid(R, X) -o q(R).\nq(R) -o beep(R, 3)\nq(R).\n")
    (rename, anonymous) = await fixes_for(client, doc, "W005")
    assert rename.title == "Rename `X` to `_X`"
    assert "id(R, _X) -o q(R)." in doc.apply(rename.edit.changes[doc.uri])
    (dot,) = await fixes_for(client, doc, "E007")
    assert "q(R) -o beep(R, 3).\n" in doc.apply(dot.edit.changes[doc.uri])
    doc.text = doc.apply(dot.edit.changes[doc.uri])
    await doc.edit_and_wait(0, len(doc.text), doc.text)
    (declare,) = await fixes_for(client, doc, "W001")
    fixed = doc.apply(declare.edit.changes[doc.uri])
    assert fixed.startswith("type action beep(robot, int).\n")


async def test_quick_fixes_for_undeclared_actions(client: LanguageClient):
    doc = await open_text(client, "actions.rmr", "p(r1).\np(R) -o go(R, s).\ntype action go(robot, area).\n"
                          "p(R) -o form_line(R).\n")
    results = await fixes_for(client, doc, "E043")
    titles = [a.title for a in results]
    assert "Move the declaration of `go` above its first use" in titles
    move = results[titles.index("Move the declaration of `go` above its first use")]
    assert doc.apply(move.edit.changes[doc.uri]).startswith(
        "p(r1).\ntype action go(robot, area).\np(R) -o go(R, s).\np(R) -o form_line(R).\n")
    diags = [d for d in client.diagnostics[doc.uri] if d.code == "E043" and "formation" in d.message]
    (include, declare) = await client.text_document_code_action_async(T.CodeActionParams(
        doc.ident(), diags[0].range, T.CodeActionContext(diagnostics=diags)))
    assert doc.apply(include.edit.changes[doc.uri]).startswith('include "formation.rmr".\n')
    assert include.is_preferred and not declare.is_preferred
    # The inferred signature: form_line's one argument is the robot.
    assert "type action form_line(robot).\np(R) -o form_line(R)." in doc.apply(declare.edit.changes[doc.uri])


async def test_folding_ranges(client: LanguageClient):
    doc = await open_text(client, "fold.rmr", "// one\n// two\np(R),\n  q(R)\n  -o r(R).\n/* a\n b */\n")
    ranges = await client.text_document_folding_range_async(T.FoldingRangeParams(doc.ident()))
    got = {(r.start_line, r.end_line, r.kind) for r in ranges}
    assert got == {(0, 1, T.FoldingRangeKind.Comment), (2, 4, T.FoldingRangeKind.Region),
                   (5, 6, T.FoldingRangeKind.Comment)}


# ------------------------------------------------------------------ samples

@pytest.mark.parametrize("path", SAMPLES, ids=lambda p: p.name)
async def test_every_feature_answers_on_the_samples(client: LanguageClient, path):
    doc = Doc(client, path)
    diags = await doc.open()
    assert not [d for d in diags if d.severity == T.DiagnosticSeverity.Error], diags
    symbols = await client.text_document_document_symbol_async(T.DocumentSymbolParams(doc.ident()))
    assert symbols
    tokens = await client.text_document_semantic_tokens_full_async(T.SemanticTokensParams(doc.ident()))
    decoded = decode_tokens(doc, tokens.data)
    assert all(text.strip() for text, _, _ in decoded)
    await client.text_document_folding_range_async(T.FoldingRangeParams(doc.ident()))
    edits = await client.text_document_formatting_async(T.DocumentFormattingParams(
        doc.ident(), T.FormattingOptions(tab_size=4, insert_spaces=True)))
    assert doc.apply(edits) == format_source(doc.text)
    # Every predicate occurrence has a hover with its signature and a definition.
    toks = lex(doc.text).tokens
    for t, nxt in zip(toks, toks[1:]):
        if t.type == "NAME" and nxt.type == "LPAR":
            pos = doc._pos_of(t.start_pos)
            h = await client.text_document_hover_async(T.HoverParams(doc.ident(), pos))
            assert h is not None and f" {t.value}(" in h.contents.value
            defs = await client.text_document_definition_async(T.DefinitionParams(doc.ident(), pos))
            assert defs
        elif t.type == "VAR" and t.value != "_":
            pos = doc._pos_of(t.start_pos)
            h = await client.text_document_hover_async(T.HoverParams(doc.ident(), pos))
            assert h is not None and f"{t.value}: " in h.contents.value

