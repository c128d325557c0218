"""Incremental analysis is an optimisation only: after any sequence of edits
it gives exactly the diagnostics, symbols, folding ranges and semantic
tokens (in every encoding) of a full analysis of the same text."""

from __future__ import annotations

import json

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pygls.protocol import default_converter

from rmr.lsp import features as F
from rmr.lsp.analysis import Analysis, analyze
from rmr.lsp.incremental import IncrementalAnalysis, LiveAnalysis
from rmr.lsp.positions import ENCODINGS, LineIndex
from rmr.typecheck.checker import check_program
from tests.fmt.programs import programs
from tests.lsp.conftest import FIXTURES
from tests.lsp.test_edit_fuzz import SNIPPETS

CONVERTER = default_converter()
PATH = str(FIXTURES / "incremental.rmr")
URI = (FIXTURES / "incremental.rmr").as_uri()


def check(program, diags):
    return check_program(program, diags)


def full_and_incremental_agree(inc: IncrementalAnalysis, text: str, encoding: str):
    assert inc.doc.text == text
    inc.analyse(check)
    full = analyze(text, PATH, URI, encoding=encoding)
    got = inc.own_diagnostics()
    assert [(d.code, d.message, d.span, d.notes) for d in got] == \
        [(d.code, d.message, d.span, d.notes) for d in full.diagnostics]
    want_tokens = F.semantic_tokens(full).data
    assert inc.semantic_data(encoding) == want_tokens
    # The delta from the last tokens sent, made from the changed chunks only.
    last = getattr(inc, "_sem_last", None)
    data, edit = inc.semantic_delta(encoding)
    assert data == want_tokens
    if edit is not None:
        before = list(last[3])
        before[edit.start:edit.start + edit.delete_count] = edit.data
        assert before == want_tokens
    program, checked = inc.real_view()
    view = Analysis(URI, PATH, text, LineIndex(text, encoding), program, checked, got)
    assert F.document_symbols(view) == F.document_symbols(full)
    assert F.folding_ranges(view) == F.folding_ranges(full)
    assert F.diagnostics(view) == F.diagnostics(full)

    def related(file):
        idx = full.index_of(file)
        return (full.uri_of(file), idx) if idx is not None else None
    # What the server publishes (JSON built from per-chunk caches) is what
    # the full analysis's diagnostics serialise to.
    want = [CONVERTER.unstructure(d) for d in F.diagnostics(full)]
    assert json.loads(inc.diagnostics_json(encoding, URI, related)) == want
    index = inc.index(encoding)
    for off in range(0, len(text) + 1, max(1, len(text) // 7)):
        p = full.index.position(off)
        assert index.position(off) == p and index.offset(p) == full.index.offset(p)
    # The server's live view answers requests as the full analysis does.
    live = LiveAnalysis(inc, URI, encoding, lambda path: True)
    for off in range(0, len(text) + 1, max(1, len(text) // 23)):
        p = full.index.position(off)
        for feature in (F.hover, F.definition, F.references, F.completion):
            assert feature(live, p) == feature(full, p), (feature.__name__, off)
    assert F.document_symbols(live) == F.document_symbols(full)
    assert F.folding_ranges(live) == F.folding_ranges(full)
    assert F.workspace_symbols([live], "") == F.workspace_symbols([full], "")


@st.composite
def sessions(draw):
    text = draw(programs())
    steps = []
    length = len(text)
    for _ in range(draw(st.integers(1, 10))):
        if draw(st.booleans()) or length == 0:
            at = draw(st.integers(0, length))
            new = draw(SNIPPETS)
            steps.append((at, at, new))
            length += len(new)
        else:
            a = draw(st.integers(0, length))
            b = draw(st.integers(a, min(length, a + 40)))
            new = draw(st.sampled_from(["", " ", "\n", "\n\n", "x"]))
            steps.append((a, b, new))
            length += len(new) - (b - a)
        steps.append(draw(st.booleans()))          # analyse here, or edit on first
    return text, steps, draw(st.sampled_from(ENCODINGS))


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(sessions())
def test_incremental_analysis_equals_full_analysis(case):
    text, steps, encoding = case
    inc = IncrementalAnalysis(PATH, text)
    full_and_incremental_agree(inc, text, encoding)
    for step in steps:
        if step is True:
            full_and_incremental_agree(inc, text, encoding)
        elif step is False:
            continue
        else:
            a, b, new = step
            text = text[:a] + new + text[b:]
            inc.edit(a, b, new)
    full_and_incremental_agree(inc, text, encoding)


def test_layout_edits_reuse_the_check_and_real_edits_do_not():
    text = "".join(f"p{i}(R, N), N > {i} -o p{i + 1}(R, N).\n" for i in range(40)) + "p0(r1, 3).\n"
    inc = IncrementalAnalysis(PATH, text)
    first = inc.analyse(check)
    assert not first.reused
    mid = text.index("p20(")
    chunk_ids = [id(c) for c in inc.doc.chunks]
    inc.edit(mid, mid, "  ")                         # spacing only
    assert inc.analyse(check).reused
    # Only the edited chunk was re-parsed; the others are the same objects.
    assert sum(id(c) not in chunk_ids for c in inc.doc.chunks) == 1
    inc.edit(mid, mid, "// note\n")                  # a comment
    assert inc.analyse(check).reused
    inc.edit(mid, mid + 2, "q")                      # a token
    assert not inc.analyse(check).reused
    full_and_incremental_agree(inc, inc.doc.text, "utf-16")


def test_an_unterminated_comment_reaches_to_the_end_and_back():
    text = "".join(f"p{i}(R) -o p{i + 1}(R).\n" for i in range(30)) + "p0(r1).\n"
    inc = IncrementalAnalysis(PATH, text)
    mid = text.index("p10(")
    for a, b, new in [(mid, mid, "/* "), (mid, mid + 3, ""), (mid, mid, '"'), (mid, mid + 1, ""),
                      (len(text) - 1, len(text), ""), (0, 0, "\n\n")]:
        text = text[:a] + new + text[b:]
        inc.edit(a, b, new)
        full_and_incremental_agree(inc, text, "utf-8")


def test_published_json_follows_notes_and_lines_across_reused_runs():
    # E040's note points back at the first use: edits between the two, above
    # and below them must move what the reused JSON says
    text = ("p0(R, N) -o p1(R, N).\n" + "".join(f"p{i}(R, N) -o p{i + 1}(R, N).\n" for i in range(1, 30))
            + "p1(R) -o p2(R, 1).\n" + "".join(f"q{i}(R) -o q{i + 1}(R).\n" for i in range(20))
            + "p0(r1, 3). q0(r1).\n")
    inc = IncrementalAnalysis(PATH, text)
    full_and_incremental_agree(inc, text, "utf-16")
    for at_text, new in [("p10(R", "\n\n"), ("q5(R)", "// c\n"), ("p0(R, N) -o", " "),
                         ("q3(R) -o q4", "q3(R) -o q44"), ("p20(R", "\n")]:
        at = text.index(at_text)
        text = text[:at] + new + text[at + (len(at_text) if new.startswith("q3") else 0):]
        inc.edit(at, at + (len(at_text) if new.startswith("q3") else 0), new)
        full_and_incremental_agree(inc, text, "utf-16")
