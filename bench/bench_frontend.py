"""Front-end speed: lines per second for parse + check of a generated
10,000-rule program, against lexing alone in the same process (baseline).

    .venv/bin/python bench/bench_frontend.py [--rules N] [--repeat K]
"""

from __future__ import annotations

import argparse
import random
import time

from rmr.parser import lex, parse
from rmr.typecheck import check_source


def generate(rules: int, seed: int = 1) -> str:
    """A program in the shape of real ones: chains of facts, guards with
    arithmetic, persistent links, comprehensions and assertions."""
    rnd = random.Random(seed)
    out = ["type action moveto(robot, area).", "type action beep(robot).",
           "location(R, s).", "!edge(r1, r2). !edge(r2, r1).", "?location(R, middle)."]
    for i in range(rules):
        k = rnd.randrange(4)
        if k == 0:
            out.append(f"p{i}(R, N), N > {i % 7}, M = N - 1 -o p{i + 1}(R, M).")
        elif k == 1:
            out.append(f"p{i}(R, N), !edge(R, B) -o p{i + 1}(R, N), q{i}(B, R).")
        elif k == 2:
            out.append(f"p{i}(A, N) :- {{B | !edge(A, B) | p{i + 1}(B, N)}}.")
        else:
            out.append(f"p{i}(R, N), location(R, L), L != t -o moveto(R, t), p{i + 1}(R, N).")
        if i % 50 == 0:
            out.append(f"assert(p{i}(R, N), p{i + 1}(R, N), 5, beep(R)).")
    out.append("p0(R, 10).")
    return "\n".join(out) + "\n"


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rules", type=int, default=10_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    text = generate(args.rules)
    lines = text.count("\n")
    t_lex = best(lambda: lex(text), args.repeat)
    t_parse = best(lambda: parse(text, "gen.rmr"), args.repeat)
    t_check = best(lambda: check_source(text, "gen.rmr"), args.repeat)
    program = check_source(text, "gen.rmr")
    errors = [d for d in program.diagnostics if d.is_error]
    assert not errors, errors[:3]
    print(f"program: {args.rules} rules, {lines} lines, {len(text)} bytes")
    print(f"{'stage':<22}{'seconds':>10}{'lines/s':>12}{'x lex':>8}")
    for name, t in (("lex (baseline)", t_lex), ("lex+parse", t_parse), ("lex+parse+check", t_check)):
        print(f"{name:<22}{t:>10.3f}{lines / t:>12,.0f}{t / t_lex:>8.1f}")


if __name__ == "__main__":
    main()
