"""A hypothesis strategy for valid RMR programs (source text).

Programs use declared predicates `q0..qN` over robot, int, float and atom
arguments, a persistent link `link(robot, robot)` and an action
`alarm(robot)`. Rules match facts of their home robot R, guard and compute
ints, derive local facts, send facts along the link, and use
comprehensions; goals and time assertions refer to the same predicates.
"""

from __future__ import annotations

from hypothesis import strategies as st

ARG_TYPES = ("int", "float", "atom", "robot")
ROBOTS = ("r1", "r2", "r3")
ATOMS = ("a", "b", "c")
FLOATS = ("0.5", "1.0", "2.25")


@st.composite
def signatures(draw):
    n = draw(st.integers(1, 5))
    sigs = []
    for _ in range(n):
        arity = draw(st.integers(0, 3))
        sigs.append(tuple(draw(st.sampled_from(ARG_TYPES)) for _ in range(arity)))
    persistent = [draw(st.booleans()) for _ in sigs]
    return sigs, persistent


def literal(draw, t: str) -> str:
    if t == "int":
        return str(draw(st.integers(-5, 20)))
    if t == "float":
        return draw(st.sampled_from(FLOATS))
    if t == "atom":
        return draw(st.sampled_from(ATOMS))
    return draw(st.sampled_from(ROBOTS))


@st.composite
def programs(draw) -> str:
    sigs, persistent = draw(signatures())
    lines = ["type link(robot, robot).", "type action alarm(robot)."]
    for i, sig in enumerate(sigs):
        lines.append(f"type q{i}({', '.join(('robot',) + sig)}).")
    lines.append("!link(r1, r2). !link(r2, r3).")

    def bang(i):
        return "!" if persistent[i] else ""

    for _ in range(draw(st.integers(0, 4))):
        i = draw(st.integers(0, len(sigs) - 1))
        owner = draw(st.sampled_from(("R",) + ROBOTS))
        args = [owner] + [literal(draw, t) for t in sigs[i]]
        lines.append(f"{bang(i)}q{i}({', '.join(args)}).")

    for _ in range(draw(st.integers(0, 5))):
        lines.append(draw(rules(sigs, persistent)))

    for _ in range(draw(st.integers(0, 2))):
        i = draw(st.integers(0, len(sigs) - 1))
        owner = draw(st.sampled_from(("R",) + ROBOTS))
        lines.append(f"?q{i}({', '.join([owner] + [literal(draw, t) for t in sigs[i]])}).")

    if draw(st.booleans()):
        i = draw(st.integers(0, len(sigs) - 1))
        j = draw(st.integers(0, len(sigs) - 1))
        start = ["A"] + [f"S{k}" for k in range(len(sigs[i]))]
        bound = {f"S{k}": t for k, t in enumerate(sigs[i])}
        fin = ["A"] + [next((v for v, bt in bound.items() if bt == t), "_") for t in sigs[j]]
        deadline = draw(st.sampled_from(("1", "0.25", "10")))
        violation = draw(st.sampled_from(("alarm(A)", "late(A)")))
        lines.append(f"assert(q{i}({', '.join(start)}), q{j}({', '.join(fin)}), {deadline}, {violation}).")
    return "\n".join(lines) + "\n"


@st.composite
def rules(draw, sigs, persistent):
    linear = draw(st.booleans())
    bound: dict[str, str] = {"R": "robot"}
    body = []
    counter = [0]

    def fresh(t):
        counter[0] += 1
        name = f"V{counter[0]}"
        bound[name] = t
        return name

    for n in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(sigs) - 1))
        args = ["R"]
        for t in sigs[i]:
            choice = draw(st.integers(0, 2))
            same = [v for v, bt in bound.items() if bt == t and v != "R"]
            if choice == 0:
                args.append(literal(draw, t))
            elif choice == 1 and same:
                args.append(draw(st.sampled_from(same)))
            else:
                args.append(fresh(t))
        read = "!" if (persistent[i] or draw(st.booleans())) else ""
        body.append(f"{read}q{i}({', '.join(args)})")
    ints = [v for v, t in bound.items() if t == "int"]
    if ints and draw(st.booleans()):
        x = draw(st.sampled_from(ints))
        body.append(f"{x} {draw(st.sampled_from(('>', '<=', '!=', '=')))} {draw(st.integers(0, 9))}")
    if ints and draw(st.booleans()):
        x = draw(st.sampled_from(ints))
        y = fresh("int")
        body.append(f"{y} = {x} {draw(st.sampled_from(('+', '-', '*')))} {draw(st.integers(1, 3))}")
    floats = [v for v, t in bound.items() if t == "float"]
    if floats and draw(st.booleans()):
        body.append(f"{draw(st.sampled_from(floats))} >= 0.5")

    def head_fact(owner, extra=None):
        i = draw(st.integers(0, len(sigs) - 1))
        env = dict(bound, **(extra or {}))
        args = [owner]
        for t in sigs[i]:
            same = [v for v, bt in env.items() if bt == t]
            if same and draw(st.booleans()):
                args.append(draw(st.sampled_from(same)))
            else:
                args.append(literal(draw, t))
        return f"{'!' if persistent[i] else ''}q{i}({', '.join(args)})"

    head = []
    for _ in range(draw(st.integers(1, 2))):
        kind = draw(st.integers(0, 3))
        robots = [v for v, t in bound.items() if t == "robot"]
        if kind == 0:
            head.append(head_fact("R"))
        elif kind == 1:
            head.append(head_fact(draw(st.sampled_from(robots))))     # a send when not R
        elif kind == 2:
            head.append("alarm(R)")
        else:
            head.append("{B | !link(R, B) | " + head_fact("B", {"B": "robot"}) + "}")
    return f"{', '.join(body)} {'-o' if linear else ':-'} {', '.join(head)}."
