"""Re-checking a program after an edit of its main file's statements, for
the language server: only the statements the edit replaced are checked
again, against what a full check recorded about the rest.

Invariant: `CheckState.update` returns exactly the `CheckedProgram` a full
`check_program` of the new program would (tested by a hypothesis property
in tests/lsp/test_incremental.py), or None when it cannot be sure; the
caller then checks in full.

Why a replaced statement can be checked alone. Types are inferred by
unification over the whole program; a statement's effect on the rest is
what it unifies between argument positions of predicates and constants
(its *summary*, computed by checking it alone with fresh nodes for them).
If the old and new statements have the same summary (or the old had none
and the new one's is implied by the rest), the program's types are those
of the previous check. Order-dependent reports (type mismatches, arity,
temporary/persistent conflicts) make the update give up while any is
present. A rule's locality (E053) reads the types known when it is
checked, somewhere between what the statement alone implies and the whole
program's types: the update checks it with both and gives up if they
disagree. Program-wide warnings (W001 derived but never read, W002 read
but never derived) are kept as counted sets over all statements, and only
the predicates the edit mentions are looked at again.
"""

from __future__ import annotations

import bisect
import dataclasses
import itertools
import operator
from dataclasses import dataclass

from rmr.diagnostics import sort_key
from rmr.parser import ast as A
from rmr.typecheck import limits
from rmr.typecheck.checker import (
    _CallbackPolicy, _Checker, _consumption_error, _dedupe, _literal_key, _Pred, _prelude,
    statement_usage)
from rmr.typecheck.includes import IncludePolicy
from rmr.typecheck.program import CheckedProgram, Module
from rmr.typecheck.types import meet

# Reports whose presence or wording depends on the order statements are checked in.
ORDER_DEPENDENT = frozenset({"E040", "E041", "E042", "E049", "E034"})


class _Counts(dict):
    """A multiset: name -> count, absent at 0 (so `in` means count > 0)."""

    def bump(self, key, by: int) -> None:
        n = self.get(key, 0) + by
        if n > 0:
            self[key] = n
        else:
            self.pop(key, None)


class _Tracking(_Checker):
    """The full checker, recording what each statement of the main file adds."""

    def __init__(self, read_file, policy):
        super().__init__(read_file, policy)
        self.stmt_refs: list[tuple] = []
        self.main_refs_at = 0
        self.early_first: set[str] = set()      # first used before the statements pass
        self.derives = _Counts()                # (name, persistent) -> derivations

    def _statements(self):
        self.early_first = {n for n, p in self.preds.items() if p.first_use is not None}
        self.early_created = set(self.preds)
        for i, m in enumerate(self.modules):
            main = m.program is self.main
            if main:
                self.main_refs_at = len(self.refs)
            for s in m.program.statements:
                r0 = len(self.refs)
                self._statement(s, i)
                if main:
                    self.stmt_refs.append(tuple(self.refs[r0:]))

    def _derive(self, atom, persistent, span):
        if not self.preds[atom.name].is_action:
            self.derives.bump((atom.name, persistent), 1)
        super()._derive(atom, persistent, span)


class _Isolated(_Tracking):
    """Some statements of the main file checked alone: every predicate the
    program knows has fresh, untyped argument nodes (its declaration and
    arity as before), every constant a fresh node."""

    def __init__(self, state: "CheckState", statements):
        super().__init__(None, None)
        self.state = state
        self.modules = list(state.checker.modules)
        self.new_pred = False
        self.ambiguous = False                  # locality depends on when it is checked
        main_index = len(self.modules) - 1
        for s in statements:
            r0 = len(self.refs)
            self._statement(s, main_index)
            self.stmt_refs.append(tuple(self.refs[r0:]))

    def _pred(self, name):
        p = self.preds.get(name)
        if p is None:
            b = self.state.checker.preds.get(name)
            if b is None or b.arity is None:
                self.new_pred = True
                p = self.preds[name] = _Pred(name)
            else:
                p = self.preds[name] = _Pred(
                    name, is_action=b.is_action, arity=b.arity, arity_origin=b.arity_origin,
                    positions=[self.u.node() for _ in range(b.arity)], decl=b.decl,
                    decl_module_index=b.decl_module_index, from_prelude=b.from_prelude)
        return p

    def externals(self) -> dict[int, tuple]:
        """Root node -> an external node (('p', name, k) or ('c', name)) in its class."""
        out = {}
        for name, p in self.preds.items():
            for k, n in enumerate(p.positions):
                out.setdefault(self.u.find(n), ("p", name, k))
        for c, n in self.consts.items():
            out.setdefault(self.u.find(n), ("c", c))
        return out

    def summary(self) -> frozenset:
        """What these statements unify between external nodes, and the types
        they give them."""
        classes: dict[int, list] = {}
        for name, p in self.preds.items():
            for k, n in enumerate(p.positions):
                classes.setdefault(self.u.find(n), []).append(("p", name, k))
        for c, n in self.consts.items():
            classes.setdefault(self.u.find(n), []).append(("c", c))
        return frozenset((tuple(sorted(keys)), self.u.type[root]) for root, keys in classes.items()
                         if len(keys) > 1 or self.u.type[root] is not None)

    def _locality(self, r, facts):
        n0 = len(self.diags)
        super()._locality(r, facts)            # with the types these statements imply
        alone = self.diags[n0:]
        del self.diags[n0:]
        own = self.u
        self.u = _ProgramTypes(self)            # with the whole program's types
        try:
            super()._locality(r, facts)
        finally:
            self.u = own
        if self.diags[n0:] != alone:
            self.ambiguous = True


