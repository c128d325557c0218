"""python -m tests.fuzz [NAME ...] --seconds S --seed N

Runs each named fuzzer (default: all) for S seconds and prints, per
fuzzer, the inputs tried and the unique findings (saved under
tests/fuzz/crashes/<name>/). Exit status 1 when anything was found."""

from __future__ import annotations

import argparse
import sys

from tests.fuzz import campaign, fuzzer_names, load


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.fuzz", description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help=f"fuzzers (default: all of {', '.join(fuzzer_names())})")
    ap.add_argument("--seconds", type=float, default=3600.0, help="time per fuzzer [3600]")
    ap.add_argument("--seed", type=int, default=0, help="random seed [0]")
    ap.add_argument("--no-save", action="store_true", help="do not write crash files")
    args = ap.parse_args(argv)
    names = args.names or fuzzer_names()
    unknown = [n for n in names if n not in fuzzer_names()]
    if unknown:
        ap.error(f"unknown fuzzer {', '.join(unknown)}; there are {', '.join(fuzzer_names())}")
    found = 0
    results = []
    for name in names:
        stats = campaign(load(name), args.seconds, args.seed, save=not args.no_save,
                         log=lambda s: print(s, flush=True))
        results.append(stats)
        print(stats.line(), flush=True)
        found += len(stats.findings)
    print("\nsummary")
    for stats in results:
        print("  " + stats.line())
        for key, (_, path) in stats.findings.items():
            print(f"    {key}  ({path})")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
