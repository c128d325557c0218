"""A hypothesis strategy for valid node IR programs, built directly (not by
lowering), so that every opcode, pattern and table shape is exercised."""

from __future__ import annotations

from hypothesis import strategies as st

from rmr.codegen import format as fmt
from rmr.codegen import ir

VALUE_TYPES = ("robot", "int", "float", "bool", "atom", "area", "string")
NAMES = st.text(st.characters(codec="utf-8", exclude_characters="\0", exclude_categories=("Cs",)),
                min_size=0, max_size=6)


class _Pool:
    def __init__(self, draw):
        self.strings = list(dict.fromkeys(["r1", "zone", "a", "hi"] + draw(st.lists(NAMES, max_size=4))))
        self.constants = [
            ir.Constant("robot", 0), ir.Constant("area", 1), ir.Constant("atom", 2),
            ir.Constant("string", 3), ir.Constant.of_bool(draw(st.booleans())),
            ir.Constant.of_int(draw(st.integers(-2**31, 2**31 - 1))),
            ir.Constant.of_float(draw(st.floats(width=32, allow_nan=False, allow_infinity=False))),
        ]
        for _ in range(draw(st.integers(0, 4))):
            t = draw(st.sampled_from(VALUE_TYPES))
            if t in ir.NAMED_TYPES:
                c = ir.Constant(t, draw(st.integers(0, len(self.strings) - 1)))
            elif t == "int":
                c = ir.Constant.of_int(draw(st.integers(-2**31, 2**31 - 1)))
            elif t == "float":
                c = ir.Constant("float", draw(st.integers(0, 2**32 - 1).filter(  # any finite bits
                    lambda w: w & fmt.F32_EXP_MASK != fmt.F32_EXP_MASK)))           # (NaN, Inf: E116)
            else:
                c = ir.Constant.of_bool(draw(st.booleans()))
            self.constants.append(c)

    def of_type(self, draw, t: str) -> int:
        return draw(st.sampled_from([k for k, c in enumerate(self.constants) if c.type == t]))


class _Regs:
    def __init__(self):
        self.types: list[str] = []
        self.bound: set[int] = set()

    def fresh(self, t: str) -> int:
        self.types.append(t)
        self.bound.add(len(self.types) - 1)
        return len(self.types) - 1

    def bound_of(self, t: str) -> list[int]:
        return [r for r in sorted(self.bound) if self.types[r] == t]


_INT_BIN = ("ADD_I", "SUB_I", "MUL_I", "DIV_I", "MOD_I")
_FLOAT_BIN = ("ADD_F", "SUB_F", "MUL_F", "DIV_F", "MOD_F")
_INT_CMP = ("LT_I", "LE_I", "GT_I", "GE_I")
_FLOAT_CMP = ("EQ_F", "NE_F", "LT_F", "LE_F", "GT_F", "GE_F")


def expr(draw, pool: _Pool, regs: _Regs, t: str, depth: int = 0) -> list[ir.Instr]:
    leaf = depth >= 3 or draw(st.booleans())
    if leaf or t not in ("int", "float", "bool"):
        choices = regs.bound_of(t)
        if choices and draw(st.booleans()):
            return [ir.Instr("PUSH_VAR", draw(st.sampled_from(choices)))]
        return [ir.Instr("PUSH_CONST", pool.of_type(draw, t))]
    if t == "int":
        if draw(st.integers(0, 4)) == 0:
            return expr(draw, pool, regs, "int", depth + 1) + [ir.Instr("NEG_I")]
        return (expr(draw, pool, regs, "int", depth + 1) + expr(draw, pool, regs, "int", depth + 1)
                + [ir.Instr(draw(st.sampled_from(_INT_BIN)))])
    if t == "float":
        if draw(st.integers(0, 4)) == 0:
            return expr(draw, pool, regs, "float", depth + 1) + [ir.Instr("NEG_F")]
        return (expr(draw, pool, regs, "float", depth + 1) + expr(draw, pool, regs, "float", depth + 1)
                + [ir.Instr(draw(st.sampled_from(_FLOAT_BIN)))])
    k = draw(st.integers(0, 5))
    if k == 0:
        return expr(draw, pool, regs, "bool", depth + 1) + [ir.Instr("NOT")]
    if k == 1:
        return (expr(draw, pool, regs, "bool", depth + 1) + expr(draw, pool, regs, "bool", depth + 1)
                + [ir.Instr(draw(st.sampled_from(("AND", "OR"))))])
    if k == 2:
        return (expr(draw, pool, regs, "int", depth + 1) + expr(draw, pool, regs, "int", depth + 1)
                + [ir.Instr(draw(st.sampled_from(_INT_CMP)))])
    if k == 3:
        return (expr(draw, pool, regs, "float", depth + 1) + expr(draw, pool, regs, "float", depth + 1)
                + [ir.Instr(draw(st.sampled_from(_FLOAT_CMP)))])
    u = draw(st.sampled_from(("robot", "int", "bool", "atom", "area", "string")))
    return (expr(draw, pool, regs, u, depth + 1) + expr(draw, pool, regs, u, depth + 1)
            + [ir.Instr(draw(st.sampled_from(("EQ", "NE"))))])


