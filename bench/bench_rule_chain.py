"""Nothing in checking, lowering, loading or running is super-linear in the
number of rules: a chain `a0(R) -o a1(R). a1(R) -o a2(R). ...` of N rules,
per stage and per engine, at several N (docs/runtime.md, "Work budget").

    .venv/bin/python bench/bench_rule_chain.py [--sizes 5000,10000,20000] [--markdown]

Each figure is the best of --repeat runs with the cyclic GC off while timing.
The last column is the time per rule at the largest N over the time per rule
at the smallest: about 1 when the stage is linear.
"""

from __future__ import annotations

import argparse
import gc
import time

from rmr.codegen.decode import decode
from rmr.codegen.encode import encode
from rmr.codegen.lower import lower
from rmr.typecheck import check_source
from rmr.vm import engine as E


def chain(n: int) -> str:
    return "a0(r1).\n" + "".join(f"a{i}(R) -o a{i + 1}(R).\n" for i in range(n))


def timed(fn, repeat: int):
    best, value = float("inf"), None
    for _ in range(repeat):
        gc.collect()
        gc.disable()
        t0 = time.perf_counter()
        try:
            value = fn()
        finally:
            gc.enable()
        best = min(best, time.perf_counter() - t0)
    return best, value


def stages(n: int, repeat: int) -> dict[str, float]:
    text = chain(n)
    out: dict[str, float] = {}
    out["check"], checked = timed(lambda: check_source(text, "chain.rmr"), repeat)
    assert not [d for d in checked.diagnostics if d.is_error]
    out["lower + encode"], code = timed(lambda: encode(lower(checked)), repeat)
    out["decode + verify"], ir = timed(lambda: decode(code), repeat)
    for engine in E.ENGINES:
        if not E.available(engine):
            continue
        out[f"load ({engine})"], program = timed(lambda: E.load_program(engine, code, ir), repeat)

        def run_once():
            vm = E.new_vm(engine, program, "r1", 0)
            vm.start(0)
            vm.compute_predicate()
            return vm
        out[f"run ({engine})"], vm = timed(run_once, repeat)
        assert vm.firings == n, (engine, vm.firings)
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="5000,10000,20000")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--markdown", action="store_true")
    args = ap.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    rows = {n: stages(n, args.repeat) for n in sizes}
    names = list(rows[sizes[0]])
    head = ["stage"] + [f"N = {n:,}" for n in sizes] + ["per rule, largest / smallest N"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" + "---:|" * (len(head) - 1)]
    for name in names:
        cells = [f"{rows[n][name] * 1000:,.0f} ms" for n in sizes]
        ratio = (rows[sizes[-1]][name] / sizes[-1]) / (rows[sizes[0]][name] / sizes[0])
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {ratio:.2f} |")
    if not args.markdown:
        print(f"a chain of N rules, best of {args.repeat}")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
