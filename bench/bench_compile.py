"""Back-end speed and size: rules per second and bytecode bytes per rule for
every sample and for a generated large program (with relays through links).

    .venv/bin/python bench/bench_compile.py [--rules N] [--repeat K]

`back end` times lowering + encoding (the checked program is prepared once);
`pipeline` adds parse and check. Bytes per rule counts the whole file,
with and without the debug sections; for the samples it is dominated by
the fixed part (header and directory, 248 bytes, and the prelude's
predicates). Node rules include generated relay and reverse-link rules.
"""

from __future__ import annotations

import argparse
import gc
import glob
import os
import time

from generated import generate  # bench/generated.py, beside this script
from rmr.codegen.encode import encode
from rmr.codegen.lower import lower
from rmr.typecheck import check_file, check_source

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def best(fn, repeat: int) -> float:
    """Best of `repeat` runs, with the garbage collector off while timing (as timeit does)."""
    times = []
    for _ in range(repeat):
        gc.collect()
        gc.disable()
        try:
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        finally:
            gc.enable()
    return min(times)


def measure(name: str, check, repeat: int) -> tuple:
    checked = check()
    assert checked.ok, name
    program = lower(checked)
    data = encode(program)
    stripped = encode(program.stripped())
    backend = best(lambda: encode(lower(checked)), repeat)
    pipeline = best(lambda: encode(lower(check())), max(1, repeat // 3))
    src_rules = len(checked.rules)
    return (name, src_rules, len(program.rules), src_rules / backend if src_rules else 0.0,
            src_rules / pipeline if src_rules else 0.0, len(data), len(stripped),
            len(data) / max(1, src_rules), len(stripped) / max(1, src_rules))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rules", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    rows = []
    for path in sorted(glob.glob(os.path.join(ROOT, "samples", "*.rmr"))):
        rows.append(measure(os.path.basename(path), lambda p=path: check_file(p), args.repeat * 20))
    text = generate(args.rules)
    rows.append(measure(f"generated ({args.rules} rules)", lambda: check_source(text, "gen.rmr"),
                        args.repeat))
    header = ("program", "rules", "node rules", "back end rules/s", "pipeline rules/s",
              "bytes", "bytes no-debug", "bytes/rule", "bytes/rule no-debug")
    fmt_row = ("{:<26}{:>6}{:>11}{:>18}{:>18}{:>9}{:>16}{:>12}{:>21}")
    print(fmt_row.format(*header))
    for r in rows:
        print(fmt_row.format(r[0], r[1], r[2], f"{r[3]:,.0f}", f"{r[4]:,.0f}", r[5], r[6],
                             f"{r[7]:.1f}", f"{r[8]:.1f}"))


if __name__ == "__main__":
    main()
