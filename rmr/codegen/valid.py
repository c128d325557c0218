"""The checks the decoder applies while it reads (Wasm's `valid/`): the
error type of bytecode, and the typed checker of one rule's code.

Invariant: every check raises `BytecodeError` (code E1xx, section, byte
offset, message) and nothing else. `rmr.codegen.verify` is the front door;
the decoder (rmr.codegen.decode) calls these as it reads, so neither of the
two imports the other's caller.
"""

from __future__ import annotations

from dataclasses import dataclass

from rmr.codegen import format as fmt
from rmr.codegen import ir


class BytecodeError(Exception):
    def __init__(self, code: str, section: str, offset: int, message: str):
        super().__init__(f"{section} at byte {offset} (0x{offset:x}): {message}")
        self.code = code
        self.section = section
        self.offset = offset
        self.message = message

    def __str__(self) -> str:
        return f"{self.section} at byte {self.offset} (0x{self.offset:x}): {self.message}"


# ---------------------------------------------------------------- code checking

@dataclass
class Where:
    """Where the code being checked lives, for error messages."""
    section: str          # e.g. "CODE (rule 3 body)"
    base: int             # file offset of word 0 of this piece of code

    def at(self, index: int) -> int:
        return self.base + 4 * index


class CodeChecker:
    """Types and binding state of one rule's (or assertion's) registers.

    Invariant checked: a register is bound exactly once before it is read,
    with the type it is declared with; every guard leaves exactly one value;
    every emit pops exactly the arity of its predicate with its types; the
    stack never exceeds MAX_STACK."""

    def __init__(self, program_preds, constants, reg_types, linear: bool, where: Where):
        self.preds = program_preds          # tuple[ir.Predicate]
        self.constants = constants          # tuple[ir.Constant]
        self.reg_types = reg_types
        self.linear = linear
        self.where = where
        self.bound: set[int] = set()

    def fail(self, index: int, code: str, message: str):
        raise BytecodeError(code, self.where.section, self.where.at(index), message)

    def reg(self, index: int, r: int) -> str:
        if not 0 <= r < len(self.reg_types):
            self.fail(index, "E107", f"register {r} out of range (rule has {len(self.reg_types)})")
        return self.reg_types[r]

    def const(self, index: int, k: int) -> str:
        if not 0 <= k < len(self.constants):
            self.fail(index, "E105", f"constant {k} out of range ({len(self.constants)} constants)")
        return self.constants[k].type

    def pred(self, index: int, p: int) -> ir.Predicate:
        if not 0 <= p < len(self.preds):
            self.fail(index, "E105", f"predicate {p} out of range ({len(self.preds)} predicates)")
        return self.preds[p]

    def bind(self, index: int, r: int, t: str) -> None:
        rt = self.reg(index, r)
        if r in self.bound:
            self.fail(index, "E108", f"register {r} is already bound")
        if rt != t:
            self.fail(index, "E108", f"register {r} has type {rt}, bound to a {t}")
        self.bound.add(r)

    def match(self, index: int, m: ir.Match, allow_consume: bool = True) -> None:
        p = self.pred(index, m.pred)
        if p.is_action:
            self.fail(index, "E107", f"MATCH of action predicate {m.pred}")
        if m.consume and (p.persistent or not self.linear or not allow_consume):
            self.fail(index, "E107", "MATCH consumes a fact it may not consume")
        if len(m.args) != p.arity:
            self.fail(index, "E107", f"MATCH of predicate {m.pred} needs {p.arity} patterns")
        for j, (pat, t) in enumerate(zip(m.args, p.types)):
            at = index + 1 + j
            if isinstance(pat, ir.Bind):
                self.bind(at, pat.reg, t)
            elif isinstance(pat, ir.Eq):
                self.read(at, pat.reg, t)
            elif isinstance(pat, ir.Lit):
                kt = self.const(at, pat.const)
                if kt != t:
                    self.fail(at, "E106", f"constant {pat.const} is a {kt}, argument is a {t}")

    def read(self, index: int, r: int, t: str | None = None) -> str:
        rt = self.reg(index, r)
        if r not in self.bound:
            self.fail(index, "E108", f"register {r} is read before it is bound")
        if t is not None and rt != t:
            self.fail(index, "E108", f"register {r} has type {rt}, expected {t}")
        return rt

    def expr(self, index: int, code, stack: list[str]) -> int:
        """Run the typed stack over expression code; returns the next index."""
        for i in code:
            op = fmt.OPCODE.get(i.op)
            if op is None or op.group != "expr":
                self.fail(index, "E107", f"not an expression instruction: {i.op}")
            ins, _, out = op.stack.partition(">")
            if ins == "" and out == "R":
                stack.append(self.read(index, i.arg))
            elif ins == "" and out == "K":
                stack.append(self.const(index, i.arg))
            else:
                n = len(ins)
                if len(stack) < n:
                    self.fail(index, "E108", f"{op.name} needs {n} values, the stack has {len(stack)}")
                args = stack[len(stack) - n:]
                del stack[len(stack) - n:]
                if ins == "TT":
                    if args[0] != args[1] or args[0] == "float":
                        self.fail(index, "E108", f"{op.name} compares {args[0]} with {args[1]}")
                else:
                    want = [{"i": "int", "f": "float", "b": "bool"}[c] for c in ins]
                    if args != want:
                        self.fail(index, "E108", f"{op.name} takes {', '.join(want)}, got {', '.join(args)}")
                stack.append({"i": "int", "f": "float", "b": "bool"}[out])
            if len(stack) > fmt.MAX_STACK:
                self.fail(index, "E108", f"stack deeper than {fmt.MAX_STACK}")
            index += 1
        return index

    def guard(self, index: int, g: ir.Guard) -> int:
        stack: list[str] = []
        index = self.expr(index, g.code, stack)
        if len(stack) != 1:
            self.fail(index, "E108", f"a guard must leave one value, it leaves {len(stack)}")
        if g.bind is None:
            if stack[0] != "bool":
                self.fail(index, "E108", f"TEST of a {stack[0]}")
        else:
            self.bind(index, g.bind, stack[0])
        return index + 1

    def body(self, index: int, items, allow_consume: bool = True) -> int:
        for item in items:
            if isinstance(item, ir.Match):
                self.match(index, item, allow_consume)
                index += 1 + len(item.args)
            else:
                index = self.guard(index, item)
        return index

    def head(self, index: int, items, allow_comp: bool = True) -> int:
        for item in items:
            if isinstance(item, ir.Emit):
                stack: list[str] = []
                index = self.expr(index, item.code, stack)
                p = self.pred(index, item.pred)
                if item.kind != "SEND" and p.is_action != (item.kind == "ACTION"):
                    self.fail(index, "E107", f"{item.kind} of {'an action' if p.is_action else 'a fact'}")
                if tuple(stack) != p.types:
                    self.fail(index, "E108", f"{item.kind} of predicate {item.pred} needs "
                                             f"({', '.join(p.types)}), the stack has ({', '.join(stack)})")
                index += 1
            else:
                if not allow_comp:
                    self.fail(index, "E107", "comprehension not allowed here")
                saved = set(self.bound)
                index = self.body(index + 1, item.body)
                index = self.head(index + 1, item.head)
                self.bound = saved
                index += 1
        return index
