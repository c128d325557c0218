"""Lowering: the checked ensemble program becomes the node program (ir.Program).

Decisions (docs/lowering.md shows them with disassembly):

* Initial facts and goals: a variable owner means every robot (owner None),
  a robot constant that robot only.
* A rule's home is the owner of its first body fact. A head fact or action
  whose owner is not the home becomes a SEND to its owner.
* Localization (Meld style). Body facts owned by another robot V, reachable
  from the home H through a link fact (a body fact with H as owner and V as
  an argument, or V as owner and H as an argument), are matched at V by a
  generated *relay* rule that ships a persistent copy of what they bind,
  `ship(H, vars...)`, to H; the user rule then matches that copy locally in
  their place. A link owned by H is unknown at V, so a generated
  *reverse-link* rule at H first sends V a copy of it (`edge~1(V, H, V)`);
  the runtime's `neighbor` is symmetric and needs none. Remote facts are
  only read (the checker forbids consuming them, E055). Guards stay at H.
* Goal analysis: a rule's `goals` are the goals its head may derive at its
  home robot, directly or through an action's `ensures`, matching argument
  by argument where both sides are constants.
* Time assertions: deadline in seconds -> milliseconds (rounded to nearest).

Only `lower(checked)` is public; it raises `LoweringError` (E113/E114)
for programs the format cannot express.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from rmr.codegen import format as fmt
from rmr.codegen import ir
from rmr.diagnostics import Diagnostic
from rmr.parser import ast as A
from rmr.parser.ast import Span
from rmr.typecheck.program import CheckedProgram

SYMMETRIC_LINKS = ("neighbor",)      # runtime links known at both ends


class LoweringError(Exception):
    def __init__(self, diagnostic: Diagnostic):
        super().__init__(diagnostic.message)
        self.diagnostic = diagnostic


def _error(code: str, message: str, span: Span):
    raise LoweringError(Diagnostic(code, message, span))


_ARITH = {"+": "ADD", "-": "SUB", "*": "MUL", "/": "DIV", "%": "MOD"}
_CMP = {"<": "LT", "<=": "LE", ">": "GT", ">=": "GE"}


# ---------------------------------------------------------------- program-wide tables

class _Tables:
    def __init__(self, checked: CheckedProgram):
        self.checked = checked
        self.strings: list[str] = []
        self.string_ids: dict[str, int] = {}
        self.constants: list[ir.Constant] = []
        self.constant_ids: dict[ir.Constant, int] = {}
        self.preds: list[ir.Predicate] = []
        self.pred_names: list[str] = []
        self.pred_ids: dict[str, int] = {}
        for name, info in checked.predicates.items():
            iface = self.string(name) if (info.is_action or info.from_prelude) else None
            self.add_pred(name, info.types, info.persistent and not info.is_action,
                          info.is_action, False, iface)

    def string(self, s: str) -> int:
        if s not in self.string_ids:
            self.string_ids[s] = len(self.strings)
            self.strings.append(s)
        return self.string_ids[s]

    def const(self, c: ir.Constant) -> int:
        if c not in self.constant_ids:
            self.constant_ids[c] = len(self.constants)
            self.constants.append(c)
        return self.constant_ids[c]

    def add_pred(self, name, types, persistent, is_action, generated, iface=None) -> int:
        pid = len(self.preds)
        if len(types) > fmt.MAX_ARITY:
            _error("E113", f"`{name}` has {len(types)} arguments, the bytecode allows {fmt.MAX_ARITY}",
                   self.checked.predicates[name].first_use or A.NO_SPAN)
        self.preds.append(ir.Predicate(pid, tuple(types), persistent, is_action, generated, iface))
        self.pred_names.append(name)
        self.pred_ids[name] = pid
        return pid

    def literal(self, e: A.Expr, want: str | None) -> int | None:
        """Constant id of a literal or constant term (typed by context), else None."""
        if isinstance(e, A.Const):
            t = self.checked.const_types.get(e.name, want or "atom")
            return self.const(ir.Constant(t, self.string(e.name)))
        if isinstance(e, A.UnOp) and e.op == "-" and isinstance(e.operand, (A.Int, A.Float)):
            v = -e.operand.value
        elif isinstance(e, (A.Int, A.Float, A.Bool, A.Str)):
            v = e.value
        else:
            return None
        if isinstance(e, A.Str) or isinstance(v, str):
            return self.const(ir.Constant("string", self.string(v)))
        if isinstance(v, bool):
            return self.const(ir.Constant.of_bool(v))
        if want == "float" or isinstance(v, float):
            return self.const(ir.Constant.of_float(float(v)))
        if not -2**31 <= v < 2**31:
            _error("E113", f"integer {v} does not fit in 32 bits", e.span)
        return self.const(ir.Constant.of_int(int(v)))


# ---------------------------------------------------------------- one rule's registers and code

class _Scope:
    """Registers of one rule or assertion. Invariant: a name maps to one
    register at a time; comprehension variables get fresh registers."""

    def __init__(self, tables: _Tables, var_types: dict[str, str], span: Span):
        self.t = tables
        self.var_types = var_types
        self.span = span
        self.regs: dict[str, int] = {}
        self.reg_types: list[str] = []
        self.reg_names: list[str] = []
        self.bound: set[int] = set()

    def new_reg(self, name: str, type_: str) -> int:
        r = len(self.reg_types)
        if r >= fmt.MAX_REGS:
            _error("E113", f"the rule needs more than {fmt.MAX_REGS} registers", self.span)
        self.regs[name] = r
        self.reg_types.append(type_)
        self.reg_names.append(name)
        return r

    def reg(self, name: str, type_: str | None = None) -> int:
        if name not in self.regs:
            self.new_reg(name, self.var_types.get(name) or type_ or "atom")
        return self.regs[name]

    # patterns ------------------------------------------------------------

    def pattern(self, e: A.Expr, type_: str) -> ir.Pattern:
        if isinstance(e, A.Var):
            if e.anonymous:
                return ir.Wild()
            r = self.reg(e.name, type_)
            if r in self.bound:
                return ir.Eq(r)
            self.bound.add(r)
            return ir.Bind(r)
        k = self.t.literal(e, type_)
        if k is None:
            _error("E113", "a body pattern argument must be a variable or a constant", e.span)
        return ir.Lit(k)

    def match(self, atom: A.Atom, consume: bool) -> ir.Match:
        pid = self.t.pred_ids[atom.name]
        types = self.t.preds[pid].types
        return ir.Match(pid, consume, tuple(self.pattern(a, t) for a, t in zip(atom.args, types)))

    # expressions ---------------------------------------------------------

    def type_of(self, e: A.Expr) -> str:
        if isinstance(e, A.Var):
            return self.var_types.get(e.name) or (self.reg_types[self.regs[e.name]] if e.name in self.regs else "int")
        if isinstance(e, A.Const):
            return self.t.checked.const_types.get(e.name, "atom")
        if isinstance(e, A.Int):
            return "int"
        if isinstance(e, A.Float):
            return "float"
        if isinstance(e, A.Bool):
            return "bool"
        if isinstance(e, A.Str):
            return "string"
        if isinstance(e, A.UnOp):
            return "bool" if e.op == "not" else self.type_of(e.operand)
        if e.op in _ARITH:
            lt, rt = self.type_of(e.left), self.type_of(e.right)
            return "float" if "float" in (lt, rt) else lt
        return "bool"

    def code(self, e: A.Expr, want: str | None = None) -> list[ir.Instr]:
        if isinstance(e, A.Var):
            return [ir.Instr("PUSH_VAR", self.regs[e.name])]
        k = self.t.literal(e, want)
        if k is not None:
            return [ir.Instr("PUSH_CONST", k)]
        if isinstance(e, A.UnOp):
            if e.op == "not":
                return self.code(e.operand, "bool") + [ir.Instr("NOT")]
            t = self.type_of(e)
            return self.code(e.operand, t) + [ir.Instr("NEG_F" if t == "float" else "NEG_I")]
        if e.op in ("and", "or"):
            return self.code(e.left, "bool") + self.code(e.right, "bool") + [ir.Instr(e.op.upper())]
        lt, rt = self.type_of(e.left), self.type_of(e.right)
        t = "float" if "float" in (lt, rt) else lt
        operands = self.code(e.left, t) + self.code(e.right, t)
        suffix = "_F" if t == "float" else "_I"
        if e.op in _ARITH:
            return operands + [ir.Instr(_ARITH[e.op] + suffix)]
        if e.op in _CMP:
            return operands + [ir.Instr(_CMP[e.op] + suffix)]
        if e.op in ("=", "!="):
            name = "EQ" if e.op == "=" else "NE"
            return operands + [ir.Instr(name + ("_F" if t == "float" else ""))]
        _error("E113", f"operator `{e.op}` cannot be compiled", e.span)

    def expr_vars(self, e: A.Expr) -> set[str]:
        return {v.name for v in A.expr_vars(e) if not v.anonymous}

    # bodies --------------------------------------------------------------

    def body(self, items, linear: bool, fact_of=None) -> list[ir.BodyItem]:
        """Lower a body in source order. A guard runs where it is written, or
        later, once what it reads is bound (it may be written before the fact
        that binds it); never earlier, so a guard that could fail at run time
        (division by zero) is evaluated exactly when the source says.
        `fact_of(item)` may replace a fact item by a prepared Match or drop it."""
        facts_bind = {v.name for b in items if isinstance(b, A.BodyFact)
                      for v in A.atom_vars(b.atom) if not v.anonymous}
        plan: dict[int, tuple[str | None, set[str]]] = {}
        targets: set[str] = set()
        for g in (b for b in items if isinstance(b, A.Guard)):
            e = g.expr
            target = None
            if isinstance(e, A.BinOp) and e.op == "=":
                for side, other in ((e.left, e.right), (e.right, e.left)):
                    if isinstance(side, A.Var) and not side.anonymous and side.name not in facts_bind \
                            and side.name not in self.regs and side.name not in targets:
                        target, e = side.name, other
                        targets.add(target)
                        break
            plan[id(g)] = (target, self.expr_vars(e))
        pending: list[A.Guard] = []
        out: list[ir.BodyItem] = []

        def flush():
            progress = True
            while progress:
                progress = False
                bound = {n for n, r in self.regs.items() if r in self.bound}
                for g in list(pending):
                    target, needs = plan[id(g)]
                    if needs <= bound:
                        pending.remove(g)
                        out.append(self.guard(g, target))
                        progress = True
                        break

        for item in items:
            if isinstance(item, A.Guard):
                pending.append(item)
            elif fact_of is not None:
                m = fact_of(item)
                if m is not None:
                    out.append(m)
            else:
                p = self.t.preds[self.t.pred_ids[item.atom.name]]
                out.append(self.match(item.atom, linear and not item.persistent and not p.persistent))
            flush()
        if pending:
            _error("E113", "this guard reads a variable no body fact binds", pending[0].span)
        return out

    def guard(self, g: A.Guard, target: str | None) -> ir.Guard:
        if target is None:
            return ir.Guard(tuple(self.code(g.expr, "bool")))
        e = g.expr
        value = e.right if isinstance(e.left, A.Var) and e.left.name == target else e.left
        t = self.var_types.get(target) or self.type_of(value)
        code = self.code(value, t)
        r = self.reg(target, t)
        self.bound.add(r)
        return ir.Guard(tuple(code), r)


# ---------------------------------------------------------------- goal analysis

@dataclass
class _Derived:
    """A fact a head derives at the home robot: per argument a constant id or None."""
    pred: int
    args: tuple[int | None, ...]


def _const_of(code: tuple[ir.Instr, ...]) -> int | None:
    return code[0].arg if len(code) == 1 and code[0].op == "PUSH_CONST" else None


# ---------------------------------------------------------------- the lowering

class _Lowering:
    def __init__(self, checked: CheckedProgram):
        self.c = checked
        self.t = _Tables(checked)
        self.files: list[str] = []
        self.file_ids: dict[str, int] = {}
        self.shown: dict[str, str] = {}
        self.texts = {m.path: m.program.text for m in checked.modules}
        self.texts.update({m.program.file: m.program.text for m in checked.modules})
        self.goals: list[ir.Goal] = []
        self.user_rules: list[tuple[ir.Rule, ir.RuleDebug]] = []
        self.extra_rules: list[tuple[ir.Rule, ir.RuleDebug]] = []
        self.reverse_links: dict[tuple[int, int], int] = {}     # (link pred, position) -> rev pred

    # debug helpers -------------------------------------------------------

    def file_id(self, path: str) -> int:
        shown = self.shown.get(path)
        if shown is None:
            shown = self.shown[path] = _shown_path(path)
        if shown not in self.file_ids:
            self.file_ids[shown] = len(self.files)
            self.files.append(shown)
        return self.file_ids[shown]

    def src(self, span: Span) -> ir.SrcSpan:
        return ir.SrcSpan(self.file_id(span.file), span.line, span.col, span.end_line, span.end_col)

    def text(self, span: Span) -> str:
        t = self.texts.get(span.file, "")
        return " ".join(t[span.start:span.end].split()) if t and span.end > span.start else ""

    # ---------------------------------------------------------------------

    def run(self) -> ir.Program:
        c, t = self.c, self.t
        facts, fact_spans = [], []
        for f in c.facts:
            facts.append(self.ground(f, ir.InitialFact, None))
            fact_spans.append(self.src(f.span))
        goal_spans = []
        for g in c.goals:
            self.goals.append(self.ground(g, ir.Goal, len(self.goals)))
            goal_spans.append(self.src(g.span))
        for si, r in enumerate(c.rules):
            self.rule(si, r)
        assertions, assert_debug = [], []
        for ai, a in enumerate(c.assertions):
            ir_a, dbg = self.assertion(ai, a)
            assertions.append(ir_a)
            assert_debug.append(dbg)
        all_rules = self.user_rules + self.extra_rules
        rules = tuple(r for r, _ in all_rules)
        actions = tuple(ir.Action(p.id, self.ensures(p.id)) for p in t.preds if p.is_action)
        debug = ir.Debug(tuple(self.files), tuple(t.pred_names), tuple(d for _, d in all_rules),
                         tuple(assert_debug), tuple(goal_spans), tuple(fact_spans))
        return ir.Program(tuple(t.preds), rules, tuple(t.constants), tuple(t.strings), actions,
                          tuple(self.goals), tuple(assertions), tuple(facts), debug)

    def ground(self, f: A.Fact, cls, gid):
        pid = self.t.pred_ids[f.atom.name]
        types = self.t.preds[pid].types
        owner = f.atom.args[0]
        own = None if isinstance(owner, A.Var) else self.t.literal(owner, "robot")
        args = []
        for a, ty in zip(f.atom.args[1:], types[1:]):
            k = self.t.literal(a, ty)
            if k is None:
                _error("E113", "an initial fact or goal argument must be a constant", a.span)
            args.append(k)
        return cls(gid, pid, own, tuple(args)) if gid is not None else cls(pid, own, tuple(args))

    def ensures(self, pid: int) -> tuple[ir.Ensure, ...]:
        info = self.c.predicates[self.t.pred_names[pid]]
        params = {name: k for k, name in enumerate(info.param_names) if name}
        out = []
        for e in info.ensures:
            fp = self.t.pred_ids.get(e.name)
            if fp is None:
                continue
            sources = []
            for a, ty in zip(e.args, self.t.preds[fp].types):
                if isinstance(a, A.Var):
                    sources.append(params.get(a.name))
                else:
                    k = self.t.literal(a, ty)
                    if k is not None and k >= fmt.ENSURE_CONST:
                        raise LoweringError(Diagnostic("E113", "too many constants: an `ensures` "
                                                       "constant needs an id below 32768", a.span))
                    sources.append(None if k is None else fmt.ENSURE_CONST | k)
            if None not in sources:            # the checker reported anything else (E033)
                out.append(ir.Ensure(fp, tuple(sources)))
        return tuple(out)

    # rules ---------------------------------------------------------------

    def rule(self, si: int, r: A.Rule) -> None:
        var_types = dict(self.c.var_types.get(r.span, {}))
        facts = [b for b in r.body if isinstance(b, A.BodyFact)]
        home_key = _key(facts[0].atom.args[0])
        groups: dict[str, list[A.BodyFact]] = {}
        for b in facts:
            k = _key(b.atom.args[0])
            if k != home_key:
                groups.setdefault(k, []).append(b)
        ships: dict[str, tuple[int, list[str]]] = {}     # remote key -> (ship pred, shipped vars)
        for rk, group in groups.items():
            ships[rk] = self.relay(si, r, home_key, rk, group, facts, var_types)

        scope = _Scope(self.t, var_types, r.span)
        done_groups: set[str] = set()

        def fact_of(b: A.BodyFact):
            k = _key(b.atom.args[0])
            if k == home_key:
                p = self.t.preds[self.t.pred_ids[b.atom.name]]
                return scope.match(b.atom, r.linear and not b.persistent and not p.persistent)
            if k in done_groups:
                return None
            done_groups.add(k)
            pid, shipped = ships[k]
            pats = [scope.pattern(facts[0].atom.args[0], "robot")]
            pats += [scope.pattern(A.Var(n, b.span), var_types.get(n, "atom")) for n in shipped]
            return ir.Match(pid, False, tuple(pats))

        body = scope.body(r.body, r.linear, fact_of)
        home_pat = next(m for m in body if isinstance(m, ir.Match)).args[0]
        home = home_pat.reg if isinstance(home_pat, (ir.Bind, ir.Eq)) else None
        home_const = self.t.literal(facts[0].atom.args[0], "robot") if home is None else None
        derived: list[_Derived] = []
        head = self.head(scope, r.head, r.linear, home, home_const, derived)
        rule = ir.Rule(si, home, r.linear, tuple(scope.reg_types), tuple(body), tuple(head),
                       self.goals_of(derived), False, si)
        dbg = ir.RuleDebug(f"rule {si}", self.src(r.span), self.text(r.span), tuple(scope.reg_names))
        self.user_rules.append((rule, dbg))

    def _link_in_group(self, home_key, group):
        """Facts of a remote robot's group that name the home robot (links it owns)."""
        return [b for b in group if any(_key(a) == home_key for a in b.atom.args[1:])]

    def relay(self, si, r: A.Rule, home_key: str, rk: str, group, facts, var_types):
        """Generate the relay rule at remote robot `rk`; returns (ship pred, shipped var names)."""
        home_atom = facts[0].atom
        own_link = self._link_in_group(home_key, group)
        home_links = [b for b in facts if _key(b.atom.args[0]) == home_key
                      and any(_key(a) == rk for a in b.atom.args[1:])]
        if not own_link and not home_links:
            _error("E114", f"`{group[0].atom.name}` belongs to robot {rk[1:]}, which this rule "
                   f"reaches only through another robot; the compiler ships facts along one "
                   f"link only: add a link fact between {home_key[1:]} and {rk[1:]}", group[0].atom.span)
        scope = _Scope(self.t, var_types, r.span)
        body: list[ir.BodyItem] = []
        if not own_link:
            link = home_links[0]
            pos = next(i for i, a in enumerate(link.atom.args) if i > 0 and _key(a) == rk)
            lp = self.t.pred_ids[link.atom.name]
            if link.atom.name in SYMMETRIC_LINKS:
                sym = A.Atom(link.atom.name, (link.atom.args[pos], link.atom.args[0]), link.atom.span,
                             link.atom.name_span)
                body.append(scope.match(sym, False))
            else:
                rev = self.reverse_link(si, lp, pos)
                pats = [scope.pattern(link.atom.args[pos], "robot")]
                pats += [scope.pattern(a, t) for a, t in zip(link.atom.args, self.t.preds[lp].types)]
                body.append(ir.Match(rev, False, tuple(pats)))
        for b in group:
            body.append(scope.match(b.atom, False))
        shipped: list[str] = []
        home_name = home_atom.args[0].name if isinstance(home_atom.args[0], A.Var) else None
        for n in scope.reg_names:
            if n != home_name and n not in shipped:
                shipped.append(n)
        types = ("robot",) + tuple(scope.reg_types[scope.regs[n]] for n in shipped)
        name = "_".join(dict.fromkeys(b.atom.name for b in group)) + f"@rule{si}"
        if name in self.t.pred_ids:
            name = f"{name}.{rk[1:]}"
        ship = self.t.add_pred(name, types, True, False, True)
        code: list[ir.Instr] = list(scope.code(home_atom.args[0], "robot")) if home_name is None \
            else [ir.Instr("PUSH_VAR", scope.regs[home_name])]
        for n in shipped:
            code.append(ir.Instr("PUSH_VAR", scope.regs[n]))
        home_pat = body[0].args[0]
        home_reg = home_pat.reg if isinstance(home_pat, (ir.Bind, ir.Eq)) else None
        rid = len(self.c.rules) + len(self.extra_rules)
        rule = ir.Rule(rid, home_reg, False, tuple(scope.reg_types), tuple(body),
                       (ir.Emit("SEND", ship, tuple(code)),), (), True, si)
        dbg = ir.RuleDebug(f"relay of rule {si} at {rk[1:]}", self.src(r.span), self.text(r.span),
                           tuple(scope.reg_names))
        self.extra_rules.append((rule, dbg))
        return ship, shipped

    def reverse_link(self, si: int, lp: int, pos: int) -> int:
        """The generated predicate `L~pos(V, args of L)` held at V, and the rule
        at L's owner that sends it; one per link predicate and position."""
        if (lp, pos) in self.reverse_links:
            return self.reverse_links[(lp, pos)]
        types = self.t.preds[lp].types
        name = f"{self.t.pred_names[lp]}~{pos}"
        rev = self.t.add_pred(name, ("robot",) + types, True, False, True)
        self.reverse_links[(lp, pos)] = rev
        regs = tuple(range(len(types)))
        body = (ir.Match(lp, False, tuple(ir.Bind(i) for i in regs)),)
        code = (ir.Instr("PUSH_VAR", pos),) + tuple(ir.Instr("PUSH_VAR", i) for i in regs)
        rid = len(self.c.rules) + len(self.extra_rules)
        rule = ir.Rule(rid, 0, False, types, body, (ir.Emit("SEND", rev, code),), (), True, si)
        span = self.c.rules[si].span
        dbg = ir.RuleDebug(f"reverse link {self.t.pred_names[lp]} for rule {si}", self.src(span),
                           self.text(span), tuple(f"X{i}" for i in regs))
        self.extra_rules.append((rule, dbg))
        return rev

    # heads ---------------------------------------------------------------

    def head(self, scope: _Scope, items, linear: bool, home, home_const, derived) -> list[ir.HeadItem]:
        out: list[ir.HeadItem] = []
        for item in items:
            if isinstance(item, A.HeadFact):
                out.append(self.emit(scope, item.atom, home, home_const, derived))
            else:
                for b in item.body:
                    if isinstance(b, A.BodyFact) and not self._is_home(scope, b.atom.args[0], home, home_const):
                        _error("E114", f"`{b.atom.name}` in this comprehension belongs to another robot; "
                               "a comprehension matches only facts of the rule's home robot (match the "
                               "remote fact in the rule body, where it is shipped along the link)",
                               b.atom.span)
                saved_regs, saved_bound = dict(scope.regs), set(scope.bound)
                for v in item.vars:
                    scope.regs.pop(v.name, None)
                for v in item.vars:
                    scope.new_reg(v.name, scope.var_types.get(v.name, "robot"))
                body = scope.body(item.body, linear)
                head = self.head(scope, item.head, linear, home, home_const, derived)
                out.append(ir.Comprehension(tuple(body), tuple(head)))
                scope.regs, scope.bound = saved_regs, saved_bound
        return out

    def _is_home(self, scope: _Scope, owner: A.Expr, home, home_const) -> bool:
        if isinstance(owner, A.Var):
            return home is not None and scope.regs.get(owner.name) == home
        return home_const is not None and self.t.literal(owner, "robot") == home_const

    def emit(self, scope: _Scope, atom: A.Atom, home, home_const, derived) -> ir.Emit:
        pid = self.t.pred_ids[atom.name]
        p = self.t.preds[pid]
        codes = [tuple(scope.code(a, t)) for a, t in zip(atom.args, p.types)]
        owner = codes[0]
        local = (home is not None and owner == (ir.Instr("PUSH_VAR", home),)) or \
                (home_const is not None and owner == (ir.Instr("PUSH_CONST", home_const),))
        kind = ("ACTION" if p.is_action else "FACT") if local else "SEND"
        if local:
            args = tuple(_const_of(c) for c in codes)
            derived.append(_Derived(pid, args))
            for e in (self.ensures(pid) if p.is_action else ()):
                derived.append(_Derived(e.pred, tuple(
                    k & ~fmt.ENSURE_CONST if k & fmt.ENSURE_CONST else args[k] for k in e.params)))
        return ir.Emit(kind, pid, tuple(i for c in codes for i in c))

    def goals_of(self, derived: list[_Derived]) -> tuple[int, ...]:
        out = []
        for g in self.goals:
            for d in derived:
                if d.pred != g.pred:
                    continue
                if g.owner is not None and d.args[0] is not None and d.args[0] != g.owner:
                    continue
                if all(da is None or da == ga for da, ga in zip(d.args[1:], g.args)):
                    out.append(g.id)
                    break
        return tuple(out)

    # assertions ----------------------------------------------------------

    def assertion(self, ai: int, a: A.Assertion):
        var_types = dict(self.c.var_types.get(a.span, {}))
        scope = _Scope(self.t, var_types, a.span)

        def atom_of(x):
            return x.atom if isinstance(x, A.PersistentAtom) else x

        start = scope.match(atom_of(a.start), False)
        finish = scope.match(atom_of(a.finish), False)
        d = a.deadline
        dreg, dms = None, 0
        if isinstance(d, A.Var):
            dreg = scope.regs[d.name]
        else:
            seconds = d.value if isinstance(d, (A.Int, A.Float)) else 0
            dms = int(round(seconds * 1000))
            if not 0 < dms <= 0xFFFFFFFF:
                _error("E113", "the deadline does not fit in 32-bit milliseconds", _span(d))
        finish_bound = scope.bound
        scope.bound = {r for r in finish_bound if _binds(start, r)}
        home_pat = start.args[0]
        home = home_pat.reg if isinstance(home_pat, ir.Bind) else None
        home_const = home_pat.const if isinstance(home_pat, ir.Lit) else None
        violation = (self.emit(scope, atom_of(a.violation), home, home_const, []),)
        dbg = ir.RuleDebug(f"assertion {ai}", self.src(a.span), self.text(a.span), tuple(scope.reg_names))
        return ir.Assertion(ai, tuple(scope.reg_types), start, finish, dms, dreg, violation), dbg


def _binds(m: ir.Match, r: int) -> bool:
    return any(isinstance(p, ir.Bind) and p.reg == r for p in m.args)


def _span(x) -> Span:
    return getattr(x, "span", A.NO_SPAN)


def _key(e) -> str | None:
    if isinstance(e, A.Var) and not e.anonymous:
        return "V" + e.name
    if isinstance(e, A.Const):
        return "C" + e.name
    return None


def _shown_path(path: str) -> str:
    """Stdlib paths print as <stdlib>/name so bytes do not depend on the checkout."""
    from rmr.source import stdlib_dir
    try:
        std = os.path.realpath(stdlib_dir())
        real = os.path.realpath(path)
        if os.path.dirname(real) == std:
            return "<stdlib>/" + os.path.basename(real)
    except (OSError, ValueError):
        pass
    return path


def lower(checked: CheckedProgram) -> ir.Program:
    """The node program of a checked program without errors."""
    return _Lowering(checked).run()
