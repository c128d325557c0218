"""Incremental analysis of one editor buffer: an edit re-lexes and re-parses
only the statements it touches, and the checker runs again only when the
edit changed what the checker sees.

The buffer is a sequence of chunks: runs of whole lines, cut at a line start
whose previous line ends with a `.` (the last lexeme there). Every `.` ends
a statement and the lexer has no state at a line start after one, so a chunk
lexes and parses alike alone or in its file.

Spans that survive edits above them: each chunk's tokens and AST carry
*virtual* positions, `slot << SLOT_BITS` plus the position inside the chunk
(lines likewise). Slots increase along the buffer, so virtual positions
order as real ones do, and an edit above a chunk changes only the chunk's
real start, never its spans: its AST objects are reused as they are. Real
positions are computed at the boundary (diagnostics, semantic tokens, and a
real-coordinate view for the other features).

Invariant (tested by a hypothesis property): after any sequence of edits the
diagnostics, symbols and semantic tokens equal those of a full analysis of
the same text.
"""

from __future__ import annotations

import bisect
import dataclasses
import itertools
import json
import logging
import operator
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import NamedTuple

from lark import Token
from lsprotocol import types as T

from rmr.diagnostics import Diagnostic, Note, sort_key
from rmr.parser import ast as A
from rmr.parser.ast import Span
from rmr.parser.parse import lex, parse_lexed
from rmr.lsp.analysis import Analysis
from rmr.lsp.positions import UTF16, LineIndex, line_starts, units
from rmr.typecheck import CheckedProgram, Module, Reference
from rmr.typecheck.checker import check_program
from rmr.typecheck.incremental import CheckState, _goal_or_structure, common_prefix

log = logging.getLogger(__name__)

SLOT_BITS = 25                  # > log2 of the largest file (16 MB) and of its line count
MASK = (1 << SLOT_BITS) - 1
SPACING = 1 << 12               # distance between the slots of a fresh layout
_INF = float("inf")
MAX_PENDING = 32                # layout edits a check state is carried over before it is mapped


class Chunk:
    """Whole lines of the buffer and what they lex and parse to, in virtual
    positions. Immutable once built, except for the caches."""
    __slots__ = ("slot", "text", "tokens", "comments", "statements", "diags", "nlines",
                 "lsp_nlines", "pred_names", "sem", "real_cache", "lindex")

    def __init__(self, slot, text, tokens, comments):
        self.slot = slot
        self.text = text
        self.tokens = tokens
        self.comments = comments
        self.statements: list = []
        self.diags: list[Diagnostic] = []
        self.nlines = text.count("\n")
        self.lsp_nlines = len(line_starts(text)) - 1
        self.pred_names = _pred_names(tokens)
        self.sem = None              # (encoding, data, first_line, last_line)
        self.real_cache = None       # (roff, rline, statements in real positions, id map)
        self.lindex = None           # LineIndex of `text`, for one encoding

    def line_index(self, encoding: str) -> LineIndex:
        if self.lindex is None or self.lindex.encoding != encoding:
            self.lindex = LineIndex(self.text, encoding)
        return self.lindex


def _pred_names(tokens) -> frozenset:
    out = set()
    for k, t in enumerate(tokens):
        if t.type == "NAME" and ((k + 1 < len(tokens) and tokens[k + 1].type == "LPAR")
                                 or (k > 0 and tokens[k - 1].type in ("TYPE", "ACTION"))):
            out.add(t.value)
    return frozenset(out)


def _shift_span(s: Span, ob: int, lb: int) -> Span:
    return Span(s.file, s.line + lb, s.col, s.end_line + lb, s.end_col, s.start + ob, s.end + ob)


def _cuts(text: str, tokens, comments, diags) -> tuple[list[int], bool]:
    """Chunk starts in `text` (lexed locally), and whether its end is a clean
    cut (its last lexeme is a `.` with a line break after it)."""
    cstarts = [c.span.start for c in comments]
    dstarts = sorted(d.span.start for d in diags)
    cuts = [0]
    n = len(text)
    for k, t in enumerate(tokens):
        if t.type != "DOT":
            continue
        nl = text.find("\n", t.end_pos)
        if nl < 0:
            break
        q = nl + 1
        nxt = tokens[k + 1].start_pos if k + 1 < len(tokens) else _INF
        ci = bisect.bisect_left(cstarts, t.end_pos)
        di = bisect.bisect_left(dstarts, t.end_pos)
        first_after = min(nxt, cstarts[ci] if ci < len(cstarts) else _INF,
                          dstarts[di] if di < len(dstarts) else _INF)
        if first_after >= q and q < n:
            cuts.append(q)
    clean = False
    if tokens and tokens[-1].type == "DOT":
        end = tokens[-1].end_pos
        clean = (text.find("\n", end) >= 0
                 and not (cstarts and cstarts[-1] >= end) and not (dstarts and dstarts[-1] >= end))
    cuts.append(n)
    return cuts, clean


def _build_chunks(text: str, path: str, slots) -> tuple[list[Chunk], bool]:
    """Lex `text` (starting at a line start), cut it into chunks placed at
    `slots(m)` and parse them. Returns the chunks and whether the end is clean."""
    lexed = lex(text, path)
    tokens, comments, ldiags = lexed.tokens, lexed.comments, lexed.diagnostics
    cuts, clean = _cuts(text, tokens, comments, ldiags)
    m = len(cuts) - 1
    slot_list = slots(m)
    if slot_list is None:
        return None, clean
    tstarts = [t.start_pos for t in tokens]
    cstarts = [c.span.start for c in comments]
    chunks: list[Chunk] = []
    all_tokens, all_comments, all_diags = [], [], []
    line = 1
    ldiags = sorted(ldiags, key=lambda d: d.span.start)
    dstarts = [d.span.start for d in ldiags]
    for k in range(m):
        c0, c1 = cuts[k], cuts[k + 1]
        slot = slot_list[k]
        ob = (slot << SLOT_BITS) - c0
        lb = (slot << SLOT_BITS) - (line - 1)
        t0, t1 = bisect.bisect_left(tstarts, c0), bisect.bisect_left(tstarts, c1)
        toks = [Token(t.type, t.value, t.start_pos + ob, t.line + lb, t.column, t.end_line + lb,
                      t.end_column, t.end_pos + ob) for t in tokens[t0:t1]]
        k0, k1 = bisect.bisect_left(cstarts, c0), bisect.bisect_left(cstarts, c1)
        coms = [A.Comment(c.text, _shift_span(c.span, ob, lb)) for c in comments[k0:k1]]
        d0, d1 = bisect.bisect_left(dstarts, c0), bisect.bisect_left(dstarts, c1)
        all_diags += [Diagnostic(d.code, d.message, _shift_span(d.span, ob, lb)) for d in ldiags[d0:d1]]
        chunk = Chunk(slot, text[c0:c1], toks, coms)
        line += chunk.nlines
        chunks.append(chunk)
        all_tokens += toks
        all_comments += coms
    program, diags = parse_lexed(all_tokens, all_comments, all_diags, path)
    by_slot = {c.slot: c for c in chunks}
    for s in program.statements:
        by_slot[s.span.start >> SLOT_BITS].statements.append(s)
    for d in diags:
        by_slot.get(d.span.start >> SLOT_BITS, chunks[-1]).diags.append(d)
    return chunks, clean


