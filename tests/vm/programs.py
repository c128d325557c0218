"""Hypothesis strategies for small random single-robot RMR programs that the
checker accepts: temporary a/b/c(robot, int), persistent d(robot, int),
guards, arithmetic, both arrows, comprehensions and goals."""

from __future__ import annotations

from hypothesis import strategies as st

TEMPORARY = ["a", "b", "c"]


@st.composite
def rule(draw):
    bound: list[str] = []
    body = []
    for k in range(draw(st.integers(1, 2))):
        pred = draw(st.sampled_from(TEMPORARY + ["d"]))
        bang = "!" if pred == "d" or draw(st.integers(0, 4)) == 0 else ""
        arg = draw(st.sampled_from(["X", "Y", "_", "0", "1", "2"] if k else ["X", "Y", "1"]))
        if arg in ("X", "Y") and arg not in bound:
            bound.append(arg)
        body.append(f"{bang}{pred}(R, {arg})")
    if bound and draw(st.booleans()):
        v = draw(st.sampled_from(bound))
        k = draw(st.integers(0, 3))
        guard = draw(st.sampled_from([f"{v} < {k}", f"{v} != {k}", f"W = {v} + {k}",
                                      f"{v} % 2 = 0", f"W = {v} * {v} - {k}",
                                      f"W = {k} / ({v} - 1)"]))
        if guard.startswith("W ="):
            bound.append("W")
        body.append(guard)
    terms = bound + ["0", "1", "3"] + [f"{v} + 1" for v in bound]
    head = []
    for _ in range(draw(st.integers(1, 2))):
        if draw(st.integers(0, 5)) == 0:
            pred = draw(st.sampled_from(TEMPORARY))
            inner = draw(st.sampled_from(TEMPORARY))
            head.append(f"{{Q | {pred}(R, Q) | {inner}(R, Q + {draw(st.integers(0, 1))})}}")
            continue
        pred = draw(st.sampled_from(TEMPORARY + ["d"]))
        bang = "!" if pred == "d" else ""
        head.append(f"{bang}{pred}(R, {draw(st.sampled_from(terms))})")
    arrow = draw(st.sampled_from(["-o", ":-"]))
    return f"{', '.join(body)} {arrow} {', '.join(head)}."


@st.composite
def program(draw):
    lines = ["type a(robot, int).", "type b(robot, int).", "type c(robot, int).",
             "type d(robot, int)."]
    for _ in range(draw(st.integers(1, 5))):
        pred = draw(st.sampled_from(TEMPORARY + ["d"]))
        lines.append(f"{'!' if pred == 'd' else ''}{pred}(R, {draw(st.integers(0, 3))}).")
    if draw(st.booleans()):
        lines.append(f"?{draw(st.sampled_from(TEMPORARY))}(R, {draw(st.integers(0, 4))}).")
    lines.extend(draw(st.lists(rule(), min_size=1, max_size=4)))
    return "\n".join(lines) + "\n"