def match(draw, pool, regs, preds, consume_ok: bool) -> ir.Match:
    p = draw(st.sampled_from([p for p in preds if not p.is_action]))
    args = []
    for t in p.types:
        k = draw(st.integers(0, 3))
        bound = regs.bound_of(t)
        if k == 0 and bound:
            args.append(ir.Eq(draw(st.sampled_from(bound))))
        elif k == 1:
            args.append(ir.Lit(pool.of_type(draw, t)))
        elif k == 2:
            args.append(ir.Wild())
        else:
            args.append(ir.Bind(regs.fresh(t)))
    consume = consume_ok and not p.persistent and draw(st.booleans())
    return ir.Match(p.id, consume, tuple(args))


def body(draw, pool, regs, preds, linear: bool, first: bool) -> list:
    items = []
    if first:                       # the home robot: a Bind of the owner
        p = draw(st.sampled_from([p for p in preds if not p.is_action]))
        items.append(ir.Match(p.id, linear and not p.persistent and draw(st.booleans()),
                              (ir.Bind(regs.fresh("robot")),) + tuple(ir.Wild() for _ in p.types[1:])))
    for _ in range(draw(st.integers(0 if first else 1, 2))):
        items.append(match(draw, pool, regs, preds, linear))
    for _ in range(draw(st.integers(0, 2))):
        if draw(st.booleans()):
            items.append(ir.Guard(tuple(expr(draw, pool, regs, "bool"))))
        else:
            t = draw(st.sampled_from(("int", "float", "bool")))
            code = tuple(expr(draw, pool, regs, t))
            items.append(ir.Guard(code, regs.fresh(t)))
    return items


def emit(draw, pool, regs, preds, kinds=("FACT", "SEND", "ACTION")) -> ir.Emit:
    kind = draw(st.sampled_from(kinds))
    choices = [p for p in preds if (kind == "ACTION") == p.is_action or kind == "SEND"]
    if not choices:
        kind, choices = "FACT", [p for p in preds if not p.is_action]
    p = draw(st.sampled_from(choices))
    code = [i for t in p.types for i in expr(draw, pool, regs, t)]
    return ir.Emit(kind, p.id, tuple(code))


def head(draw, pool, regs, preds, linear: bool, depth: int = 0) -> list:
    items = []
    for _ in range(draw(st.integers(1, 3))):
        if depth < 2 and draw(st.integers(0, 3)) == 0:
            saved = set(regs.bound)
            b = body(draw, pool, regs, preds, linear, first=False)
            h = head(draw, pool, regs, preds, linear, depth + 1)
            regs.bound = saved
            items.append(ir.Comprehension(tuple(b), tuple(h)))
        else:
            items.append(emit(draw, pool, regs, preds))
    return items


