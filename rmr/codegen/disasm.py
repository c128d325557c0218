"""Readable text of a node program: every section, every instruction.

The golden tests compare this text, so it is deterministic and shows what
the bytes say (word positions within each code block, resolved names).
"""

from __future__ import annotations

from rmr.codegen import format as fmt
from rmr.codegen import ir
from rmr.diagnostics.render import visible


def header_summary(data: bytes) -> str:
    _, version, flags, _, nsec, size, crc = fmt.HEADER.unpack_from(data, 0)
    lines = [f"; rmrb format {version}, {size} bytes, crc32 0x{crc:08x}, "
             f"{'with' if flags & fmt.FLAG_DEBUG else 'no'} debug info"]
    lines.append(";   section            offset    rows   bytes")
    for s in fmt.SECTIONS:
        off, count, nbytes = fmt.DIRECTORY.unpack_from(data, fmt.HEADER.size + s.id * fmt.DIRECTORY.size)
        lines.append(f";   {s.name:<18} {off:>6} {count:>7} {nbytes:>7}")
    return "\n".join(lines)


class _Text:
    def __init__(self, p: ir.Program):
        self.p = p

    def pred(self, i: int) -> str:
        return self.p.predicate_name(i)

    def const(self, k: int) -> str:
        c = self.p.constants[k]
        v = self.p.constant_value(k)
        if c.type == "string":
            return f'"{v}"'
        if c.type == "float":
            return repr(v)
        if c.type == "bool":
            return "true" if v else "false"
        return str(v)

    def reg(self, r: int, names) -> str:
        return f"R{r}" + (f" ({names[r]})" if names and r < len(names) else "")

    def pattern(self, pat: ir.Pattern, names) -> tuple[str, str]:
        if isinstance(pat, ir.Bind):
            return "P_BIND", self.reg(pat.reg, names)
        if isinstance(pat, ir.Eq):
            return "P_EQ", self.reg(pat.reg, names)
        if isinstance(pat, ir.Lit):
            return "P_CONST", f"k{pat.const} {self.const(pat.const)}"
        return "P_ANY", ""

    def instr(self, i: ir.Instr, names) -> str:
        if i.op == "PUSH_VAR":
            return self.reg(i.arg, names)
        if i.op == "PUSH_CONST":
            return f"k{i.arg} {self.const(i.arg)}"
        return ""


def _line(out, pos: list[int], depth: int, op: str, operand: str = "", note: str = "") -> None:
    text = f"  {pos[0]:04d}  {'  ' * depth}{op:<11}{operand}"
    if note:
        text = f"{text:<52} ; {note}"
    out.append(text.rstrip())
    pos[0] += 1


def _body(t: _Text, out, pos, depth, items, names) -> None:
    for item in items:
        if isinstance(item, ir.Match):
            p = t.p.predicates[item.pred] if item.pred < len(t.p.predicates) else None
            note = fmt.OPCODE["MATCH"].meaning.split(";")[0] if p is None else (
                "consume" if item.consume else "read")
            _line(out, pos, depth, "MATCH", t.pred(item.pred), note)
            for pat in item.args:
                op, operand = t.pattern(pat, names)
                _line(out, pos, depth + 1, op, operand)
        else:
            for i in item.code:
                _line(out, pos, depth + 1, i.op, t.instr(i, names))
            if item.bind is None:
                _line(out, pos, depth, "TEST")
            else:
                _line(out, pos, depth, "STORE", t.reg(item.bind, names))


def _head(t: _Text, out, pos, depth, items, names) -> None:
    for item in items:
        if isinstance(item, ir.Emit):
            for i in item.code:
                _line(out, pos, depth + 1, i.op, t.instr(i, names))
            note = {"SEND": "to the robot in argument 0", "FACT": "", "ACTION": "to the host"}[item.kind]
            _line(out, pos, depth, item.kind, t.pred(item.pred), note)
        else:
            _line(out, pos, depth, "COMP")
            _body(t, out, pos, depth + 1, item.body, names)
            _line(out, pos, depth, "COMP_DO")
            _head(t, out, pos, depth + 1, item.head, names)
            _line(out, pos, depth, "COMP_END")


def _signature(t: _Text, p: ir.Predicate) -> str:
    return f"{t.pred(p.id)}({', '.join(p.types)})"


def _span(p: ir.Program, s: ir.SrcSpan) -> str:
    files = p.debug.files if p.debug else ()
    f = files[s.file] if s.file < len(files) else "?"
    return f"{f}:{s.line}:{s.col}"


