"""State counts and verdicts of `rmrc verify` on the thesis' samples: the
table of docs/verification.md ("The thesis' samples").

Each row is what `rmrc verify samples/PROGRAM --robots N` reports, run in
process four times: without reductions, with symmetry only, with partial
order only, and with both (the default); transitions, verdicts, goals and
time are those of the run with both.

    python bench/verify_samples.py              # aligned text
    python bench/verify_samples.py --markdown   # the Markdown table of the doc
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rmr.cli.run_cmd import DEFAULT_PROFILE, load_program, profile_capacity  # noqa: E402
from rmr.cli.verify_cmd import _action_times  # noqa: E402
from rmr.diagnostics.render import Renderer  # noqa: E402
from rmr.fleet.world import DEFAULT_WORLD  # noqa: E402
from rmr.verify import ModelConfig, Options, verify  # noqa: E402

# (program, extra `rmrc verify` options as (flag, value), fleet sizes)
CASES = [("s_to_t_moveto.rmr", (), (2, 3, 4)),
         ("s_to_t.rmr", (), (2, 3, 4)),
         ("comprehension.rmr", (), (4,)),
         ("token_ring.rmr", (), (4,)),
         ("time_assertion.rmr", (), (2, 3, 4)),
         ("time_assertion.rmr", (("--action-time", "moveto=5..11"),), (2, 3, 4))]
HEADER = ("program", "N", "states: none / symmetry / POR / both", "transitions (both)",
          "verdicts", "goals", "time (both)")


def row(name: str, extra: tuple, n: int) -> tuple[str, ...]:
    program = load_program(str(ROOT / "samples" / name), Renderer(color=False), "py")
    times = _action_times([v for f, v in extra if f == "--action-time"])
    config = ModelConfig(robots=tuple(f"r{i}" for i in range(1, n + 1)), world=DEFAULT_WORLD,
                         capacity=profile_capacity(DEFAULT_PROFILE), action_time=times)
    counts, report = [], None
    for symmetry, por in ((False, False), (True, False), (False, True), (True, True)):
        report = verify(program, config, Options(symmetry=symmetry, por=por), [], [])
        counts.append(str(len(report.graph.keys)))
    failing = [v for v in report.verdicts if v.holds is not True]
    verdicts = "; ".join(
        f"{v.name} {'FAILS' if v.holds is False else 'undecided'}"
        + (f" ({v.counterexample.length} steps)" if v.counterexample else "")
        for v in failing) or "all hold"
    goals = "; ".join(f"{g.text}: {g.reached}" for g in report.goals) or "-"
    label = " ".join([name, *(f"{f} {v}" for f, v in extra)])
    return (label, str(n), " / ".join(counts), str(report.graph.transitions), verdicts, goals,
            f"{report.graph.seconds:.2f} s")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--markdown", action="store_true", help="print the Markdown table")
    args = ap.parse_args(argv)
    rows = [row(name, extra, n) for name, extra, sizes in CASES for n in sizes]
    if args.markdown:
        print("| " + " | ".join(HEADER) + " |")
        print("|" + "---|" * len(HEADER))
        for r in rows:
            print("| " + " | ".join(r) + " |")
    else:
        widths = [max(len(r[i]) for r in [HEADER, *rows]) for i in range(len(HEADER))]
        for r in [HEADER, *rows]:
            print("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
