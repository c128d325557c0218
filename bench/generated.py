"""The generated large program the front-end and compile benchmarks share.

Chains of facts with guards and arithmetic, sends along links,
comprehensions, bodies reaching a linked robot (relays), goals and
assertions: the shape of real programs, at any size.
"""

from __future__ import annotations

import random


def generate(rules: int, seed: int = 1) -> str:
    rnd = random.Random(seed)
    out = ["type action beep(robot).", "location(R, s).", "!edge(r1, r2). !edge(r2, r1).",
           "?location(R, middle).", "p0(R, 10)."]
    for i in range(rules):
        k = rnd.randrange(5)
        if k == 0:
            out.append(f"p{i}(R, N), N > {i % 7}, M = N - 1 -o p{i + 1}(R, M).")
        elif k == 1:
            out.append(f"p{i}(R, N), !edge(R, B) -o p{i + 1}(R, N), q{i}(B, R).")
        elif k == 2:
            out.append(f"p{i}(A, N) :- {{B | !edge(A, B) | p{i + 1}(B, N)}}.")
        elif k == 3:
            out.append(f"p{i}(A, N), !edge(A, B), !p{i + 1}(B, M), M < N -o p{i + 1}(A, M).")
        else:
            out.append(f"p{i}(R, N), location(R, L), L != t -o moveto(R, t), p{i + 1}(R, N).")
        if i % 50 == 0:
            out.append(f"assert(p{i}(R, N), p{i + 1}(R, N), 5, beep(R)).")
    return "\n".join(out) + "\n"