def disassemble(p: ir.Program, data: bytes | None = None) -> str:
    t = _Text(p)
    out: list[str] = []
    if data is not None:
        out.append(header_summary(data))
        out.append("")
    if p.debug is not None:
        out.append(f"files ({len(p.debug.files)})")
        for i, f in enumerate(p.debug.files):
            out.append(f"  f{i}  {f}")
        out.append("")

    out.append(f"predicates ({len(p.predicates)})")
    for pr in p.predicates:
        kind = "action" if pr.is_action else ("persistent" if pr.persistent else "temporary")
        extra = [kind] + (["generated"] if pr.generated else [])
        if pr.interface is not None:
            extra.append(f'interface "{p.strings[pr.interface]}"')
        out.append(f"  p{pr.id:<3} {_signature(t, pr):<40} {' '.join(extra)}")
    out.append("")

    out.append(f"constants ({len(p.constants)})")
    for k, c in enumerate(p.constants):
        out.append(f"  k{k:<3} {c.type:<7} {t.const(k):<20} 0x{c.word:08x}")
    out.append("")

    out.append(f"strings ({len(p.strings)})")
    for i, s in enumerate(p.strings):
        out.append(f'  s{i:<3} "{s}"')
    out.append("")

    out.append(f"actions ({len(p.actions)})")
    for a in p.actions:
        params = p.predicates[a.pred].types
        ens = ", ".join(f"{t.pred(e.pred)}({', '.join(_source(t, k) for k in e.params)})" for e in a.ensures)
        out.append(f"  {t.pred(a.pred)}({', '.join(f'${i}:{ty}' for i, ty in enumerate(params))})"
                   + (f" ensures {ens}" if ens else ""))
    out.append("")

    def ground(owner, args, pred) -> str:
        own = "*" if owner is None else t.const(owner)
        return f"{t.pred(pred)}({', '.join([own] + [t.const(k) for k in args])})"

    out.append(f"goals ({len(p.goals)})")
    for g in p.goals:
        where = f"  ; {_span(p, p.debug.goals[g.id])}" if p.debug else ""
        out.append(f"  g{g.id:<3} ?{ground(g.owner, g.args, g.pred)}{where}")
    out.append("")

    out.append(f"initial facts ({len(p.facts)})   ; * = every robot")
    for i, f in enumerate(p.facts):
        where = f"  ; {_span(p, p.debug.facts[i])}" if p.debug else ""
        out.append(f"  {ground(f.owner, f.args, f.pred)}{where}")
    out.append("")

    out.append(f"rules ({len(p.rules)})")
    for r in p.rules:
        dbg = p.debug.rules[r.id] if p.debug else None
        names = dbg.var_names if dbg else ()
        flags = ["linear -o" if r.linear else "persistent :-"]
        if r.generated:
            flags.append(f"generated from rule {r.source}")
        home = "constant owner" if r.home is None else t.reg(r.home, names)
        goals = ", ".join(f"g{g}" for g in r.goals) or "none"
        title = f"rule {r.id}" + (f' "{dbg.name}"' if dbg and dbg.name != f"rule {r.id}" else "")
        out.append(f"{title}: {' '.join(flags)}; home {home}; goals {goals}")
        if dbg:
            out.append(f"  ; {_span(p, dbg.span)}: {dbg.text}")
        out.append("  registers: " + (", ".join(
            f"R{i}:{ty}" + (f" {names[i]}" if i < len(names) else "") for i, ty in enumerate(r.reg_types)) or "none"))
        pos = [0]
        out.append("  body:")
        _body(t, out, pos, 0, r.body, names)
        pos = [0]
        out.append("  head:")
        _head(t, out, pos, 0, r.head, names)
        out.append("")

    out.append(f"assertions ({len(p.assertions)})")
    for a in p.assertions:
        dbg = p.debug.assertions[a.id] if p.debug else None
        names = dbg.var_names if dbg else ()
        deadline = f"{a.deadline_ms} ms" if a.deadline_reg is None else f"{t.reg(a.deadline_reg, names)} s"
        out.append(f"assertion {a.id}: deadline {deadline}")
        if dbg:
            out.append(f"  ; {_span(p, dbg.span)}: {dbg.text}")
        out.append("  registers: " + (", ".join(
            f"R{i}:{ty}" + (f" {names[i]}" if i < len(names) else "") for i, ty in enumerate(a.reg_types)) or "none"))
        for label, items, fn in (("start", (a.start,), _body), ("finish", (a.finish,), _body),
                                 ("violation", a.violation, _head)):
            pos = [0]
            out.append(f"  {label}:")
            fn(t, out, pos, 0, items, names)
        out.append("")
    # names and strings come from the file: control characters print escaped
    return "\n".join(visible(line) for line in out).rstrip() + "\n"


def disassemble_bytes(data: bytes) -> str:
    """Verify and disassemble; raises verify.BytecodeError on a bad file."""
    from rmr.codegen.decode import decode
    return disassemble(decode(data), data)


__all__ = ["disassemble", "disassemble_bytes", "header_summary"]


def _source(t, k: int) -> str:
    """An ENSURES argument: `$k` for an action parameter, else the constant."""
    return t.const(k & ~fmt.ENSURE_CONST) if k & fmt.ENSURE_CONST else f"${k}"