class _ProgramTypes:
    """`Unifier.type_of` of an isolated check's nodes, answered with the
    whole program's types."""

    def __init__(self, iso: _Isolated):
        self.iso, self.u = iso, iso.u
        self.ext = iso.externals()

    def type_of(self, n: int):
        u = self.u
        root = u.find(n)
        ext = self.ext.get(root)
        known = self.iso.state.checker.preds if ext is not None and ext[0] == "p" else (
            self.iso.state.checker.consts)
        if ext is None or ext[1] not in known:      # new to the program: the update gives up
            return u.type[root]
        return self.iso.state.type_of(ext, resolved=False)


def _goal_or_structure(s) -> bool:
    return isinstance(s, (A.Include, A.TypeDecl)) or (isinstance(s, A.Fact) and s.kind == "goal")


def _usage(statements, checker):
    """Counted usage of `statements`: derived, read, stated, ensured names and head shapes."""
    derived, heads = {}, []
    read, stated = _Adder(), _Adder()
    statement_usage(statements, derived, read, stated, heads)
    dcount = _Counts()
    for h in heads:
        dcount.bump(h.name, 1)
    ensured = _Counts()
    shapes = _Counts()
    for h in heads:
        for e in checker._ensured_by(h):
            ensured.bump(e, 1)
        shapes.bump((h.name, tuple(_literal_key(a) for a in h.args)), 1)
    return {"derived": dcount, "read": read.counts, "stated": stated.counts, "ensured": ensured,
            "shapes": shapes}, derived


class _Adder:
    def __init__(self):
        self.counts = _Counts()

    def add(self, name):
        self.counts.bump(name, 1)


def _implies(iso: "_Isolated", summary) -> bool:
    """Whether the isolated check `iso` unifies and types all that `summary` says."""
    for keys, t in summary:
        nodes = []
        for k in keys:
            if k[0] == "p":
                p = iso.preds.get(k[1])
                if p is None:
                    return False
                nodes.append(p.positions[k[2]])
            elif k[1] in iso.consts:
                nodes.append(iso.consts[k[1]])
            else:
                return False
        roots = {iso.u.find(n) for n in nodes}
        if len(roots) != 1:
            return False
        have = iso.u.type[roots.pop()]
        if t is not None and meet(have, t) != have:
            return False
    return True


def common_prefix(a, b) -> int:
    """Length of the common prefix of two sequences of the same objects,
    comparing blocks at C speed first (identical objects compare equal at once)."""
    n = min(len(a), len(b))
    i, step = 0, 4096
    while step:
        while i + step <= n and all(map(operator.is_, a[i:i + step], b[i:i + step])):
            i += step
        step //= 8
    while i < n and a[i] is b[i]:
        i += 1
    return i


def _file_line(d):
    return d.span.file, d.span.line


def _start(s):
    return s.span.start


def _in_range(span, path, lo, hi) -> bool:
    return span is not None and span.file == path and lo <= span.start < hi


