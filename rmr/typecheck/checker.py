"""The checker: parsed modules -> `CheckedProgram` with diagnostics.

Passes, in order:
  1. load: the prelude, the main file and its includes (cycles, missing files);
  2. declarations: signatures, `ensures` clauses, duplicates and conflicts;
  3. inference: arity and types of every use, unified over the whole program;
  4. statements: facts, rules (range restriction, comprehensions, locality)
     and time assertions;
  5. program-wide warnings: derived-never-used, used-never-derived, goals.
Each pass reports and goes on; nothing here raises on bad input.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass, field
from typing import Callable

from rmr.diagnostics import Diagnostic, Note, sort_key
from rmr.parser import ast as A
from rmr.parser import parse, parse_file
from rmr.parser.parse import MAX_FILE_BYTES
from rmr.parser.ast import Span
from rmr.typecheck import limits
from rmr.source import stdlib_dir
from rmr.typecheck.includes import IncludePolicy, Refused
from rmr.typecheck.program import TYPES, CheckedProgram, Module, PredicateInfo, Reference
from rmr.typecheck.types import Unifier, describe

ReadFile = Callable[[str], "str | None"]
Resolve = Callable[[str, str], "str | None"]     # (include name, base dir) -> path
INT_MAX = 2**31 - 1
ARITH = {"+", "-", "*", "/", "%"}
ORDER = {"<", "<=", ">", ">="}
EQUALITY = {"=", "!="}
LOGIC = {"and", "or"}


# ------------------------------------------------------------------ stdlib

def prelude_path() -> str:
    return os.path.join(stdlib_dir(), "prelude.rmr")


@functools.lru_cache(maxsize=1)
def _prelude() -> Module:
    path = prelude_path()
    program, diags = parse_file(path)
    assert program is not None and not diags, f"the stdlib prelude does not parse: {diags}"
    return Module(path, program, is_prelude=True)


@functools.lru_cache(maxsize=1)
def stdlib_actions() -> dict[str, str]:
    """Actions declared by stdlib modules other than the prelude: name -> file."""
    out: dict[str, str] = {}
    base = stdlib_dir()
    for name in sorted(os.listdir(base)):
        if not name.endswith(".rmr") or name == "prelude.rmr":
            continue
        program, _ = parse_file(os.path.join(base, name))
        for s in program.statements if program else ():
            if isinstance(s, A.TypeDecl) and s.is_action:
                out.setdefault(s.name, name)
    return out


# ------------------------------------------------------------------ entry points

def check_file(path: str, *, read_file: ReadFile | None = None, include_paths=(),
               project_root: str | None = None) -> CheckedProgram:
    """Check the program whose main file is `path` (shown as given).
    Includes stay in the project (`project_root`, default the file's
    directory), `include_paths` and the stdlib (rmr.typecheck.includes)."""
    policy = IncludePolicy.for_main_file(path, include_paths, project_root)
    return _Checker(read_file, policy).run_file(path)


def check_source(text: str, file: str = "<input>", *, read_file: ReadFile | None = None,
                 base_dir: str | None = None, include_paths=(),
                 project_root: str | None = None) -> CheckedProgram:
    """Check unsaved text (an editor buffer) as if it were the file `file`.
    Includes resolve relative to `base_dir` (default: the file's directory)
    and stay in `project_root` (default: `base_dir`), `include_paths` and
    the stdlib."""
    base = base_dir if base_dir is not None else os.path.dirname(file)
    policy = IncludePolicy.for_main_file(os.path.join(base, "x"), include_paths,
                                         project_root if project_root is not None else (base or "."))
    return _Checker(read_file, policy).run_text(text, file, base_dir)


def check_program(program: A.Program, diagnostics=(), *, read_file: ReadFile | None = None,
                  base_dir: str | None = None, resolve: Resolve | None = None) -> CheckedProgram:
    """Check a program already parsed (with its parse `diagnostics`), as the
    language server does after re-parsing only what an edit touched.
    `resolve(name, base)`, when given, decides where an include is (None:
    not found), e.g. only inside the workspace and the stdlib."""
    if resolve is not None:
        policy = _CallbackPolicy(resolve)
    else:
        policy = IncludePolicy.for_main_file(os.path.join(base_dir or ".", "x"))
    checker = _Checker(read_file, policy)
    checker.diags.extend(diagnostics)
    return checker._check(program, base_dir)


class _CallbackPolicy:
    """An include policy given as `resolve(name, base) -> path | None` (the
    language server's, which knows the workspace and the open buffers)."""

    def __init__(self, resolve: Resolve) -> None:
        self._resolve = resolve
        self.project = "the workspace"

    def resolve(self, name: str, base: str, exists=None):
        from rmr.typecheck.includes import Resolved
        found = self._resolve(name, base)
        return Resolved(found, os.path.realpath(found)) if found is not None else None

    def search_dirs(self, base: str) -> list[str]:
        return [base, stdlib_dir()]


# ------------------------------------------------------------------ the checker

@dataclass
class _Pred:
    name: str
    is_action: bool = False
    arity: int | None = None
    arity_origin: Span | None = None
    positions: list[int] = field(default_factory=list)
    decl: A.TypeDecl | None = None
    decl_module_index: int = -1
    persistent_at: Span | None = None
    temporary_at: Span | None = None
    first_use: Span | None = None
    from_prelude: bool = False


class _Checker:
    def __init__(self, read_file: ReadFile | None, policy: IncludePolicy):
        self.read_file = read_file
        self.policy = policy
        self.diags: list[Diagnostic] = []
        self.modules: list[Module] = []
        self.u = Unifier()
        self.preds: dict[str, _Pred] = {}
        self.consts: dict[str, int] = {}
        self.refs: list[Reference] = []
        self.var_nodes: dict[Span, dict[str, int]] = {}
        self.main: A.Program | None = None
        self.remote_reads: list[tuple[A.BodyFact, A.BodyFact]] = []   # (fact, home fact)
        self.values: set = set()          # distinct constants the bytecode must number (E018)
        self.source_bytes = 0             # text loaded so far, main file and includes (E006)

    def error(self, code: str, message: str, span: Span, *notes: Note):
        self.diags.append(Diagnostic(code, message, span, tuple(notes)))

    # ---------------------------------------------------------- 1. loading

    def run_file(self, path: str) -> CheckedProgram:
        program = self._load(path, None)
        return self._check(program)

    def run_text(self, text: str, file: str, base_dir: str | None) -> CheckedProgram:
        program, diags = parse(text, file)
        self.source_bytes += len(text)
        self.diags.extend(diags)
        return self._check(program, base_dir)

    def _load(self, path: str, at: Span | None) -> A.Program | None:
        text = self.read_file(path) if self.read_file else None
        if text is not None:
            program, diags = parse(text, path)
            self.diags.extend(diags)
            return program
        try:
            program, diags = parse_file(path)
        except (OSError, ValueError) as e:
            reason = getattr(e, "strerror", None) or str(e)
            if at is None:
                self.error("E020", f"cannot read `{path}`: {reason}", Span(path, 1, 1, 1, 1))
            else:
                self.error("E020", f"cannot read included file `{path}`: {reason}", at)
            return None
        if program is not None:
            self.source_bytes += len(program.text)
            if at is not None and self.source_bytes > MAX_FILE_BYTES:
                self.error("E006", f"with `{path}` the program's files hold {self.source_bytes} "
                           f"characters; the limit for all of them together is {MAX_FILE_BYTES} "
                           "bytes", at)
                return None
        if program is None and at is not None:
            # not source (binary, not UTF-8, too large): one line at the include
            reason = "; ".join(d.message for d in diags)
            self.error("E017", f"included file `{path}` is not RMR source: {reason}", at)
            return None
        self.diags.extend(diags)
        return program

    def _check(self, program: A.Program | None, base_dir: str | None = None) -> CheckedProgram:
        self.main = program
        self.modules.append(_prelude())
        if program is not None:
            seen: set[str] = {os.path.realpath(prelude_path())}
            self._includes(program, base_dir or os.path.dirname(program.file), [program.file], seen)
            self.modules.append(Module(program.file, program))
        self._declarations()
        self._statements()
        self._warnings()
        return self._result()

    def _includes(self, program: A.Program, base: str, chain: list[str], seen: set[str]):
        for s in program.statements:
            if not isinstance(s, A.Include):
                continue
            found = self.policy.resolve(s.path, base, self._exists)
            if found is None:
                dirs = ", ".join(f"`{d or '.'}`" for d in self.policy.search_dirs(base)[:-1])
                self.error("E020", f"included file `{s.path}` not found (looked in {dirs} and the "
                           "stdlib)", s.path_span)
                continue
            if isinstance(found, Refused):
                self.error("E016", f"`{s.path}` is outside the project (`{self.policy.project}`) "
                           "and the stdlib, so it is not read; allow its directory with "
                           "`--include-path DIR`", s.path_span)
                continue
            path, real = found.path, found.real
            if real in {os.path.realpath(c) for c in chain}:
                cycle = " -> ".join(os.path.basename(c) for c in chain + [path])
                self.error("E021", f"include cycle: {cycle}", s.path_span)
                continue
            if real in seen:
                continue            # already included elsewhere: once is enough
            seen.add(real)
            sub = self._load(path, s.path_span)
            if sub is None:
                continue
            self._includes(sub, os.path.dirname(path), chain + [path], seen)
            self.modules.append(Module(path, sub))

    def _exists(self, cand: str) -> bool:
        if self.read_file and self.read_file(cand) is not None:
            return True
        return os.path.isfile(cand)

    def _all(self, kind):
        for i, m in enumerate(self.modules):
            for s in m.program.statements:
                if isinstance(s, kind):
                    yield i, m, s

    # ---------------------------------------------------------- 2. declarations

    def _declarations(self):
        for i, m, d in self._all(A.TypeDecl):
            self.refs.append(Reference(d.name, d.name_span, "decl"))
            bad = [p for p in d.params if p.type_name not in TYPES and p.type_name[:1].islower()]
            for p in bad:
                self.error("E030", f"unknown type `{p.type_name}`; the types are "
                           + ", ".join(f"`{t}`" for t in TYPES), p.span)
            types = tuple(p.type_name if p.type_name in TYPES else None for p in d.params)
            pred = self.preds.get(d.name)
            if pred is not None and pred.decl is not None:
                old = pred.decl
                old_types = tuple(p.type_name for p in old.params)
                if old.is_action != d.is_action:
                    kind = "an action" if old.is_action else "a fact"
                    self.error("E031", f"`{d.name}` is already declared as {kind}", d.name_span,
                               Note(old.name_span, "first declared here"))
                elif old_types != tuple(p.type_name for p in d.params):
                    self.error("E032", f"`{d.name}` is already declared with a different "
                               f"signature ({', '.join(old_types)})", d.name_span,
                               Note(old.name_span, "first declared here"))
                elif not m.is_prelude and not self.modules[pred.decl_module_index].is_prelude:
                    self.diags.append(Diagnostic("W004", f"`{d.name}` is declared twice",
                                                 d.name_span, (Note(old.name_span, "first declared here"),)))
                continue
            pred = self._pred(d.name)
            pred.decl, pred.decl_module_index = d, i
            pred.is_action = d.is_action
            pred.from_prelude = m.is_prelude
            pred.arity, pred.arity_origin = len(d.params), d.name_span
            self._arity_limit(d.name, len(d.params), d.name_span)
            pred.positions = [self.u.node(t, p.span) for t, p in zip(types, d.params)]
            if d.params and types[0] is not None and types[0] != "robot":
                self.error("E042", f"the first parameter of `{d.name}` must be `robot` (the "
                           f"robot that owns it), not `{types[0]}`", d.params[0].span)
        # ensures clauses, once every declaration is known
        for _, _, d in self._all(A.TypeDecl):
            if not d.ensures or self.preds[d.name].decl is not d:
                continue
            if not d.is_action:
                self.error("E033", "only actions have an `ensures` clause", d.ensures[0].span)
                continue
            params = {p.var: k for k, p in enumerate(d.params) if p.var}
            scope = {name: self.preds[d.name].positions[k] for name, k in params.items()}
            for atom in d.ensures:
                target = self.preds.get(atom.name)
                if target is not None and target.is_action:
                    self.error("E033", f"`{atom.name}` is an action; `ensures` lists the facts "
                               "the action's completion inserts", atom.name_span)
                    continue
                for arg in atom.args:
                    if isinstance(arg, A.Var) and arg.name not in params:
                        self.error("E033", f"`{arg.name}` is not a parameter of `{d.name}`; "
                                   "name the parameters (`robot R, area A`) to use them here",
                                   arg.span)
                    elif not isinstance(arg, A.TERMS):
                        self.error("E033", "`ensures` arguments are parameters or constants",
                                   arg.span)
                self._use(atom, dict(scope), "ensures")

    def _sensed_by_stdlib(self, pred) -> bool:
        """Declared by a stdlib module (e.g. fleet.rmr's alive/left): the
        runtime inserts it, so reading it without deriving it is intended."""
        if pred.decl is None:
            return False
        path = os.path.realpath(self.modules[pred.decl_module_index].path)
        return path.startswith(os.path.realpath(stdlib_dir()) + os.sep)

    def _pred(self, name: str) -> _Pred:
        pred = self.preds.get(name)
        if pred is None:
            pred = self.preds[name] = _Pred(name)
        return pred

    # ---------------------------------------------------------- 3. inference

    def _use(self, atom: A.Atom, scope: dict[str, int], role: str) -> _Pred:
        """Record one use of a predicate and unify its argument types."""
        self.refs.append(Reference(atom.name, atom.name_span, role))
        pred = self._pred(atom.name)
        if pred.first_use is None:
            pred.first_use = atom.name_span
        n = len(atom.args)
        if pred.arity is None:
            pred.arity, pred.arity_origin = n, atom.span
            self._arity_limit(atom.name, n, atom.span)
            pred.positions = [self.u.node() for _ in range(n)]
            if n:
                self.u.constrain(pred.positions[0], "robot", atom.span)
        elif pred.arity != n:
            what = "declared" if pred.decl is not None else "first used"
            self.error("E040", f"`{atom.name}` takes {pred.arity} argument"
                       f"{'s' if pred.arity != 1 else ''} but is given {n}", atom.span,
                       Note(pred.arity_origin, f"{what} with {pred.arity} here"))
            for arg in atom.args:
                self._expr(arg, scope)
            return pred
        if n == 0:
            self.error("E042", f"`{atom.name}` has no arguments; its first argument must be the "
                       "robot that owns it", atom.span)
            return pred
        for k, arg in enumerate(atom.args):
            node = self._expr(arg, scope)
            if k == 0 and not isinstance(arg, (A.Var, A.Const)):
                self.error("E042", f"the first argument of `{atom.name}` must be a robot "
                           "(a variable or a robot constant)", arg.span)
                continue
            mm = self.u.unify(pred.positions[k], node, arg.span)
            if mm is not None:
                if k == 0:
                    self.error("E042", f"the first argument of `{atom.name}` must be a robot, "
                               f"but `{_text(arg)}` is {describe(mm.found)}", arg.span,
                               *_origin_note(mm.found_origin, arg.span, f"`{_text(arg)}` is {describe(mm.found)} here"))
                else:
                    self.error("E041", f"type mismatch: argument {k + 1} of `{atom.name}` is "
                               f"{describe(mm.expected)}, but `{_text(arg)}` is {describe(mm.found)}",
                               arg.span,
                               *_origin_note(mm.expected_origin, arg.span,
                                             f"argument {k + 1} of `{atom.name}` is {describe(mm.expected)} because of this"),
                               *_origin_note(mm.found_origin, arg.span,
                                             f"`{_text(arg)}` is {describe(mm.found)} because of this"))
        return pred

    def _arity_limit(self, name: str, n: int, span: Span):
        if n > limits.MAX_ARITY:
            self.error("E014", f"`{name}` has {n} arguments; the limit is {limits.MAX_ARITY}, the "
                       "owner robot included", span)

    def _expr(self, e: A.Expr, scope: dict[str, int]) -> int:
        """The type node of an expression (reporting E049 for operator misuse)."""
        u = self.u
        if isinstance(e, A.Var):
            if e.anonymous:
                return u.node()
            if e.name not in scope:
                scope[e.name] = u.node()
            return scope[e.name]
        if isinstance(e, A.Const):
            if e.name not in self.consts:
                self.consts[e.name] = u.node("sym", e.span)
            return self.consts[e.name]
        if isinstance(e, A.Int):
            if e.value > INT_MAX:
                self.error("E010", f"integer {e.value} does not fit in 32 bits (the largest is "
                           f"{INT_MAX})", e.span)
            self.values.add(e.value)
            return u.node("num", e.span)
        if isinstance(e, A.Float):
            if limits.rounds_to_zero(e.value):
                self.diags.append(Diagnostic("W007", f"`{_text(e)}` is smaller than the "
                                             "smallest binary32 float and becomes 0.0", e.span))
            self.values.add(("f", e.value))
            return u.node("float", e.span)
        if isinstance(e, A.Str):
            self.values.add(("s", e.value))
            return u.node("string", e.span)
        if isinstance(e, A.Bool):
            return u.node("bool", e.span)
        if isinstance(e, A.UnOp):
            if e.op == "-" and isinstance(e.operand, (A.Int, A.Float)):
                self.values.add(("-", e.operand.value))
            if e.op == "-" and isinstance(e.operand, A.Int) and e.operand.value == INT_MAX + 1:
                return u.node("num", e.span)
            inner = self._expr(e.operand, scope)
            want = "num" if e.op == "-" else "bool"
            self._require(inner, want, e.operand, f"`{e.op}`")
            return inner
        assert isinstance(e, A.BinOp)
        left = self._expr(e.left, scope)
        right = self._expr(e.right, scope)
        if e.op in LOGIC:
            self._require(left, "bool", e.left, f"`{e.op}`")
            self._require(right, "bool", e.right, f"`{e.op}`")
            return left
        mm = u.unify(left, right, e.span)
        if mm is not None:
            self.error("E049", f"`{e.op}` compares or combines {describe(mm.expected)} "
                       f"`{_text(e.left)}` with {describe(mm.found)} `{_text(e.right)}`", e.op_span,
                       *_origin_note(mm.expected_origin, e.span, f"`{_text(e.left)}` is {describe(mm.expected)} here"),
                       *_origin_note(mm.found_origin, e.span, f"`{_text(e.right)}` is {describe(mm.found)} here"))
            return u.node("bool" if e.op in ORDER | EQUALITY else None)
        if e.op in ARITH:
            self._require(left, "int" if e.op == "%" else "num", e, f"`{e.op}`")
            return left
        if e.op in ORDER:
            self._require(left, "num", e, f"`{e.op}`")
        return u.node("bool", e.span)

    def _require(self, node: int, want: str, e: A.Expr, what: str):
        mm = self.u.constrain(node, want, e.span)
        if mm is not None:
            self.error("E049", f"{what} needs {describe(want)}, but `{_text(e)}` is "
                       f"{describe(mm.found)}", e.span,
                       *_origin_note(mm.found_origin, e.span, f"`{_text(e)}` is {describe(mm.found)} here"))

    # ---------------------------------------------------------- 4. statements

    def _statements(self):
        for i, m in enumerate(self.modules):
            for s in m.program.statements:
                self._statement(s, i)

    def _statement(self, s: A.Statement, module_index: int):
        if isinstance(s, A.Fact):
            self._fact(s)
        elif isinstance(s, A.Rule):
            self._rule(s, module_index)
        elif isinstance(s, A.Assertion):
            self._assertion(s)

    def _derive(self, atom: A.Atom, persistent: bool, span: Span):
        """Record that `atom` is stated or derived with (or without) `!`."""
        pred = self.preds[atom.name]
        if pred.is_action:
            return
        if persistent:
            if pred.temporary_at is not None:
                self.error("E034", f"`{atom.name}` is derived as a persistent fact here but as a "
                           "temporary fact elsewhere", span, Note(pred.temporary_at, "temporary here"))
            elif pred.persistent_at is None:
                pred.persistent_at = span
        else:
            if pred.persistent_at is not None:
                self.error("E034", f"`{atom.name}` is derived as a temporary fact here but as a "
                           "persistent fact elsewhere (write `!`)", span,
                           Note(pred.persistent_at, "persistent here"))
            elif pred.temporary_at is None:
                pred.temporary_at = span

    def _fact(self, f: A.Fact):
        scope: dict[str, int] = {}
        self.var_nodes[f.span] = scope
        role = "goal" if f.kind == "goal" else "fact"
        pred = self._use(f.atom, scope, role)
        what = {"goal": "a goal", "persistent": "an initial fact", "temporary": "an initial fact"}[f.kind]
        if pred.is_action:
            self.error("E044", f"`{f.atom.name}` is an action, so it cannot be {what}; actions are "
                       "derived by rules", f.atom.name_span, *_decl_note(pred))
            return
        for k, arg in enumerate(f.atom.args):
            if k > 0 and isinstance(arg, A.Var):
                self.error("E046", f"`{arg.name}` is a free variable in {what}: only the owner "
                           "(the first argument) may be a variable, meaning every robot", arg.span)
            elif not isinstance(arg, A.TERMS) and not A.is_negative_literal(arg):
                self.error("E009", f"arguments of {what} must be constants or literals", arg.span)
            elif k == 0 and isinstance(arg, A.Var) and arg.anonymous:
                self.error("E046", "the owner of a fact cannot be `_`; write a variable such as "
                           "`R` to mean every robot", arg.span)
        if f.kind != "goal":
            self._derive(f.atom, f.kind == "persistent", f.span)

    def _rule(self, r: A.Rule, module_index: int):
        scope: dict[str, int] = {}
        self.var_nodes[r.span] = scope
        facts = [b for b in r.body if isinstance(b, A.BodyFact)]
        for b in facts:
            self._body_fact(b, scope)
        for b in r.body:
            if isinstance(b, A.Guard):
                self._guard(b, scope)
        bound = {v.name for b in facts for v in A.atom_vars(b.atom)}
        self._bind_guards([b for b in r.body if isinstance(b, A.Guard)], bound)
        self._head(r.head, scope, bound, module_index)
        self._rule_limits(r, facts)
        if not facts:
            self.error("E054", "this rule's body has no fact, so no robot runs it", r.span)
        else:
            self._locality(r, facts)
            home = _robot_key(facts[0].atom.owner)
            if r.linear:
                self.remote_reads.extend((b, facts[0]) for b in facts[1:] if not b.persistent
                                         and _robot_key(b.atom.owner) != home)
        self._singletons(r)

    def _rule_limits(self, r: A.Rule, facts: list[A.BodyFact]):
        """The rule fits the bytecode: stack depth of every guard and head
        fact, registers, and the arity of what a relay ships (E012, E014, E015)."""
        guards = [b for b in r.body if isinstance(b, A.Guard)]
        emits: list[A.Atom] = []
        comp_vars = 0

        def head(items):
            nonlocal comp_vars
            for item in items:
                if isinstance(item, A.HeadFact):
                    emits.append(item.atom)
                else:
                    comp_vars += len(item.vars)
                    guards.extend(b for b in item.body if isinstance(b, A.Guard))
                    head(item.head)
        head(r.head)
        for g in guards:
            self._stack_limit(limits.stack_need(g.expr), g.span, "this guard")
        for atom in emits:
            self._stack_limit(limits.args_need(atom.args), atom.span, f"`{atom.name}(...)`")
        names = {v.name for v in _rule_vars(r)}
        if len(names) + comp_vars > limits.MAX_REGS:
            self.error("E015", f"this rule needs {len(names) + comp_vars} registers (one per "
                       "variable, and one per comprehension variable and comprehension); the "
                       f"limit is {limits.MAX_REGS}", r.span)
        if facts:
            home = _robot_key(facts[0].atom.owner)
            keys = {_robot_key(b.atom.owner) for b in facts} - {home}
            shipped = {v.name for b in facts if _robot_key(b.atom.owner) != home
                       or any(_robot_key(a) in keys for a in b.atom.args[1:])
                       for v in A.atom_vars(b.atom) if not v.anonymous}
            if keys and home is not None and home.startswith("V"):
                shipped.discard(home[1:])
            for b in facts:                 # a home link may be sent on as `link~k(V, args...)`
                if (keys and _robot_key(b.atom.owner) == home and len(b.atom.args) + 1 > limits.MAX_ARITY
                        and any(_robot_key(a) in keys for a in b.atom.args[1:])):
                    self.error("E014", f"`{b.atom.name}` links this rule to another robot, which "
                               f"receives a copy with one more argument; a link has at most "
                               f"{limits.MAX_ARITY - 1} arguments", b.atom.span)
            if keys and 1 + len(shipped) > limits.MAX_ARITY:
                self.error("E014", f"this rule ships {len(shipped)} values from another robot to "
                           f"its home robot; at most {limits.MAX_ARITY - 1} can be shipped (a "
                           "generated fact of at most 32 arguments)", r.span)

    def _stack_limit(self, need: int, span: Span, what: str):
        if need > limits.MAX_STACK:
            self.error("E012", f"{what} needs {need} values on the evaluation stack; the limit "
                       f"is {limits.MAX_STACK}; write operators left-nested (`X + X + X`) or bind "
                       "parts to variables in guards", span)

    def _body_fact(self, b: A.BodyFact, scope):
        pred = self._use(b.atom, scope, "body")
        if pred.is_action:
            self.error("E044", f"`{b.atom.name}` is an action; a rule body can only match facts",
                       b.atom.name_span, *_decl_note(pred),
                       *self._ensures_hint(pred))

    def _ensures_hint(self, pred: _Pred):
        if pred.decl is not None and pred.decl.ensures:
            e = pred.decl.ensures[0]
            return (Note(e.span, f"its completion inserts `{e.name}`: match that instead"),)
        return ()

    def _guard(self, g: A.Guard, scope):
        node = self._expr(g.expr, scope)
        mm = self.u.constrain(node, "bool", g.span)
        if mm is not None:
            self.error("E049", f"a guard must be a boolean expression, but this is "
                       f"{describe(mm.found)}", g.span)

    def _bind_guards(self, guards: list[A.Guard], bound: set[str]):
        """`X = e` binds X once e's variables are bound; then every guard
        variable must be bound (range restriction)."""
        pending = list(guards)
        changed = True
        while changed:
            changed = False
            for g in list(pending):
                e = g.expr
                if isinstance(e, A.BinOp) and e.op == "=":
                    for var, other in ((e.left, e.right), (e.right, e.left)):
                        if (isinstance(var, A.Var) and not var.anonymous and var.name not in bound
                                and all(v.name in bound for v in A.expr_vars(other))):
                            bound.add(var.name)
                            pending.remove(g)
                            changed = True
                            break
        for g in guards:
            for v in A.expr_vars(g.expr):
                if v.anonymous:
                    self.error("E045", "`_` cannot be used in a guard: it never has a value", v.span)
                elif v.name not in bound:
                    self.error("E045", f"`{v.name}` in this guard is not bound by any fact of the "
                               "body", v.span)
                    bound.add(v.name)       # report once

    def _head(self, items, scope, bound: set[str], module_index: int):
        for item in items:
            if isinstance(item, A.HeadFact):
                self._head_fact(item, scope, bound, module_index)
            else:
                self._comprehension(item, scope, bound, module_index)

    def _head_fact(self, h: A.HeadFact, scope, bound, module_index):
        pred = self._use(h.atom, scope, "head")
        self._undeclared_action(h.atom, pred, module_index)
        if pred.is_action and h.persistent:
            self.error("E044", f"`{h.atom.name}` is an action; `!` marks a persistent fact and an "
                       "action is never stored", h.span, *_decl_note(pred))
        elif not pred.is_action:
            self._derive(h.atom, h.persistent, h.span)
        where = "a persistent fact" if h.persistent else "the head"
        for v in A.atom_vars(h.atom):
            if v.anonymous:
                self.error("E045", f"`_` in {where} would leave the derived value undefined", v.span)
            elif v.name not in bound:
                self.error("E045", f"`{v.name}` in {where} is not bound by the body", v.span)

    def _comprehension(self, c: A.Comprehension, scope, bound: set[str], module_index):
        listed: set[str] = set()
        for v in c.vars:
            if v.name in bound:
                self.error("E048", f"comprehension variable `{v.name}` is already bound by the "
                           "enclosing rule; use a new name", v.span)
            elif v.name in listed:
                self.error("E048", f"`{v.name}` is listed twice", v.span)
            listed.add(v.name)
        facts = [b for b in c.body if isinstance(b, A.BodyFact)]
        inner_bound = set(bound)
        for b in facts:
            self._body_fact(b, scope)
            for v in A.atom_vars(b.atom):
                if v.anonymous or v.name in bound:
                    continue
                if v.name not in listed:
                    self.error("E048", f"`{v.name}` in the comprehension's body is neither listed "
                               "before the first `|` nor bound by the enclosing rule", v.span)
                    listed.add(v.name)
                inner_bound.add(v.name)
        for v in c.vars:
            if v.name not in inner_bound and v.name not in bound:
                self.error("E048", f"comprehension variable `{v.name}` is not bound by the "
                           "comprehension's body", v.span)
                inner_bound.add(v.name)
        guards = [b for b in c.body if isinstance(b, A.Guard)]
        for g in guards:
            self._guard(g, scope)
        self._bind_guards(guards, inner_bound)
        self._head(c.head, scope, inner_bound, module_index)

    def _undeclared_action(self, atom: A.Atom, pred: _Pred, module_index: int):
        if pred.decl is None:
            module = stdlib_actions().get(atom.name)
            if module is not None:
                self.error("E043", f"`{atom.name}` is an action of the stdlib module `{module}`, "
                           f"which is not included; add `include \"{module}\".`", atom.name_span)
            return
        if (pred.is_action and pred.decl_module_index == module_index
                and (pred.decl.span.start > atom.span.start)):
            self.error("E043", f"action `{atom.name}` is used before its declaration",
                       atom.name_span, Note(pred.decl.name_span, "declared here"))

    def _locality(self, r: A.Rule, facts: list[A.BodyFact]):
        """Every body fact must belong to the home robot or to a robot linked
        to it by another body fact (Meld-style localization)."""
        home_fact = facts[0]
        home = _robot_key(home_fact.atom.owner)
        if home is None:
            return
        links: dict[str, set[str]] = {}
        scope = self.var_nodes[r.span]

        def robot_terms(atom):
            for arg in atom.args[1:]:
                key = _robot_key(arg)
                if key is None:
                    continue
                node = scope.get(arg.name) if isinstance(arg, A.Var) else self.consts.get(arg.name)
                if node is not None and self.u.type_of(node) == "robot":
                    yield key

        all_facts = list(facts) + [b for c in _comprehensions(r.head) for b in c.body
                                   if isinstance(b, A.BodyFact)]
        for b in all_facts:
            owner = _robot_key(b.atom.owner)
            if owner is None:
                continue
            for other in robot_terms(b.atom):
                links.setdefault(owner, set()).add(other)
                links.setdefault(other, set()).add(owner)
        reach, todo = {home}, [home]
        while todo:
            for nxt in links.get(todo.pop(), ()):
                if nxt not in reach:
                    reach.add(nxt)
                    todo.append(nxt)
        for b in all_facts:
            owner = _robot_key(b.atom.owner)
            if owner is None or owner in reach:
                continue
            h, o = _show_key(home), _show_key(owner)
            self.error("E053", f"this rule runs at robot {h} (the owner of its first fact "
                       f"`{home_fact.atom.name}`), but `{b.atom.name}` belongs to robot {o} and "
                       f"no fact in the body links {h} and {o}; add a link fact such as "
                       f"`!edge({h.strip('`')}, {o.strip('`')})` or `neighbor({h.strip('`')}, "
                       f"{o.strip('`')})`", b.atom.span,
                       Note(home_fact.atom.span, f"the rule's home robot is {h}, from this fact"))
            reach.add(owner)

    def _singletons(self, r: A.Rule):
        counts: dict[str, list[A.Var]] = {}
        for v in _rule_vars(r):
            counts.setdefault(v.name, []).append(v)
        for name, uses in counts.items():
            if len(uses) == 1 and name[:1].isupper():
                self.diags.append(Diagnostic(
                    "W005", f"`{name}` occurs only once in this rule; write `_` or `_{name}` if it "
                    "may match anything", uses[0].span))

    def _assertion(self, a: A.Assertion):
        scope: dict[str, int] = {}
        self.var_nodes[a.span] = scope
        atoms = {}
        for label, arg in (("Start", a.start), ("Finish", a.finish)):
            atom = arg.atom if isinstance(arg, A.PersistentAtom) else arg
            if not isinstance(atom, A.Atom):
                self.error("E050", f"the {label} of a time assertion must be a fact, such as "
                           "`offline(A, L)`", _span_of(arg))
                continue
            pred = self._use(atom, scope, "assert")
            if pred.is_action:
                self.error("E050", f"the {label} of a time assertion must be a fact, but "
                           f"`{atom.name}` is an action", atom.name_span, *_decl_note(pred))
                continue
            atoms[label] = atom
        if len(atoms) == 2:
            so, fo = _robot_key(atoms["Start"].owner), _robot_key(atoms["Finish"].owner)
            if so is not None and fo is not None and so != fo:
                self.error("E050", f"Start and Finish must belong to the same robot, but Start is "
                           f"owned by {_show_key(so)} and Finish by {_show_key(fo)}",
                           atoms["Finish"].owner.span, Note(atoms["Start"].owner.span, "Start's owner"))
        start_vars = {v.name for v in A.atom_vars(atoms["Start"])} if "Start" in atoms else set()
        d = a.deadline
        if isinstance(d, (A.Int, A.Float)):
            ms = round(d.value * 1000) if d.value < 1e12 else limits.MAX_DEADLINE_MS + 1
            if d.value <= 0:
                self.error("E051", "the deadline must be a positive number of seconds", d.span)
            elif ms == 0:
                self.error("E051", "the deadline rounds to 0 milliseconds; deadlines count whole "
                           "milliseconds", d.span)
            elif ms > limits.MAX_DEADLINE_MS:
                self.error("E018", f"the deadline is longer than {limits.MAX_DEADLINE_MS} "
                           "milliseconds (about 49 days), the longest the bytecode holds", d.span)
            self._expr(d, scope)
        elif isinstance(d, A.Var) and not d.anonymous:
            if d.name not in start_vars:
                self.error("E051", f"the deadline `{d.name}` is not bound by the Start fact",
                           d.span)
            self._require(self._expr(d, scope), "num", d, "a deadline")
        elif isinstance(d, A.UnOp) and isinstance(d.operand, (A.Int, A.Float)):
            self.error("E051", "the deadline must be a positive number of seconds", d.span)
        else:
            self.error("E051", "the deadline must be a positive number of seconds or a variable "
                       "bound by Start", _span_of(d))
        v = a.violation
        atom = v.atom if isinstance(v, A.PersistentAtom) else v
        if not isinstance(atom, A.Atom):
            self.error("E052", "the violation of a time assertion must be an action or a fact, "
                       "such as `broadcast(A)`", _span_of(v))
            return
        pred = self._use(atom, scope, "head")
        self._stack_limit(limits.args_need(atom.args), atom.span, f"`{atom.name}(...)`")
        if not pred.is_action:
            self._derive(atom, isinstance(v, A.PersistentAtom), atom.span)
        elif isinstance(v, A.PersistentAtom):
            self.error("E044", f"`{atom.name}` is an action; `!` marks a persistent fact",
                       _span_of(v))
        for var in A.atom_vars(atom):
            if not var.anonymous and var.name not in start_vars:
                self.error("E045", f"`{var.name}` in the violation is not bound by the Start fact",
                           var.span)

    # ---------------------------------------------------------- 5. warnings

    def _remote_consumption(self):
        for b, home in self.remote_reads:
            d = _consumption_error(self.preds.get(b.atom.name), b, home)
            if d is not None:
                self.diags.append(d)

    def _program_limits(self):
        """Counts the bytecode numbers with 16 bits (E018). Conservative: a
        constant is counted once per distinct spelling and value."""
        if self.main is None:
            return
        strings = len(self.consts) + sum(1 for v in self.values if isinstance(v, tuple) and v[0] == "s") \
            + len(self.preds)
        goals = sum(1 for _, _, s in self._all(A.Fact) if s.kind == "goal")
        for what, n in (("distinct constants and literals", len(self.values) + len(self.consts) + 2),
                        ("strings (names and string literals)", strings),
                        ("predicates", len(self.preds) + 2 * len(self.remote_reads)),
                        ("goals", goals)):
            if n > limits.MAX_INDEX16:
                self.error("E018", f"the program has {n} {what}; the bytecode numbers at most "
                           f"{limits.MAX_INDEX16}", Span(self.main.file, 1, 1, 1, 1))

    def _warnings(self):
        self._program_limits()
        self._remote_consumption()
        derived: dict[str, Span] = {}
        stated: set[str] = set()
        read: set[str] = set()
        heads: list[A.Atom] = []
        for m in self.modules:
            statement_usage(m.program.statements, derived, read, stated, heads)
        ensured = {e for atom in heads for e in self._ensured_by(atom)}
        main_file = self.main.file if self.main else None
        for name, pred in self.preds.items():
            self.diags.extend(self._usage_warnings(name, pred, pred.first_use, derived, read,
                                                   stated, ensured, main_file))
        for _, m, s in self._all(A.Fact):
            if s.kind != "goal" or m.is_prelude:
                continue
            if not any(self._could_derive(s.atom, h) for h in heads):
                self.diags.append(Diagnostic("W003", f"no rule can derive a fact matching the goal "
                                             f"`{s.atom.name}`", s.atom.span))
        if self.main is not None and not self.main.statements and not any(
                d.is_error and d.span.file == self.main.file for d in self.diags):
            self.diags.append(Diagnostic("W006", "the file contains no statements",
                                         Span(self.main.file, 1, 1, 1, 1)))

    def _ensured_by(self, head: A.Atom) -> tuple[str, ...]:
        """Names of the facts whose insertion deriving `head` (an action) ensures."""
        pred = self.preds.get(head.name)
        if pred is not None and pred.is_action and pred.decl is not None:
            return tuple(e.name for e in pred.decl.ensures)
        return ()

    def _usage_warnings(self, name: str, pred: _Pred, first_use: Span | None, derived, read,
                        stated, ensured, main_file: str | None) -> list[Diagnostic]:
        """W001 (derived, never read) and W002 (read, never derived) for one
        predicate, given the program's usage: `derived` maps a name to its
        first derivation; `read`, `stated`, `ensured` hold names."""
        out = []
        if pred.is_action or pred.from_prelude:
            return out
        if (name in derived and name not in read and _in(derived[name], main_file)
                and name not in stdlib_actions()):
            out.append(Diagnostic("W001", f"`{name}` is derived but no rule, goal or "
                                  "assertion reads it", derived[name]))
        if (name in read and name not in derived and name not in stated
                and name not in ensured and first_use is not None
                and _in(first_use, main_file) and not self._sensed_by_stdlib(pred)):
            out.append(Diagnostic("W002", f"`{name}` is read but never derived: no "
                                  "initial fact, rule or action produces it", first_use))
        return out

    def _could_derive(self, goal: A.Atom, head: A.Atom) -> bool:
        if head.name == goal.name:
            return _compatible(goal.args, head.args)
        pred = self.preds.get(head.name)
        if pred is None or not pred.is_action or pred.decl is None:
            return False
        params = {p.var: k for k, p in enumerate(pred.decl.params) if p.var}
        for e in pred.decl.ensures:
            if e.name != goal.name:
                continue
            args = tuple(head.args[params[a.name]] if isinstance(a, A.Var) and a.name in params
                         and params[a.name] < len(head.args) else a for a in e.args)
            if _compatible(goal.args, args):
                return True
        return False

    # ---------------------------------------------------------- result

    def _result(self) -> CheckedProgram:
        preds: dict[str, PredicateInfo] = {}
        for name, p in self.preds.items():
            types = tuple(self.u.resolved(n) for n in p.positions)
            d = p.decl
            preds[name] = PredicateInfo(
                name=name, is_action=p.is_action, types=types,
                persistent=p.persistent_at is not None, decl=d,
                ensures=d.ensures if d else (), param_names=tuple(x.var for x in d.params) if d else (),
                doc=d.doc if d else None, from_prelude=p.from_prelude, first_use=p.first_use)
        # statements with the same variables and types share one mapping
        # (most facts: {R: robot}), so a large file costs no dict per fact
        shared: dict[tuple, dict[str, str]] = {}
        var_types: dict[Span, dict[str, str]] = {}
        for span, scope in self.var_nodes.items():
            items = tuple((name, self.u.resolved(n)) for name, n in scope.items())
            var_types[span] = shared.setdefault(items, dict(items))
        const_types = {name: self.u.resolved(n) for name, n in self.consts.items()}
        statements = [s for m in self.modules for s in m.program.statements]
        diags = sorted(_dedupe(self.diags), key=sort_key)
        return CheckedProgram(
            main=self.main, modules=tuple(self.modules), predicates=preds,
            facts=tuple(s for s in statements if isinstance(s, A.Fact) and s.kind != "goal"),
            goals=tuple(s for s in statements if isinstance(s, A.Fact) and s.kind == "goal"),
            rules=tuple(s for s in statements if isinstance(s, A.Rule)),
            assertions=tuple(s for s in statements if isinstance(s, A.Assertion)),
            var_types=var_types, const_types=const_types, references=tuple(self.refs),
            diagnostics=tuple(diags))


# ------------------------------------------------------------------ helpers

def statement_usage(statements, derived: dict, read, stated, heads: list) -> None:
    """Add what `statements` do with each predicate: `derived` (name -> its
    first derivation, kept if already there), names `read` and `stated`
    (initial facts), and the head atoms (rule heads and violations).
    `read` and `stated` need `.add`; counting multisets work too."""
    for s in statements:
        if isinstance(s, A.Fact):
            (read.add if s.kind == "goal" else stated.add)(s.atom.name)
        elif isinstance(s, A.Rule):
            for role, atom in A.rule_atoms(s):
                if role == "head":
                    heads.append(atom)
                    derived.setdefault(atom.name, atom.name_span)
                else:
                    read.add(atom.name)
        elif isinstance(s, A.Assertion):
            for arg in (s.start, s.finish):
                atom = arg.atom if isinstance(arg, A.PersistentAtom) else arg
                if isinstance(atom, A.Atom):
                    read.add(atom.name)
            atom = s.violation.atom if isinstance(s.violation, A.PersistentAtom) else s.violation
            if isinstance(atom, A.Atom):
                heads.append(atom)
                derived.setdefault(atom.name, atom.name_span)


def _consumption_error(pred: _Pred | None, b: A.BodyFact, home: A.BodyFact) -> Diagnostic | None:
    """E055 for a linear rule's body fact `b` of another robot than `home`'s."""
    if pred is None or pred.is_action or pred.persistent_at is not None:
        return None        # persistent facts are never consumed
    owner = _show_key(_robot_key(b.atom.owner) or "?_")
    return Diagnostic("E055", f"this `-o` rule would consume `{b.atom.name}` of robot {owner}, "
                      "which is not the rule's home robot; write `!" + b.atom.name + "(...)` to "
                      "read it without consuming", b.atom.span,
                      (Note(home.atom.span, "the rule's home robot owns this fact"),))


def _text(e) -> str:
    if isinstance(e, (A.Var, A.Const)):
        return e.name
    if isinstance(e, A.Int | A.Float):
        return repr(e.value)
    if isinstance(e, A.Str):
        return '"' + e.value + '"'
    if isinstance(e, A.Bool):
        return "true" if e.value else "false"
    if isinstance(e, A.BinOp):
        return f"{_text(e.left)} {e.op} {_text(e.right)}"
    if isinstance(e, A.UnOp):
        return f"{e.op}{' ' if e.op == 'not' else ''}{_text(e.operand)}"
    if isinstance(e, A.Atom):
        return f"{e.name}(…)"
    return "…"


def _origin_note(origin: Span | None, here: Span, message: str):
    if origin is None or origin == here:
        return ()
    return (Note(origin, message),)


def _decl_note(pred: _Pred):
    return (Note(pred.decl.name_span, "declared as an action here"),) if pred.decl else ()


def _span_of(x) -> Span:
    return x.span


def _robot_key(e) -> str | None:
    if isinstance(e, A.Var) and not e.anonymous:
        return "V" + e.name
    if isinstance(e, A.Const):
        return "C" + e.name
    return None


def _show_key(key: str) -> str:
    return f"`{key[1:]}`"


def _comprehensions(items):
    for item in items:
        if isinstance(item, A.Comprehension):
            yield item
            yield from _comprehensions(item.head)


def _rule_vars(r: A.Rule):
    for item in r.body:
        yield from _item_vars(item)
    yield from _head_vars(r.head)


def _item_vars(item):
    if isinstance(item, A.BodyFact):
        yield from (v for v in A.atom_vars(item.atom) if not v.anonymous)
    elif isinstance(item, A.Guard):
        yield from (v for v in A.expr_vars(item.expr) if not v.anonymous)


def _head_vars(items):
    for item in items:
        if isinstance(item, A.HeadFact):
            yield from (v for v in A.atom_vars(item.atom) if not v.anonymous)
        else:
            yield from item.vars
            for b in item.body:
                yield from _item_vars(b)
            yield from _head_vars(item.head)


def _literal_key(e):
    if isinstance(e, A.Const):
        return ("c", e.name)
    if isinstance(e, (A.Int, A.Float, A.Str, A.Bool)):
        return ("l", e.value)
    return None


def _compatible(goal_args, head_args) -> bool:
    if len(goal_args) != len(head_args):
        return False
    for g, h in zip(goal_args, head_args):
        kg, kh = _literal_key(g), _literal_key(h)
        if kg is not None and kh is not None and kg != kh:
            return False
    return True


def _in(span: Span, file: str | None) -> bool:
    return file is not None and span.file == file


def _dedupe(diags):
    seen = set()
    for d in diags:
        key = (d.code, d.span, d.message)
        if key not in seen:
            seen.add(key)
            yield d