_STATEMENTS = operator.attrgetter("statements")
_COMMENTS = operator.attrgetter("comments")
_DIAGS = operator.attrgetter("diags")
_SLOT = operator.attrgetter("slot")
_TEXT = operator.attrgetter("text")
_NLINES = operator.attrgetter("nlines")
_LSP_NLINES = operator.attrgetter("lsp_nlines")


class Document:
    """The chunks of one buffer and where each starts in the real text."""

    def __init__(self, path: str, text: str):
        self.path = path
        self.rebuild(text)

    def rebuild(self, text: str) -> None:
        self.text = text
        self.chunks, _ = _build_chunks(text, self.path, lambda m: [SPACING * (k + 1) for k in range(m)])
        self._layout()

    def _layout(self) -> None:
        chunks = self.chunks
        head = chunks[:-1]          # (map over attrgetters: C speed; this runs on every edit)
        self.slots = list(map(_SLOT, chunks))
        self.roffs = list(itertools.accumulate(map(len, map(_TEXT, head)), initial=0))
        self.rlines = list(itertools.accumulate(map(_NLINES, head), initial=1))
        self.llines = list(itertools.accumulate(map(_LSP_NLINES, head), initial=0))

    def index_of_slot(self, slot: int) -> int | None:
        k = bisect.bisect_left(self.slots, slot)
        return k if k < len(self.slots) and self.slots[k] == slot else None

    def edit(self, a: int, b: int, new: str):
        """Replace real offsets [a, b) by `new`. Returns (old chunks, new
        chunks) of the part re-parsed, or None after a full rebuild."""
        text = self.text[:a] + new + self.text[b:]
        delta = len(new) - (b - a)
        n = len(self.chunks)
        i = max(0, bisect.bisect_right(self.roffs, a) - 1)
        j = max(i, bisect.bisect_right(self.roffs, b) - 1)
        ws = self.roffs[i]
        lo = self.chunks[i - 1].slot if i > 0 else 0
        while True:
            k = j + 1
            we = len(text) if k >= n else self.roffs[k] + delta
            hi = self.chunks[k].slot if k < n else None

            def slots(m, lo=lo, hi=hi):
                if hi is None:
                    return [lo + SPACING * (t + 1) for t in range(m)]
                if hi - lo <= m:
                    return None
                return [lo + (hi - lo) * (t + 1) // (m + 1) for t in range(m)]

            chunks, clean = _build_chunks(text[ws:we], self.path, slots)
            if k >= n or (clean and text[we - 1] == "\n"):
                break
            j = min(n - 1, j + max(1, j - i + 1))
        if chunks is None:                       # no room between the slots: lay out afresh
            self.rebuild(text)
            return None
        old = self.chunks[i:k]
        self.chunks[i:k] = chunks
        self.text = text
        self._layout()
        return old, chunks

    # -- virtual -> real
    def shift_of(self, slot: int) -> tuple[int, int]:
        """(offset shift, line shift) from a chunk's virtual positions to real ones."""
        k = self.index_of_slot(slot)
        return self.roffs[k] - (slot << SLOT_BITS), self.rlines[k] - 1 - (slot << SLOT_BITS)

    def real_span(self, s: Span) -> Span:
        slot = s.start >> SLOT_BITS
        if slot == 0 or s.file != self.path:
            return s
        k = self.index_of_slot(slot)
        if k is None:
            return s
        return _shift_span(s, self.roffs[k] - (slot << SLOT_BITS),
                           self.rlines[k] - 1 - (slot << SLOT_BITS))

    def statements(self) -> tuple:
        return tuple(itertools.chain.from_iterable(map(_STATEMENTS, self.chunks)))

    def comments(self) -> tuple:
        return tuple(itertools.chain.from_iterable(map(_COMMENTS, self.chunks)))

    def parse_diags(self) -> list[Diagnostic]:
        return list(itertools.chain.from_iterable(map(_DIAGS, self.chunks)))

    def program(self) -> A.Program:
        return A.Program(self.path, self.statements(), self.comments(), self.text)


# ------------------------------------------------------------------ check reuse

def _pair(old, new, spans: dict, objs: dict) -> bool:
    """Whether `old` and `new` are equal up to spans; records old span ->
    new span and id(old node) -> new node."""
    if isinstance(old, Span):
        if not isinstance(new, Span) or old.file != new.file:
            return False
        spans[old] = new
        return True
    if isinstance(old, tuple):
        return (isinstance(new, tuple) and len(old) == len(new)
                and all(_pair(a, b, spans, objs) for a, b in zip(old, new)))
    if dataclasses.is_dataclass(old) and not isinstance(old, type):
        if type(old) is not type(new):
            return False
        for f in _fields(type(old)):
            if not _pair(getattr(old, f), getattr(new, f), spans, objs):
                return False
        objs[id(old)] = new
        return True
    return type(old) is type(new) and old == new


_FIELDS: dict[type, tuple[str, ...]] = {}


def _fields(cls) -> tuple[str, ...]:
    f = _FIELDS.get(cls)
    if f is None:
        f = _FIELDS[cls] = tuple(x.name for x in dataclasses.fields(cls))
    return f


def pair_edit(old_chunks, new_chunks):
    """(old span -> new span, id(old node) -> new node, lo, hi, parse reports)
    when the edit
    from `old_chunks` to `new_chunks` changed nothing the checker sees
    (layout, comments, spacing), else None. [lo, hi) is the old chunks'
    virtual range."""
    def sig(chunks):        # comments matter only as doc comments, which the pairing compares
        return [(t.type, t.value) for c in chunks for t in c.tokens]
    if sig(old_chunks) != sig(new_chunks):
        return None
    spans: dict[Span, Span] = {}
    objs: dict[int, object] = {}
    old_st = tuple(s for c in old_chunks for s in c.statements)
    new_st = tuple(s for c in new_chunks for s in c.statements)
    if not _pair(old_st, new_st, spans, objs):
        return None
    old_d = [d for c in old_chunks for d in c.diags]
    new_d = [d for c in new_chunks for d in c.diags]
    if len(old_d) != len(new_d) or not all(
            a.code == b.code and a.message == b.message and _pair(a.span, b.span, spans, objs)
            and _pair(a.notes, b.notes, spans, objs) for a, b in zip(old_d, new_d)):
        return None
    lo = min(c.slot for c in old_chunks) << SLOT_BITS
    hi = (max(c.slot for c in old_chunks) + 1) << SLOT_BITS
    # the parse reports of the old chunks -> the new chunks' own objects (an
    # update identifies parse reports by identity); the entry keeps `a` alive
    parsed = {id(a): (a, b) for a, b in zip(old_d, new_d)}
    names = frozenset(t.value for c in old_chunks for t in c.tokens if t.type == "NAME")
    return LayoutEdit(spans, objs, lo, hi, parsed, names)


class LayoutEdit(NamedTuple):
    """An edit that changed nothing the checker sees, as `pair_edit` found it."""
    spans: dict                 # old span -> new span
    objs: dict                  # id(old node) -> new node
    lo: int                     # [lo, hi): the old chunks' virtual range
    hi: int
    parsed: dict                # id(old parse report) -> (it, the new chunk's report)
    names: frozenset            # the names in the old chunks


def _mapper(edit, path):
    spans, lo, hi = edit.spans, edit.lo, edit.hi

    def m(s: Span):
        if not (lo <= s.start < hi) or s.file != path:
            return s
        return spans[s]                 # KeyError: a span the pairing did not see
    return m


def _map_diagnostics(diags, edit, path, moved: dict | None = None):
    """`diags` carried over one edit; `moved` gets id(old) -> (old, new) of
    those that changed."""
    m = _mapper(edit, path)
    lo, hi, parsed = edit.lo, edit.hi, edit.parsed
    out = []
    for d in diags:           # the order stays: the mapped spans keep theirs
        if (lo <= d.span.start < hi) or (d.notes and any(lo <= n.span.start < hi for n in d.notes)):
            got = parsed.get(id(d))
            new = got[1] if got is not None and got[0] is d else Diagnostic(
                d.code, d.message, m(d.span), tuple(Note(m(n.span), n.message) for n in d.notes))
            if moved is not None:
                moved[id(d)] = (d, new)
            d = new
        out.append(d)
    return tuple(out)


def _block(seq, lo: int, hi: int, path: str, span_of=operator.attrgetter("span")) -> tuple[int, int]:
    """[a, b): the items of `seq` whose span starts in the virtual range
    [lo, hi) of `path`. Valid for sequences with the other files' items
    first and the main file's in statement order (references, facts,
    rules...): no statement crosses a chunk boundary, so `start >= lo` is
    monotone along them."""
    def at_or_after(bound):
        def key(x):
            sp = span_of(x)
            return sp.file == path and sp.start >= bound
        return key
    a = bisect.bisect_left(seq, True, key=at_or_after(lo))
    return a, bisect.bisect_left(seq, True, lo=a, key=at_or_after(hi))


def _remap(checked: CheckedProgram, edit, program: A.Program, path: str, diagnostics) -> CheckedProgram:
    """`checked` with the spans and nodes of one carried-over edit replaced
    (`diagnostics`: its diagnostics, already carried over). What is copied
    whole is copied at C speed; what is looked at is what the edit touched."""
    spans, objs, lo, hi = edit.spans, edit.objs, edit.lo, edit.hi
    m = _mapper(edit, path)

    def obj(x):
        return objs.get(id(x), x)

    preds = dict(checked.predicates)
    for name in edit.names:         # a declaration or first use in the edit names the predicate
        info = preds.get(name)
        if info is None:
            continue
        decl = obj(info.decl)
        first = info.first_use
        if decl is not info.decl or _in(first, path, lo, hi):
            preds[name] = dataclasses.replace(
                info, decl=decl, ensures=decl.ensures if decl is not None else info.ensures,
                first_use=m(first) if first is not None else None)
    var_types = dict(checked.var_types)
    for k, v in spans.items():          # the keys are statements' spans
        got = var_types.pop(k, None) if k.file == path else None
        if got is not None:
            var_types[v] = got

    def nodes(seq):
        a, b = _block(seq, lo, hi, path)
        return seq[:a] + tuple(obj(x) for x in seq[a:b]) + seq[b:] if a < b else seq
    refs = checked.references
    a, b = _block(refs, lo, hi, path)
    if a < b:
        refs = refs[:a] + tuple(Reference(r.name, m(r.span), r.role) for r in refs[a:b]) + refs[b:]
    modules = tuple(Module(path, program) if mod.program is checked.main else mod
                    for mod in checked.modules)
    return CheckedProgram(
        main=program, modules=modules, predicates=preds,
        facts=nodes(checked.facts), goals=nodes(checked.goals), rules=nodes(checked.rules),
        assertions=nodes(checked.assertions),
        var_types=var_types, const_types=checked.const_types, references=refs,
        diagnostics=diagnostics)


class Carried:
    """A check result carried over layout edits. Its diagnostics are mapped
    at once (they are published); everything else when a feature asks
    (`materialize`), so an edit costs what its diagnostics cost."""
    MAX_EDITS = 16

    def __init__(self, base: CheckedProgram, edits: list, programs: list, diagnostics, path):
        self.base, self.edits, self.programs, self.path = base, edits, programs, path
        self.diagnostics = diagnostics
        self.main = programs[-1]
        self.predicates = base.predicates     # flags (action, prelude, persistent) unchanged
        self.modules = base.modules[:-1] + (Module(path, self.main),)
        self._done = None

    def materialize(self) -> CheckedProgram:
        if self._done is None:
            checked = self.base
            last = len(self.edits) - 1
            for k, (edit, program) in enumerate(zip(self.edits, self.programs)):
                diags = self.diagnostics if k == last else _map_diagnostics(
                    checked.diagnostics, edit, self.path)
                checked = _remap(checked, edit, program, self.path, diags)
            self._done = checked
        return self._done


def reuse_check(checked, old_chunks, new_chunks, program: A.Program, path: str):
    """The previous check result carried over an edit that changed nothing
    the checker sees, or None: then check again."""
    edit = pair_edit(old_chunks, new_chunks)
    if edit is None:
        return None
    try:
        diags = _map_diagnostics(checked.diagnostics, edit, path)
    except KeyError:
        return None
    if isinstance(checked, Carried) and checked._done is not None:
        return Carried(checked._done, [edit], [program], diags, path)
    if isinstance(checked, Carried) and len(checked.edits) < Carried.MAX_EDITS:
        return Carried(checked.base, checked.edits + [edit], checked.programs + [program], diags, path)
    base = checked.materialize() if isinstance(checked, Carried) else checked
    return Carried(base, [edit], [program], diags, path)


def _start(s):
    return s.span.start


def rebase_state(state: CheckState, pending: list, checked: CheckedProgram, path: str):
    """`state` carried over the layout edits `pending` ((edit, program) in
    order), whose check result is `checked`: a `CheckState` of the last
    program that `update` can re-check from, or None (check in full). The
    checker inside keeps its own spans, so an edit of a declaration, an
    include or a goal (whose spans it reports) gives up."""
    statements = list(state.statements)
    stmt_refs = list(state.stmt_refs)
    diags = state.diagnostics
    parse_diags = state.parse_diags
    usage = state.usage_diags
    first_use, first_derived = state.first_use, state.first_derived
    try:
        for edit, _program in pending:
            objs, lo, hi, parsed = edit.objs, edit.lo, edit.hi, edit.parsed
            m = _mapper(edit, path)
            i = bisect.bisect_left(statements, lo, key=_start)
            j = bisect.bisect_left(statements, hi, key=_start)
            for k in range(i, j):
                s = statements[k]
                if _goal_or_structure(s):
                    return None
                statements[k] = objs[id(s)]
                stmt_refs[k] = tuple(Reference(r.name, m(r.span), r.role) for r in stmt_refs[k])
            moved: dict[int, tuple] = {}
            diags = list(_map_diagnostics(diags, edit, path, moved))
            parse_diags = [got[1] if (got := parsed.get(id(d))) is not None and got[0] is d else d
                           for d in parse_diags]
            new_usage = {}
            for name, ds in usage.items():
                out = []
                for d in ds:
                    got = moved.get(id(d))
                    if got is None and _in(d.span, path, lo, hi):
                        return None     # not among the diagnostics: cannot be matched
                    out.append(got[1] if got is not None else d)
                new_usage[name] = out
            usage = new_usage
            first_use, first_derived = dict(first_use), dict(first_derived)
            for table in (first_use, first_derived):
                for name in edit.names:     # a span in the edit is of a name in it
                    x = table.get(name)
                    if _in(x, path, lo, hi):
                        table[name] = m(x)
    except KeyError:                    # a span or node the pairing did not see
        return None
    return dataclasses.replace(
        state, checked=checked, statements=tuple(statements), stmt_refs=stmt_refs,
        parse_diags=parse_diags, parse_ids={id(d) for d in parse_diags}, diagnostics=diags,
        usage_diags=usage, first_use=first_use, first_derived=first_derived)


def _in(span, path, lo, hi) -> bool:
    return span is not None and span.file == path and lo <= span.start < hi


# ------------------------------------------------------------------ the buffer's analysis

@dataclass
class Snapshot:
    """One version's analysis, in virtual positions."""
    program: A.Program
    checked: CheckedProgram | None
    reused: bool                    # the check result was carried over
    state: CheckState | None = None  # what an update re-checks from: of `program`, or of
    rechecked: bool = False         # an earlier one when `pending` is not empty
    pending: tuple = ()             # (edit, program) of the layout edits carried since `state`


class IncrementalAnalysis:
    """A buffer's document plus its latest check; `update` after edits."""

    def __init__(self, path: str, text: str):
        self.doc = Document(path, text)
        self.snapshot: Snapshot | None = None
        self.touched: list | None = []     # (old, new) chunk pairs since the last check; None: all
        self.flags: dict[str, int] = {}

    @property
    def path(self) -> str:
        return self.doc.path

    def set_text(self, text: str) -> None:
        self.doc.rebuild(text)
        self.touched = None
        for c in self.doc.chunks:
            c.sem = None

    def edit(self, a: int, b: int, new: str) -> None:
        got = self.doc.edit(a, b, new)
        if got is None or self.touched is None:
            self.touched = None
        else:
            self.touched.append(got)

    def invalidate(self) -> None:
        """Something outside the buffer changed (an included file)."""
        self.touched = None

    def analyse(self, check) -> Snapshot:
        """`check(program, parse_diags)` -> CheckedProgram or CheckState runs
        when the edits since the last analysis changed what the checker
        sees and a `CheckState` from the last check cannot re-check only the
        statements they replaced."""
        if self.snapshot is not None and self.touched == []:
            return self.snapshot
        program = self.doc.program()
        checked = state = None
        pending = ()
        prev = self.snapshot
        # a layout edit of one place: the check result is carried over, and
        # the state stays with the edits to map it through when next needed
        if (prev is not None and prev.checked is not None and self.touched is not None
                and len(self.touched) == 1):
            old, new = self.touched[0]
            checked = reuse_check(prev.checked, old, new, program, self.path)
            if checked is not None and prev.state is not None:
                state, pending = prev.state, prev.pending + ((checked.edits[-1], program),)
                if len(pending) >= MAX_PENDING:         # map the state now: the chain stays short
                    try:
                        state = rebase_state(state, pending, checked.materialize(), self.path)
                    except Exception:   # noqa: BLE001 - a bug here must not cost the editor
                        log.exception("carrying the check state of %s failed", self.path)
                        state = None
                    pending = ()
        reused = checked is not None
        if checked is None and prev is not None and prev.state is not None and self.touched is not None:
            try:
                base = prev.state
                if prev.pending:
                    carried = prev.checked
                    base = rebase_state(base, prev.pending, carried.materialize()
                                        if isinstance(carried, Carried) else carried, self.path)
                state = base.update(program, self.doc.parse_diags()) if base is not None else None
            except RecursionError:
                state = None
            except Exception:           # noqa: BLE001 - a bug here must not cost the editor
                log.exception("re-checking part of %s failed; checking all of it", self.path)
                state = None
            if state is not None:
                checked = state.checked
        rechecked = state is not None and not reused
        if checked is None:
            got = check(program, self.doc.parse_diags())
            state = got if isinstance(got, CheckState) else None
            checked = got.checked if isinstance(got, CheckState) else got
        self.snapshot = Snapshot(program, checked, reused, state, rechecked, pending)
        self.touched = []
        if not reused and not rechecked:   # a carried or partial check has the same flags
            self._update_flags(checked)
        return self.snapshot

    def index(self, encoding: str) -> "ChunkedIndex":
        return ChunkedIndex(self.doc, encoding)

    # -- diagnostics in real positions
    def real_diagnostic(self, d: Diagnostic) -> Diagnostic:
        rs = self.doc.real_span
        return Diagnostic(d.code, d.message, rs(d.span), tuple(Note(rs(n.span), n.message) for n in d.notes))

    def diagnostics_json(self, encoding: str, uri: str, related) -> str:
        """The buffer's LSP diagnostics as a JSON array. Each diagnostic's
        JSON is made once per chunk it lies in (chunks never change), as a
        template that only needs the chunks' first lines. The runs of
        diagnostics before and after what an edit changed are the last
        call's JSON, reused without looking at them one by one: a run is
        kept while every chunk its diagnostics point into is before the
        chunks the edit replaced (or after them, when no line moved)."""
        from rmr.lsp.tokens import diagnostic_dict
        snap = self.snapshot
        diags = list(snap.checked.diagnostics if snap.checked is not None else self.doc.parse_diags())
        doc, path = self.doc, self.path
        chunks = doc.chunks
        if getattr(self, "_dcache_key", None) != (encoding, uri):
            self._dcache, self._dvalues, self._dcache_key = {}, {}, (encoding, uri)
            self._dlast = None
        cache, values = self._dcache, self._dvalues
        n = len(diags)
        pp = qq = 0
        last = self._dlast
        if last is not None:
            odiags, oparts, oents, omax, omin, ochunks, ollines, cummax, cummin = last
            m = len(odiags)
            cp = common_prefix(ochunks, chunks)
            cq = common_prefix(ochunks[cp:][::-1], chunks[cp:][::-1])
            p = common_prefix(odiags, diags)
            s0 = chunks[cp - 1].slot + 1 if cp else 0      # the slots of the kept chunks before
            pp = bisect.bisect_left(cummax, s0, hi=p)       # cummax: max slot up to each one
            if cq and ollines[len(ochunks) - cq] == doc.llines[len(chunks) - cq]:
                q = min(common_prefix(odiags[::-1], diags[::-1]), n - pp)   # may overlap the prefix
                s1 = ochunks[len(ochunks) - cq].slot       # the kept chunks after start here
                qq = m - bisect.bisect_left(cummin, s1, lo=m - q)   # cummin: min slot from each one on
        else:
            oparts = oents = omax = omin = []
            m = 0
        mid_parts, mid_ents, mid_max, mid_min = [], [], [], []

        def line_of(c):
            k = doc.index_of_slot(c.slot)
            return doc.llines[k] if k is not None and chunks[k] is c else None
        for d in diags[pp:n - qq]:
            if d.span.file != path:
                mid_parts.append(None)
                mid_ents.append(None)
                mid_max.append(-1)
                mid_min.append(_INF)
                continue
            # By identity (the entry keeps `d` alive, so its id is not reused):
            # a partial re-check keeps the diagnostics of untouched statements.
            # Else by value: after a full re-check the diagnostics of the chunks
            # the edit did not touch are equal (their virtual spans did not move).
            ent = cache.get(id(d))
            if ent is None or ent[0] is not d:
                ent = values.get(d)
            if ent is not None:
                lines = [line_of(c) if c is not None else 0 for c, _ in ent[2]]
                if None in lines:
                    ent = None
            if ent is None:
                ent = self._template(d, encoding, uri, related, diagnostic_dict)
                lines = [line_of(c) if c is not None else 0 for c, _ in ent[2]]
                values[d] = ent
            cache[id(d)] = ent
            _, tmpl, places, used, memo = ent
            if not places:
                part = tmpl
            elif memo[0] == lines:
                part = memo[1]
            else:
                memo[:] = [lines, tmpl % tuple(local + line for (_, local), line in zip(places, lines))]
                part = memo[1]
            mid_parts.append(part)
            mid_ents.append(ent)
            mid_max.append(max((c.slot for c in used), default=-1))
            mid_min.append(min((c.slot for c in used), default=_INF))
        parts = oparts[:pp] + mid_parts + oparts[m - qq:]
        ents = oents[:pp] + mid_ents + oents[m - qq:]
        maxs = omax[:pp] + mid_max + omax[m - qq:]
        mins = omin[:pp] + mid_min + omin[m - qq:]
        self._dlast = (diags, parts, ents, maxs, mins, list(chunks), list(doc.llines),
                       list(itertools.accumulate(maxs, max)),
                       list(itertools.accumulate(reversed(mins), min))[::-1])
        if len(cache) > 2 * n + 64 or len(values) > 2 * n + 64:     # forget what no longer shows
            self._dcache = {id(e[0]): e for e in ents if e is not None}
            self._dvalues = {e[0]: e for e in ents if e is not None}
        return "[" + ",".join(filter(None, parts)) + "]"

    def _template(self, d, encoding, uri, related, diagnostic_dict):
        """(d, JSON with %d for each line, [(chunk, chunk-local line)], chunks,
        [the lines last filled in, the JSON with them])."""
        doc = self.doc
        marks: dict[int, tuple] = {}

        def local_range(s: Span) -> T.Range:
            slot = s.start >> SLOT_BITS
            k = doc.index_of_slot(slot) if slot else None
            if k is None:
                return T.Range(T.Position(0, 0), T.Position(0, 0))
            base = slot << SLOT_BITS
            r = doc.chunks[k].line_index(encoding).range_of_offsets(s.start - base, s.end - base)
            out = []
            for p in (r.start, r.end):
                marks[len(marks)] = (slot, p.line)
                out.append((f"\0{len(marks) - 1}\0", p.character))   # no message holds a NUL
            return _MarkedRange(*out)

        class Local:                 # an index answering with marked, chunk-local ranges
            range = staticmethod(local_range)
        out = diagnostic_dict(Local(), d, self.path, uri, related)
        text = json.dumps(out).replace("%", "%%")
        places = []

        def sub(m):
            places.append(marks[int(m.group(1))])
            return "%d"
        text = re.sub(r'"\\u0000(\d+)\\u0000"', sub, text)
        placed = [((doc.chunks[doc.index_of_slot(slot)] if slot and doc.index_of_slot(slot) is not None
                    else None), local) for slot, local in places]
        return d, text, placed, tuple(c for c, _ in placed if c is not None), [None, None]

    def own_diagnostics(self) -> list[Diagnostic]:
        snap = self.snapshot
        diags = snap.checked.diagnostics if snap.checked is not None else self.doc.parse_diags()
        return [self.real_diagnostic(d) for d in diags if d.span.file == self.path]

    # -- semantic tokens
    def _update_flags(self, checked: CheckedProgram | None) -> None:
        flags = {}
        for name, info in (checked.predicates.items() if checked else ()):
            flags[name] = 1 | (2 if info.is_action else 0) | (4 if info.from_prelude else 0) | (
                8 if info.persistent else 0)
        if flags != self.flags:
            changed = {k for k in flags.keys() | self.flags.keys() if flags.get(k) != self.flags.get(k)}
            for c in self.doc.chunks:
                if c.sem is not None and c.pred_names & changed:
                    c.sem = None
            self.flags = flags
            self._sem_last = None        # chunks the edit did not touch may read differently

    def semantic_data(self, encoding: str = UTF16, lines: tuple[int, int] | None = None) -> list[int]:
        """LSP-encoded semantic tokens of the buffer (or of the chunks that
        overlap LSP lines [lo, hi)), from per-chunk caches."""
        from rmr.lsp.tokens import classify
        preds = self.snapshot.checked.predicates if self.snapshot and self.snapshot.checked else {}
        data: list[int] = []
        prev_line = 0
        doc = self.doc
        for k, c in enumerate(doc.chunks):
            base = doc.llines[k]
            if lines is not None and (base + c.lsp_nlines < lines[0] or base >= lines[1]):
                continue
            sem = c.sem
            if sem is None or sem[0] != encoding:
                sem = c.sem = (encoding, *_encode_chunk(c, preds, encoding, classify))
            _, cdata, first, last = sem
            if not cdata:
                continue
            at = len(data)
            data += cdata
            data[at] = base + first - prev_line
            prev_line = base + last
        return data

    def semantic_full(self, encoding: str) -> list[int]:
        """All the buffer's semantic tokens, remembered for `semantic_delta`."""
        data = self.semantic_data(encoding)
        doc = self.doc
        at, n = [], 0                    # where each chunk's tokens start in `data`
        for c in doc.chunks:
            at.append(n)
            n += len(c.sem[1]) if c.sem is not None and c.sem[0] == encoding else 0
        at.append(n)
        self._sem_last = (encoding, list(doc.chunks), at, data)
        return data

    def semantic_delta(self, encoding: str) -> tuple[list[int], T.SemanticTokensEdit | None]:
        """The semantic tokens now and one edit from those of the last
        `semantic_full` or `semantic_delta` (None: no previous data), from
        the chunks that changed since: the others' tokens are relative to
        their own first line, except each chunk's first token, whose line
        is relative to the previous token's."""
        from rmr.lsp.tokens import classify
        last = getattr(self, "_sem_last", None)
        if last is None or last[0] != encoding:
            return self.semantic_full(encoding), None
        _, old_chunks, old_at, old_data = last
        doc = self.doc
        chunks = doc.chunks
        p = common_prefix(old_chunks, chunks)
        q = common_prefix(old_chunks[p:][::-1], chunks[p:][::-1])
        preds = self.snapshot.checked.predicates if self.snapshot and self.snapshot.checked else {}
        # the line of the last token before the changed chunks
        prev_line = 0
        for k in range(p - 1, -1, -1):
            sem = chunks[k].sem
            if sem[1]:
                prev_line = doc.llines[k] + sem[3]
                break
        mid: list[int] = []
        mid_at = []
        for k in range(p, len(chunks) - q):
            c = chunks[k]
            sem = c.sem
            if sem is None or sem[0] != encoding:
                sem = c.sem = (encoding, *_encode_chunk(c, preds, encoding, classify))
            mid_at.append(old_at[p] + len(mid))
            _, cdata, first, lastl = sem
            if cdata:
                at = len(mid)
                mid += cdata
                mid[at] = doc.llines[k] + first - prev_line
                prev_line = doc.llines[k] + lastl
        a, b = old_at[p], old_at[len(old_chunks) - q]
        if b < len(old_data):            # the next token's line is relative to the changed ones'
            k = len(chunks) - q
            while not chunks[k].sem[1]:
                k += 1
            mid += [doc.llines[k] + chunks[k].sem[2] - prev_line] + old_data[b + 1:b + 5]
            b += 5
        data = old_data[:a] + mid + old_data[b:]
        shift = len(data) - len(old_data)
        at = old_at[:p] + mid_at + [x + shift for x in old_at[len(old_chunks) - q:]]
        self._sem_last = (encoding, list(chunks), at, data)
        return data, T.SemanticTokensEdit(start=a, delete_count=b - a, data=mid)

    # -- a view in real positions, for the features that walk the AST
    def real_view(self) -> tuple[A.Program, CheckedProgram | None]:
        doc = self.doc
        objs: dict[int, object] = {}
        stmts = []
        for k, c in enumerate(doc.chunks):
            key = (doc.roffs[k], doc.rlines[k])
            if c.real_cache is None or c.real_cache[0] != key:
                ob, lb = doc.shift_of(c.slot)
                local: dict[int, object] = {}
                shifted = [_shift_node(s, ob, lb, doc.path, local) for s in c.statements]
                c.real_cache = (key, shifted, local)
            stmts += c.real_cache[1]
            objs.update(c.real_cache[2])
        comments = tuple(A.Comment(x.text, doc.real_span(x.span)) for x in doc.comments())
        program = A.Program(doc.path, tuple(stmts), comments, doc.text)
        checked = self.snapshot.checked if self.snapshot else None
        if checked is None:
            return program, None
        if isinstance(checked, Carried):
            checked = checked.materialize()
        rs = doc.real_span

        def obj(x):
            return objs.get(id(x), x)

        preds = {}
        for name, info in checked.predicates.items():
            decl = obj(info.decl)
            preds[name] = dataclasses.replace(
                info, decl=decl, ensures=decl.ensures if decl is not None else info.ensures,
                first_use=rs(info.first_use) if info.first_use is not None else None)
        modules = tuple(Module(doc.path, program) if mod.program is checked.main else mod
                        for mod in checked.modules)
        return program, CheckedProgram(
            main=program, modules=modules, predicates=preds,
            facts=tuple(obj(s) for s in checked.facts), goals=tuple(obj(s) for s in checked.goals),
            rules=tuple(obj(s) for s in checked.rules),
            assertions=tuple(obj(s) for s in checked.assertions),
            var_types={rs(k): v for k, v in checked.var_types.items()},
            const_types=checked.const_types,
            references=tuple(Reference(r.name, rs(r.span), r.role) for r in checked.references),
            diagnostics=tuple(self.real_diagnostic(d) for d in checked.diagnostics))


class _MarkedRange:
    """A range whose lines are marks (see `_template`)."""
    def __init__(self, start, end):
        self.start = _MarkedPos(*start)
        self.end = _MarkedPos(*end)


class _MarkedPos:
    def __init__(self, line, character):
        self.line, self.character = line, character


class ChunkedIndex:
    """`LineIndex`'s conversions for a buffer, computed inside one chunk (the
    whole text is never re-scanned for an edit or a diagnostic)."""

    def __init__(self, doc: Document, encoding: str):
        self.doc = doc
        self.encoding = encoding

    def position(self, offset: int) -> T.Position:
        doc = self.doc
        offset = max(0, min(offset, len(doc.text)))
        k = max(0, bisect.bisect_right(doc.roffs, offset) - 1)
        p = doc.chunks[k].line_index(self.encoding).position(offset - doc.roffs[k])
        return T.Position(doc.llines[k] + p.line, p.character)

    def offset(self, pos: T.Position) -> int:
        doc = self.doc
        k = max(0, bisect.bisect_right(doc.llines, pos.line) - 1)
        c = doc.chunks[k]
        local = pos.line - doc.llines[k]
        if local > c.lsp_nlines:
            return len(doc.text)
        return doc.roffs[k] + c.line_index(self.encoding).offset(T.Position(local, pos.character))

    def range_of_offsets(self, start: int, end: int) -> T.Range:
        return T.Range(self.position(start), self.position(end))

    def range(self, span: Span) -> T.Range:
        return self.range_of_offsets(span.start, span.end)


def _shift_node(x, ob: int, lb: int, path: str, objs: dict):
    if isinstance(x, Span):
        return _shift_span(x, ob, lb) if x.file == path else x
    if isinstance(x, tuple):
        return tuple(_shift_node(y, ob, lb, path, objs) for y in x)
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        new = type(x)(*[_shift_node(getattr(x, f), ob, lb, path, objs) for f in _fields(type(x))])
        objs[id(x)] = new
        return new
    return x


def _encode_chunk(c: Chunk, preds, encoding: str, classify):
    """A chunk's semantic tokens, LSP-encoded from its own first line (the
    first token's line delta is fixed up when the chunks are joined)."""
    base = c.slot << SLOT_BITS
    spans = [(s - base, e - base, kind, mods) for s, e, kind, mods in classify(c.tokens, preds)]
    spans += [(x.span.start - base, x.span.end - base, "comment", 0) for x in c.comments]
    spans.sort()
    return encode_tokens(c.text, spans, encoding)


def encode_tokens(text: str, spans, encoding: str) -> tuple[list[int], int, int]:
    """(data, first line, last line) of (start, end, kind, mods) spans over
    `text`, one LSP token per line piece, in one pass over the text."""
    from rmr.lsp.tokens import TOKEN_INDEX
    index = LineIndex(text, encoding)
    pieces = []
    for start, end, kind, mods in spans:
        while start < end:
            line0 = index.line_of(start)
            piece_end = min(end, index.line_end(line0))
            if piece_end > start:
                pieces.append((start, piece_end, kind, mods))
            nxt = index.starts[line0 + 1] if line0 + 1 < len(index.starts) else end
            start = max(nxt, piece_end + 1) if piece_end < end else end
    data: list[int] = []
    last_line = last_char = 0
    first = None
    for (start, end, kind, mods), (line0, col) in zip(pieces, index.positions(p[0] for p in pieces)):
        if first is None:
            first = line0
        length = units(text[start:end], encoding)
        dl = line0 - last_line
        data += [dl, col - last_char if dl == 0 else col, length, TOKEN_INDEX[kind], mods]
        last_line, last_char = line0, col
    return data, first or 0, last_line


# ------------------------------------------------------------------ a live view for the features

_TOKENS = operator.attrgetter("tokens")


class LiveAnalysis(Analysis):
    """An `Analysis` of an open buffer answered from its chunks: what a
    request looks at (the token under the cursor, its statement, one
    predicate's declaration, a statement's variable types) is put in real
    positions when asked, so a hover or a definition after an edit costs
    nothing in proportion to the document. Whole-document views (the
    program, the references, a full line index) are built on first use."""

    def __init__(self, inc: IncrementalAnalysis, uri: str, encoding: str, editable):
        doc = inc.doc
        self.inc, self.doc = inc, doc
        self.uri, self.path, self.text = uri, doc.path, doc.text
        self.index = _LiveIndex(doc, encoding)
        self.editable = editable
        self._indexes = {}
        self._cum = list(itertools.accumulate(map(len, map(_TOKENS, doc.chunks)), initial=0))
        self._tokens = _TokenView(self)
        self._token_starts = _StartView(self)
        snap = inc.snapshot
        self._checked = snap.checked if snap is not None else None
        if isinstance(self._checked, Carried):
            self._checked = self._checked.materialize()
        self._live_checked = None
        self._program = None
        self._diagnostics = None

    # -- positions
    def shift(self, k: int) -> tuple[int, int]:
        doc = self.doc
        base = doc.chunks[k].slot << SLOT_BITS
        return doc.roffs[k] - base, doc.rlines[k] - 1 - base

    def chunk_at(self, offset: int) -> int:
        return max(0, bisect.bisect_right(self.doc.roffs, offset) - 1)

    def real_token(self, i: int) -> Token:
        k = bisect.bisect_right(self._cum, i) - 1
        t = self.doc.chunks[k].tokens[i - self._cum[k]]
        ob, lb = self.shift(k)
        return Token(t.type, t.value, t.start_pos + ob, t.line + lb, t.column, t.end_line + lb,
                     t.end_column, t.end_pos + ob)

    def real_statements(self, k: int) -> tuple[list, dict]:
        """Chunk k's statements in real positions, and id(virtual node) -> real node."""
        doc = self.doc
        c = doc.chunks[k]
        key = (doc.roffs[k], doc.rlines[k])
        if c.real_cache is None or c.real_cache[0] != key:
            ob, lb = self.shift(k)
            local: dict[int, object] = {}
            c.real_cache = (key, [_shift_node(s, ob, lb, doc.path, local) for s in c.statements], local)
        return c.real_cache[1], c.real_cache[2]

    def real_node(self, node):
        """A node of the buffer's (virtual) AST in real positions."""
        span = getattr(node, "span", None)
        if span is None or span.file != self.path or not (span.start >> SLOT_BITS):
            return node
        k = self.doc.index_of_slot(span.start >> SLOT_BITS)
        if k is None:
            return node
        got = self.real_statements(k)[1].get(id(node))
        return got if got is not None else _shift_node(node, *self.shift(k), self.path, {})

    def virtual_span(self, s: Span) -> Span:
        if s.file != self.path:
            return s
        k = self.chunk_at(s.start)
        ob, lb = self.shift(k)
        return _shift_span(s, -ob, -lb)

    # -- what Analysis offers
    @property
    def tokens(self):
        return self._tokens

    @property
    def program(self) -> A.Program:
        if self._program is None:
            doc = self.doc
            stmts = [s for k in range(len(doc.chunks)) for s in self.real_statements(k)[0]]
            comments = tuple(A.Comment(x.text, doc.real_span(x.span)) for x in doc.comments())
            self._program = A.Program(doc.path, tuple(stmts), comments, doc.text)
        return self._program

    @property
    def checked(self):
        if self._checked is None:
            return None
        if self._live_checked is None:
            self._live_checked = _LiveChecked(self, self._checked)
        return self._live_checked

    @property
    def diagnostics(self) -> list[Diagnostic]:
        if self._diagnostics is None:
            self._diagnostics = self.inc.own_diagnostics()
        return self._diagnostics

    def statement_at(self, offset: int):
        k = self.chunk_at(offset)
        for j in (k - 1, k):
            if j >= 0:
                for s in self.real_statements(j)[0]:
                    if s.span.start <= offset <= s.span.end:
                        return s
        return None


class _TokenView:
    """The buffer's tokens in real positions, as a read-only sequence."""

    def __init__(self, live: LiveAnalysis):
        self.live = live

    def __len__(self):
        return self.live._cum[-1]

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        if i < 0:
            i += len(self)
        if not 0 <= i < len(self):
            raise IndexError(i)
        return self.live.real_token(i)

    def __iter__(self):
        return (self[i] for i in range(len(self)))


class _StartView(_TokenView):
    def __getitem__(self, i):
        return super().__getitem__(i).start_pos


class _LiveIndex(ChunkedIndex):
    """`ChunkedIndex`, and a whole-text `LineIndex` for what else is asked."""

    def __getattr__(self, name):
        full = self.__dict__.get("_full")
        if full is None:
            full = self.__dict__["_full"] = LineIndex(self.doc.text, self.encoding)
        return getattr(full, name)


class _LiveChecked:
    """The buffer's `CheckedProgram` with real positions, converted when read."""

    def __init__(self, live: LiveAnalysis, checked: CheckedProgram):
        self.live, self.virtual = live, checked
        self.predicates = _LivePredicates(live, checked.predicates)
        self.var_types = _LiveVarTypes(live, checked.var_types)
        self.const_types = checked.const_types
        self._refs = None

    @property
    def references(self):
        if self._refs is None:
            rs = self.live.doc.real_span
            self._refs = tuple(Reference(r.name, rs(r.span), r.role) for r in self.virtual.references)
        return self._refs

    def __getattr__(self, name):          # facts, goals, rules, assertions, main, diagnostics
        value = getattr(self.virtual, name)
        if name in ("facts", "goals", "rules", "assertions"):
            value = tuple(self.live.real_node(s) for s in value)
        elif name == "main":
            value = self.live.program
        elif name == "modules":
            value = tuple(Module(m.path, self.live.program) if m.program is self.virtual.main else m
                          for m in value)
        elif name == "diagnostics":
            value = tuple(self.live.inc.real_diagnostic(d) for d in value)
        self.__dict__[name] = value
        return value

    @property
    def ok(self) -> bool:
        return self.virtual.ok


class _LivePredicates(Mapping):
    def __init__(self, live: LiveAnalysis, preds):
        self.live, self.preds, self.cache = live, preds, {}

    def __getitem__(self, name):
        got = self.cache.get(name)
        if got is None:
            got = self.cache[name] = _LiveInfo(self.live, self.preds[name])
        return got

    def __iter__(self):
        return iter(self.preds)

    def __len__(self):
        return len(self.preds)

    def __contains__(self, name):
        return name in self.preds


class _LiveInfo:
    """A `PredicateInfo` whose spans (declaration, `ensures`, first use) are
    put in real positions when first read; the rest is the checker's."""
    __slots__ = ("live", "info", "real")
    REAL = frozenset({"decl", "ensures", "first_use"})

    def __init__(self, live: LiveAnalysis, info):
        self.live, self.info, self.real = live, info, None

    def __getattr__(self, name):
        if name not in _LiveInfo.REAL:
            return getattr(self.info, name)
        if self.real is None:
            info, live = self.info, self.live
            decl = live.real_node(info.decl) if info.decl is not None else None
            self.real = dataclasses.replace(
                info, decl=decl, ensures=decl.ensures if decl is not None else info.ensures,
                first_use=live.doc.real_span(info.first_use) if info.first_use else None)
        return getattr(self.real, name)

    def signature(self) -> str:
        return self.info.signature()

    def __eq__(self, other):
        return self.real_info() == _plain(other)

    __hash__ = None

    def real_info(self):
        self.__getattr__("decl")
        return self.real


def _plain(info):
    return info.real_info() if isinstance(info, _LiveInfo) else info


class _LiveVarTypes(Mapping):
    def __init__(self, live: LiveAnalysis, var_types):
        self.live, self.var_types = live, var_types

    def __getitem__(self, span):
        return self.var_types[self.live.virtual_span(span)]

    def __iter__(self):
        rs = self.live.doc.real_span
        return (rs(s) for s in self.var_types)

    def __len__(self):
        return len(self.var_types)