@dataclass
class CheckState:
    """A check of a program and what the update needs to re-check part of it."""
    checked: CheckedProgram
    checker: _Tracking
    path: str
    statements: tuple                   # the main file's, as checked
    stmt_refs: list                     # the references each of them made
    pre_refs: tuple                     # references before the main file's statements
    parse_diags: list                   # the parse diagnostics checked with (kept alive:
    parse_ids: set                      # their ids identify them)
    diagnostics: list                   # `checked.diagnostics`, as a list
    main_counts: dict                   # facts, rules, assertions of the main file
    first_use: dict
    first_derived: dict                 # name -> span of the first derivation
    counts: dict                        # usage multisets (see `_usage`), over all modules
    uses: _Counts                       # name -> references
    derives: _Counts                    # (name, persistent) -> derivations
    usage_diags: dict                   # name -> [W001/W002 diagnostics]
    values_bound: int                   # >= the distinct values (E018)
    remote_bound: int                   # >= the remote reads (E018)
    blocked: bool                       # an order-dependent report: updates give up

    def type_of(self, ext: tuple, resolved: bool = True):
        u, c = self.checker.u, self.checker
        n = c.preds[ext[1]].positions[ext[2]] if ext[0] == "p" else c.consts[ext[1]]
        return u.resolved(n) if resolved else u.type_of(n)

    # -------------------------------------------------------------- update

    def update(self, program: A.Program, parse_diags) -> "CheckState | None":
        """The state after the main file became `program` (parse
        diagnostics `parse_diags`), or None: check in full. It consumes this
        state (its usage multisets become the new state's, updated in place:
        copying them would cost in proportion to the program), so whatever
        it returns, this state is not used again (`blocked` says so)."""
        if self.blocked or program.file != self.path or self.checked.main is None:
            return None
        old, new = self.statements, program.statements
        if not old or not new:
            return None                 # W006 (no statements) comes and goes
        p = common_prefix(old, new)
        q = common_prefix(old[p:][::-1], new[p:][::-1])
        s_old, s_new = old[p:len(old) - q], new[p:len(new) - q]
        if any(_goal_or_structure(s) for s in itertools.chain(s_old, s_new)):
            return None
        iso_old, iso_new = _Isolated(self, s_old), _Isolated(self, s_new)
        for iso in (iso_old, iso_new):
            if iso.new_pred or any(d.code in ORDER_DEPENDENT for d in iso.diags):
                return None
        if iso_new.ambiguous:
            return None
        c = self.checker
        if not set(iso_new.consts) <= set(c.consts) or not set(iso_old.consts) <= set(iso_new.consts):
            return None                 # the program's constants would change
        sum_old, sum_new = iso_old.summary(), iso_new.summary()
        # the program's unification is the same if the new statements imply
        # what the old ones did and the rest of the program implies theirs
        if sum_old != sum_new and not (_implies(iso_new, sum_old) and self._implied(sum_new)):
            return None
        # usage multisets and derivations
        use_old, first_old = _usage(s_old, c)
        use_new, first_new = _usage(s_new, c)
        # From here on the multisets are updated in place (see the docstring).
        self.blocked = True
        counts = self.counts
        shapes_before = {key: key in counts["shapes"]
                         for key in itertools.chain(use_old["shapes"], use_new["shapes"])}
        for k in counts:
            for name, m in use_old[k].items():
                counts[k].bump(name, -m)
            for name, m in use_new[k].items():
                counts[k].bump(name, m)
        if any((key in counts["shapes"]) != was for key, was in shapes_before.items()):
            return None                 # W003 for the goals might change
        derives = self.derives
        persistent_before = {name: (name, True) in derives
                             for name, _ in itertools.chain(iso_old.derives, iso_new.derives)}
        for key, m in iso_old.derives.items():
            derives.bump(key, -m)
        for key, m in iso_new.derives.items():
            derives.bump(key, m)
        for name, was in persistent_before.items():
            if ((name, True) in derives) != was or (
                    (name, True) in derives and (name, False) in derives):
                return None             # persistence changes, or an E034 conflict
        uses = self.uses
        refs_old = [r for t in self.stmt_refs[p:len(old) - q] for r in t]
        refs_new = [r for t in iso_new.stmt_refs for r in t]
        for r in refs_old:
            uses.bump(r.name, -1)
        for r in refs_new:
            uses.bump(r.name, 1)
        if any(name not in uses and c.preds[name].decl is None for name in {r.name for r in refs_old}):
            return None                 # a predicate would disappear
        # E018's counts stay bounded
        values_bound = self.values_bound + len(iso_new.values)
        remote_bound = self.remote_bound + len(iso_new.remote_reads)
        strings = len(c.consts) + values_bound + len(c.preds)
        if max(values_bound + len(c.consts) + 2, strings,
               len(c.preds) + 2 * remote_bound) > limits.MAX_INDEX16:
            return None
        # where the old statements were, in virtual positions
        lo = s_old[0].span.start if s_old else None
        hi = s_old[-1].span.end + 1 if s_old else None
        path = self.path

        def gone(span):
            return lo is not None and _in_range(span, path, lo, hi)

        first_use = dict(self.first_use)
        first_derived = dict(self.first_derived)
        names = {r.name for r in itertools.chain(refs_old, refs_new)}
        names |= set(use_old["ensured"]) | set(use_new["ensured"])
        for name in names:
            got = iso_new.preds.get(name)
            mine = got.first_use if got is not None else None
            cur = first_use.get(name)
            if name not in c.early_first and (cur is None or gone(cur) or (
                    mine is not None and cur.file == path and mine.start < cur.start)):
                if cur is not None and gone(cur) and mine is None:
                    return None         # the next use is somewhere else
                if mine is not None:
                    first_use[name] = mine
            cur = first_derived.get(name)
            mine = first_new.get(name)
            if cur is not None and gone(cur):
                if mine is None:
                    if name in counts["derived"]:
                        return None     # the next derivation is somewhere else
                    del first_derived[name]
                else:
                    first_derived[name] = mine
            elif mine is not None and (cur is None or (cur.file == path and mine.start < cur.start)):
                first_derived[name] = mine
        # the diagnostics: the previous ones without those of the old
        # statements and chunks, and with the new ones merged in (ties in
        # `sort_key` keep the full check's order: parse reports, then the
        # checker's in the order made; none ties across statements)
        new_parse = [d for d in parse_diags if id(d) not in self.parse_ids]
        parse_ids = {id(d) for d in parse_diags}
        usage_diags = dict(self.usage_diags)
        main_file = program.file
        for name in names:
            pred = c.preds.get(name)
            ds = c._usage_warnings(name, pred, first_use.get(name), first_derived, counts["read"],
                                   counts["stated"], counts["ensured"], main_file) if pred else []
            if ds:
                usage_diags[name] = ds
            else:
                usage_diags.pop(name, None)
        own = list(iso_new.diags)
        own += [d for b, home in iso_new.remote_reads
                if (d := _consumption_error(c.preds.get(b.atom.name), b, home)) is not None]
        diags = self.diagnostics
        if s_old:                       # the old statements' reports are together
            a = bisect.bisect_left(diags, (path, s_old[0].span.line), key=_file_line)
            b = bisect.bisect_right(diags, (path, s_old[-1].span.end_line), key=_file_line)
            diags = diags[:a] + [d for d in diags[a:b] if not gone(d.span)] + diags[b:]
        else:
            diags = list(diags)
        for d in itertools.chain((d for name in names for d in self.usage_diags.get(name, ())),
                                 (d for d in self.parse_diags if id(d) not in parse_ids)):
            k = bisect.bisect_left(diags, sort_key(d), key=sort_key)
            while k < len(diags) and sort_key(diags[k]) == sort_key(d):
                if diags[k] is d:
                    del diags[k]
                    break
                k += 1
        for d in sorted(_dedupe(new_parse + own), key=sort_key):
            diags.insert(bisect.bisect_right(diags, sort_key(d), key=sort_key), d)
        for name in names:
            for d in usage_diags.get(name, ()):
                diags.insert(bisect.bisect_right(diags, sort_key(d), key=sort_key), d)
        # the result
        stmt_refs = self.stmt_refs[:p] + iso_new.stmt_refs + self.stmt_refs[len(old) - q:]
        preds = dict(self.checked.predicates)
        moved = False
        for name in names:
            if name in preds and preds[name].first_use != first_use.get(name):
                preds[name] = dataclasses.replace(preds[name], first_use=first_use.get(name))
                moved = moved or name not in c.early_created
        if moved:       # the checker meets predicates in the order of their first uses
            early = [n for n in preds if n in c.early_created or preds[n].first_use.file != path]
            later = sorted((n for n in preds if n not in c.early_created
                            and preds[n].first_use.file == path), key=lambda n: preds[n].first_use.start)
            preds = {n: preds[n] for n in itertools.chain(early, later)}
        var_types = dict(self.checked.var_types)
        for s in s_old:
            var_types.pop(s.span, None)
        ext = iso_new.externals()
        for span, scope in iso_new.var_nodes.items():
            types = {}
            for name, node in scope.items():
                e = ext.get(iso_new.u.find(node))
                types[name] = iso_new.u.resolved(node) if e is None else self.type_of(e)
            var_types[span] = types
        modules = self.checked.modules[:-1] + (Module(program.file, program),)
        kinds = {}
        for field_, kind in (("facts", A.Fact), ("rules", A.Rule), ("assertions", A.Assertion)):
            have = getattr(self.checked, field_)
            gone_ = [s for s in s_old if isinstance(s, kind)]
            came = tuple(s for s in s_new if isinstance(s, kind))
            if not gone_ and not came:
                kinds[field_] = have
                continue
            # the main file's statements are the tail, in order of (virtual) position
            tail = len(have) - self.main_counts[field_]
            at = s_old[0].span.start if s_old else s_new[0].span.start
            i = bisect.bisect_left(have, at, lo=tail, key=_start)
            kinds[field_] = have[:i] + came + have[i + len(gone_):]
        main_counts = {k: self.main_counts[k] - len(getattr(self.checked, k)) + len(v)
                       for k, v in kinds.items()}
        checked = CheckedProgram(
            main=program, modules=modules, predicates=preds,
            facts=kinds["facts"], goals=self.checked.goals, rules=kinds["rules"],
            assertions=kinds["assertions"],
            var_types=var_types, const_types=self.checked.const_types,
            references=self.pre_refs + tuple(itertools.chain.from_iterable(stmt_refs)),
            diagnostics=tuple(diags))
        return CheckState(
            checked=checked, checker=c, path=path, statements=new, stmt_refs=stmt_refs,
            pre_refs=self.pre_refs, parse_diags=list(parse_diags), parse_ids=parse_ids,
            diagnostics=diags, main_counts=main_counts,
            first_use=first_use, first_derived=first_derived, counts=counts, uses=uses,
            derives=derives, usage_diags=usage_diags, values_bound=values_bound,
            remote_bound=remote_bound, blocked=False)

    def _implied(self, summary) -> bool:
        """Whether what `summary` unifies is already so in the program."""
        c = self.checker
        for keys, t in summary:
            nodes = [c.preds[k[1]].positions[k[2]] if k[0] == "p" else c.consts[k[1]] for k in keys]
            roots = {c.u.find(n) for n in nodes}
            if len(roots) != 1:
                return False
            have = c.u.type[roots.pop()]
            if t is not None and meet(have, t) != have:
                return False
        return True


