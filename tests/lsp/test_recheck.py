"""The partial re-check (rmr.typecheck.incremental) is an optimisation
only: after any sequence of statement edits, `CheckState.update` gives the
`CheckedProgram` a full check of the same program gives, field by field
(diagnostics in order, predicates, types, references), or declines."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rmr.lsp.incremental import MAX_PENDING, Carried, IncrementalAnalysis
from rmr.typecheck.checker import check_program
from rmr.typecheck.incremental import check_program_state
from tests.lsp.test_incremental import PATH, full_and_incremental_agree



HEADER = ("type action beep(robot).\n"
          "// where a robot is\n"
          "type at(robot, area).\n"
          "!edge(r1, r2). !edge(r2, r1).\n")


def statements():
    """One line of a program over a small vocabulary: facts, linear and
    persistent rules, comprehensions, assertions; most type-correct, some not."""
    i = st.integers(0, 5)
    n = st.integers(0, 12)
    return st.one_of(
        st.builds(lambda a, k: f"p{a}(r{k % 3 + 1}, {k}).", i, n),
        st.builds(lambda a, b, k: f"p{a}(R, N), N > {k}, M = N - 1 -o p{b}(R, M).", i, i, n),
        st.builds(lambda a, b: f"p{a}(R, N), !edge(R, B) -o p{b}(R, N), q{a % 3}(B, R).", i, i),
        st.builds(lambda a, b: f"p{a}(A, N) :- {{B | !edge(A, B) | p{b}(B, N)}}.", i, i),
        st.builds(lambda a, b: f"p{a}(R, N), at(R, L), L != t -o beep(R), p{b}(R, N).", i, i),
        st.builds(lambda a, b, k: f"assert(p{a}(R, N), p{b}(R, N), {k + 1}, beep(R)).", i, i, n),
        st.builds(lambda a: f"q{a}(R, S), !edge(R, S) -o q{a}(S, R).", st.integers(0, 2)),
        st.builds(lambda a: f"at(R, L), p{a}(R, N) -o at(R, L).", i),
        st.sampled_from(["p1(R, x) -o p2(R, 1).", "p0(R, N) -o beep(R), beep(N).",
                         "q0(R, S) -o p1(S, R).", "p3(r1, 2.5).", "// a comment",
                         "p9(R, N) -o p0(R, N).", "?p2(r1, 3).", "p1(R, N) -o q9(R)."]))


@st.composite
def sessions(draw):
    lines = draw(st.lists(statements(), min_size=3, max_size=14))
    edits = []
    size = len(lines)
    for _ in range(draw(st.integers(1, 10))):
        op = draw(st.sampled_from(["replace", "replace", "insert", "delete", "layout", "layout"]))
        k = draw(st.integers(0, max(0, size - 1)))
        if op == "layout":              # what the checker does not see: spacing, comments
            edits.append(("layout", k, draw(st.sampled_from(LAYOUTS))))
        elif op == "delete" and size > 1:
            edits.append(("delete", k, None))
            size -= 1
        elif op == "insert":
            edits.append(("insert", k, draw(statements())))
            size += 1
        else:
            edits.append(("replace", k, draw(statements())))
    return lines, edits


LAYOUTS = [lambda x: " " + x, lambda x: x + "  // note", lambda x: x.replace(", ", ",\n   ", 1),
           lambda x: x.replace(" ", "", 1), lambda x: "// above\n" + x,
           lambda x: x.replace("(", "( ", 1)]


def apply(lines, op, k, new):
    lines = list(lines)
    if op == "layout":
        lines[k] = new(lines[k])
    elif op == "delete":
        del lines[k]
    elif op == "insert":
        lines.insert(k, new)
    else:
        lines[k] = new
    return lines


def text_of(lines) -> str:
    return HEADER + "".join(line + "\n" for line in lines)


def common_prefix_length(a: str, b: str) -> int:
    n = 0
    while n < min(len(a), len(b)) and a[n] == b[n]:
        n += 1
    return n


def same_check(got, want):
    if isinstance(got, Carried):        # carried over layout edits: mapped when read
        got = got.materialize()
    assert got.diagnostics == want.diagnostics
    assert list(got.predicates.items()) == list(want.predicates.items())   # in order
    assert dict(got.var_types) == dict(want.var_types)
    assert dict(got.const_types) == dict(want.const_types)
    assert got.references == want.references
    for field in ("facts", "goals", "rules", "assertions"):
        assert getattr(got, field) == getattr(want, field), field
    assert [m.path for m in got.modules] == [m.path for m in want.modules]
    assert got.modules[-1].program is got.main


@settings(max_examples=80, deadline=None, suppress_health_check=list(HealthCheck))
@given(sessions())
def test_a_partial_recheck_equals_a_full_check(case):
    lines, edits = case
    text = text_of(lines)
    inc = IncrementalAnalysis(PATH, text)
    inc.analyse(lambda p, d: check_program_state(p, d))
    for op, k, new in edits:
        before = inc.doc.text
        lines = apply(lines, op, k, new)
        text = text_of(lines)
        # one edit of the buffer: the smallest that makes `text`
        a = common_prefix_length(before, text)
        z = common_prefix_length(before[a:][::-1], text[a:][::-1])
        inc.edit(a, len(before) - z, text[a:len(text) - z])
        assert inc.doc.text == text
        snap = inc.analyse(lambda p, d: check_program_state(p, d))
        want = check_program(snap.program, inc.doc.parse_diags())
        same_check(snap.checked, want)
    full_and_incremental_agree(inc, text, "utf-16")


def _program(n: int) -> str:
    return HEADER + "".join(f"p{i}(R, N), N > {i % 7}, M = N - 1 -o p{i + 1}(R, M).\n"
                            for i in range(n)) + f"p0(r1, 10).\n?p{n}(r1, 0).\n"


def test_a_token_edit_rechecks_only_its_statement_and_matches_a_full_check():
    text = _program(60)
    inc = IncrementalAnalysis(PATH, text)
    assert not inc.analyse(check_program_state).rechecked
    at = text.index("N > 3") + 4
    inc.edit(at, at + 1, "9")
    snap = inc.analyse(check_program_state)
    assert snap.rechecked
    same_check(snap.checked, check_program(snap.program, inc.doc.parse_diags()))
    # a new rule over known predicates whose types it only repeats
    at = text.index("\np20(") + 1
    inc.edit(at, at, "p3(R, N), N > 1 -o p4(R, N).\n")
    snap = inc.analyse(check_program_state)
    assert snap.rechecked
    same_check(snap.checked, check_program(snap.program, inc.doc.parse_diags()))
    full_and_incremental_agree(inc, inc.doc.text, "utf-8")


def test_edits_that_change_the_program_s_types_check_it_all():
    text = _program(30)
    inc = IncrementalAnalysis(PATH, text)
    inc.analyse(check_program_state)
    for old, new in [("N > 3", "N > 3.5"),           # p3's second argument becomes a float
                     ("type at(robot, area)", "type at(robot, int)"),   # a declaration
                     ("p0(r1, 10).", "p0(r1, x).")]:  # a type error
        at = inc.doc.text.index(old)
        inc.edit(at, at + len(old), new)
        snap = inc.analyse(check_program_state)
        assert not snap.rechecked, old
        full_and_incremental_agree(inc, inc.doc.text, "utf-16")


def test_layout_edits_carry_the_check_and_keep_the_state_for_a_token_edit():
    text = _program(60)
    inc = IncrementalAnalysis(PATH, text)
    inc.analyse(check_program_state)
    for old, new in [("p10(R, N), N", "p10( R,  N),\n   N"),     # spacing and a line break
                     ("p40(", "// a note\np40(")]:                # a comment
        at = inc.doc.text.index(old)
        inc.edit(at, at + len(old), new)
        snap = inc.analyse(check_program_state)
        assert snap.reused and snap.state is not None and len(snap.pending) >= 1
        same_check(snap.checked, check_program(snap.program, inc.doc.parse_diags()))
    # a token edit after them, below and above them: only its statement is checked
    for old, new in [("N > 3", "N > 6"), ("N > 5", "N > 2")]:
        at = inc.doc.text.index(old)
        inc.edit(at, at + len(old), new)
        snap = inc.analyse(check_program_state)
        assert snap.rechecked and not snap.pending
        same_check(snap.checked, check_program(snap.program, inc.doc.parse_diags()))
    full_and_incremental_agree(inc, inc.doc.text, "utf-8")


def test_a_layout_edit_of_a_declaration_then_a_token_edit_checks_it_all():
    text = _program(20)
    inc = IncrementalAnalysis(PATH, text)
    inc.analyse(check_program_state)
    at = inc.doc.text.index("type at(robot, area)")
    inc.edit(at + 4, at + 5, "   ")                  # the checker's own spans point here
    assert inc.analyse(check_program_state).reused
    at = inc.doc.text.index("N > 3") + 4
    inc.edit(at, at + 1, "9")
    snap = inc.analyse(check_program_state)
    assert not snap.rechecked and not snap.reused
    same_check(snap.checked, check_program(snap.program, inc.doc.parse_diags()))
    full_and_incremental_agree(inc, inc.doc.text, "utf-16")


def test_a_long_run_of_layout_edits_keeps_the_state_mapped():
    text = _program(40)
    inc = IncrementalAnalysis(PATH, text)
    inc.analyse(check_program_state)
    for k in range(2 * MAX_PENDING + 3):        # spaces in and out at two places
        at = inc.doc.text.index(f"p{5 if k % 4 < 2 else 25}(R, N), N")
        if k % 2 == 0:
            inc.edit(at, at, "  ")
        else:
            inc.edit(at - 2, at, "")
        snap = inc.analyse(check_program_state)
        assert snap.reused and snap.state is not None and len(snap.pending) < MAX_PENDING
    at = inc.doc.text.index("N > 4") + 4
    inc.edit(at, at + 1, "0")
    snap = inc.analyse(check_program_state)
    assert snap.rechecked
    same_check(snap.checked, check_program(snap.program, inc.doc.parse_diags()))
    full_and_incremental_agree(inc, inc.doc.text, "utf-8")
