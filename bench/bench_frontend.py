"""Front-end speed: lines per second for parse + check of a generated
10,000-rule program, against lexing alone in the same process (baseline).

    .venv/bin/python bench/bench_frontend.py [--rules N] [--repeat K]
"""

from __future__ import annotations

import argparse
import time

from generated import generate  # bench/generated.py, beside this script
from rmr.parser import lex, parse
from rmr.typecheck import check_source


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