def check_program_state(program: A.Program, diagnostics=(), *, read_file=None, base_dir=None,
                        resolve=None) -> CheckState:
    """`check_program`, keeping what `CheckState.update` needs."""
    if resolve is not None:
        policy = _CallbackPolicy(resolve)
    else:
        import os
        policy = IncludePolicy.for_main_file(os.path.join(base_dir or ".", "x"))
    c = _Tracking(read_file, policy)
    c.diags.extend(diagnostics)
    n_parse = len(c.diags)
    checked = c._check(program, base_dir)
    main_stmts = program.statements if program is not None else ()
    all_stmts = [s for m in c.modules for s in m.program.statements]
    counts, first_derived = _usage(all_stmts, c)
    uses = _Counts()
    for r in c.refs:
        uses.bump(r.name, 1)
    usage_diags: dict = {}
    checker_diags = c.diags[n_parse:]
    for d in checker_diags:
        if d.code in ("W001", "W002"):
            name = d.message.split("`")[1]
            usage_diags.setdefault(name, []).append(d)
    first_use = {n: p.first_use for n, p in c.preds.items() if p.first_use is not None}
    blocked = (program is None or len(c.stmt_refs) != len(main_stmts)
               or any(d.code in ORDER_DEPENDENT for d in checked.diagnostics))
    return CheckState(
        checked=checked, checker=c, path=program.file if program is not None else "",
        statements=main_stmts, stmt_refs=c.stmt_refs, pre_refs=tuple(c.refs[:c.main_refs_at]),
        parse_diags=c.diags[:n_parse], parse_ids={id(d) for d in c.diags[:n_parse]},
        diagnostics=list(checked.diagnostics),
        main_counts={"facts": sum(1 for s in main_stmts if isinstance(s, A.Fact) and s.kind != "goal"),
                     "rules": sum(1 for s in main_stmts if isinstance(s, A.Rule)),
                     "assertions": sum(1 for s in main_stmts if isinstance(s, A.Assertion))},
        first_use=first_use,
        first_derived=first_derived, counts=counts, uses=uses, derives=c.derives,
        usage_diags=usage_diags, values_bound=len(c.values), remote_bound=len(c.remote_reads),
        blocked=blocked)


__all__ = ["CheckState", "check_program_state", "_prelude"]