@st.composite
def ir_programs(draw) -> ir.Program:
    pool = _Pool(draw)
    preds = []
    for i in range(draw(st.integers(1, 6))):
        types = ("robot",) + tuple(draw(st.lists(st.sampled_from(VALUE_TYPES), max_size=4)))
        is_action = i > 0 and draw(st.integers(0, 3)) == 0
        persistent = not is_action and draw(st.booleans())
        iface = draw(st.one_of(st.none(), st.integers(0, len(pool.strings) - 1)))
        preds.append(ir.Predicate(i, types, persistent, is_action, draw(st.booleans()), iface))
    if all(p.is_action for p in preds):
        preds[0] = ir.Predicate(0, preds[0].types, False, False)

    rules = []
    for rid in range(draw(st.integers(0, 4))):
        regs = _Regs()
        linear = draw(st.booleans())
        b = body(draw, pool, regs, preds, linear, first=True)
        h = head(draw, pool, regs, preds, linear)
        rules.append(ir.Rule(rid, 0, linear, tuple(regs.types), tuple(b), tuple(h), (),
                             draw(st.booleans()), draw(st.integers(0, 0xFFFF))))

    facts_preds = [p for p in preds if not p.is_action]

    def ground(cls, i=None):
        p = draw(st.sampled_from(facts_preds))
        owner = draw(st.one_of(st.none(), st.just(pool.of_type(draw, "robot"))))
        args = tuple(pool.of_type(draw, t) for t in p.types[1:])
        return cls(p.id, owner, args) if i is None else cls(i, p.id, owner, args)

    goals = tuple(ground(ir.Goal, i) for i in range(draw(st.integers(0, 3))))
    rules = [r if not goals else ir.Rule(r.id, r.home, r.linear, r.reg_types, r.body, r.head,
                                         tuple(sorted(set(draw(st.lists(st.integers(0, len(goals) - 1),
                                                                       max_size=3))))),
                                         r.generated, r.source) for r in rules]
    facts = tuple(ground(ir.InitialFact) for _ in range(draw(st.integers(0, 3))))

    actions = []
    for p in preds:
        if not p.is_action:
            continue
        ens = []
        for f in draw(st.lists(st.sampled_from(facts_preds), max_size=2)):
            params = []
            for t in f.types:
                options = [k for k, at in enumerate(p.types) if at == t]
                if t != "robot":          # a constant argument (`ensures in_formation(R, line)`)
                    options += [fmt.ENSURE_CONST | k for k, c in enumerate(pool.constants) if c.type == t]
                if not options:
                    break
                params.append(draw(st.sampled_from(options)))
            if len(params) == f.arity:
                ens.append(ir.Ensure(f.id, tuple(params)))
        actions.append(ir.Action(p.id, tuple(ens)))

    assertions = []
    for aid in range(draw(st.integers(0, 2))):
        regs = _Regs()
        start = match(draw, pool, regs, preds, False)
        start_bound = set(regs.bound)
        finish = match(draw, pool, regs, preds, False)
        regs.bound = start_bound
        numeric = [r for r in sorted(start_bound) if regs.types[r] in ("int", "float")]
        if numeric and draw(st.booleans()):
            dreg, dms = draw(st.sampled_from(numeric)), 0
        else:
            dreg, dms = None, draw(st.integers(1, 2**32 - 1))
        violation = (emit(draw, pool, regs, preds),)
        assertions.append(ir.Assertion(aid, tuple(regs.types), start, finish, dms, dreg, violation))

    debug = None
    if draw(st.booleans()):
        files = tuple(draw(st.lists(NAMES, min_size=1, max_size=2)))

        def span():
            return ir.SrcSpan(draw(st.integers(0, len(files) - 1)), draw(st.integers(1, 2**31)),
                              draw(st.integers(1, 0xFFFF)), draw(st.integers(1, 2**31)),
                              draw(st.integers(1, 0xFFFF)))

        def item(n):
            return ir.RuleDebug(draw(NAMES), span(), draw(NAMES), tuple(draw(NAMES) for _ in range(n)))

        debug = ir.Debug(files, tuple(draw(NAMES) for _ in preds), tuple(item(r.nregs) for r in rules),
                         tuple(item(a.nregs) for a in assertions), tuple(span() for _ in goals),
                         tuple(span() for _ in facts))
    return ir.Program(tuple(preds), tuple(rules), tuple(pool.constants), tuple(pool.strings),
                      tuple(actions), goals, tuple(assertions), facts, debug)
