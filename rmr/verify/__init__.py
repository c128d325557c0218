"""A bounded explicit-state model checker for RMR fleet programs.

It explores every run of a program on a logical fleet of N robots: every
choice a robot's `select_one_rule` could draw, every order in which
messages arrive and actions complete, and (for time assertions) every
order of completions and deadlines on a discrete clock. What it checks is
what runs: the robots are the VM's own `VM` objects, and a robot's PRNG is
replaced by a `ChoiceScript`, so the choice points are exactly the VM's
draws.

    model.py    the ensemble state and its transitions (the fleet's events)
    compact.py  interned robot-local states, memoized steps, states as tuples
    canon.py    canonical state keys, robot-id symmetry
    explore.py  BFS with partial-order reduction; SCCs, lassos
    props.py    --always / --eventually properties, the deadlock test
    check.py    verdicts and shortest counterexamples
    replay.py   choice files; replaying one run exactly (`rmr run --replay-choices`)

May import: rmr.codegen, rmr.vm, rmr.fleet (and the stages below them).
Used by rmr.cli.verify_cmd and rmr.cli.run_cmd. docs/verification.md says
what is explored and what a pass within bounds proves.
"""

from __future__ import annotations

from rmr.verify.check import Counterexample, GoalVerdict, Report, Verdict, verify
from rmr.verify.explore import Options
from rmr.verify.model import ChoiceScript, ModelConfig
from rmr.verify.props import PropertyError, parse_property

QUICK_ROBOTS = 2
QUICK_STATES = 2_000


def load_source(source_path: str):
    """(LoadedProgram, front-end diagnostics): check, lower, encode, decode and
    verify, as `rmr run` does; the program is None when it has errors."""
    from rmr.codegen.decode import decode
    from rmr.codegen.encode import EncodeError, encode
    from rmr.codegen.lower import LoweringError, lower
    from rmr.codegen.verify import BytecodeError
    from rmr.typecheck import check_file
    from rmr.vm.errors import LoadError
    from rmr.vm.machine import LoadedProgram

    checked = check_file(source_path)
    diags = list(checked.diagnostics)
    if any(d.is_error for d in diags):
        return None, diags
    try:
        return LoadedProgram(decode(encode(lower(checked)))), diags
    except LoweringError as e:
        return None, diags + [e.diagnostic]
    except (EncodeError, BytecodeError, LoadError):
        return None, diags


def quick_check(source_path: str, robots: int = QUICK_ROBOTS,
                max_states: int = QUICK_STATES) -> list:
    """The editor's check on save: a small bounded run of the checker.
    Diagnostics (rmr.diagnostics.Diagnostic) on the assertion or goal they
    concern: E503 for a violated assertion, W500 for a goal no run
    reaches, and E500-E502 for a livelock, fault or deadlock (on the rule
    concerned, else the first line); each message gives the
    counterexample's length. Front-end errors give no diagnostics here
    (the checker reports those)."""
    from rmr.diagnostics import Diagnostic
    from rmr.source import Span

    program, _ = load_source(source_path)
    if program is None:
        return []
    names = tuple(f"r{i}" for i in range(1, robots + 1))
    names = tuple(dict.fromkeys(names + tuple(program.robots)))
    report = verify(program, ModelConfig(robots=names), Options(max_states=max_states))
    out = []

    texts: dict[str, list[int]] = {}

    def span(file, line, col):
        """A one-character span at line:col with its code-point offsets (editors
        place diagnostics by offset)."""
        file, line, col = file or source_path, line or 1, col or 1
        if file not in texts:
            try:
                with open(file, encoding="utf-8") as f:
                    text = f.read()
            except (OSError, UnicodeDecodeError):
                text = ""
            texts[file] = [0] + [i + 1 for i, c in enumerate(text) if c == "\n"]
        starts = texts[file]
        start = (starts[line - 1] if line - 1 < len(starts) else 0) + col - 1
        return Span(file, line, col, line, col + 1, start, start + 1)

    for v in report.verdicts:
        if v.holds is not False:
            continue
        n = v.counterexample.length if v.counterexample else 0
        msg = f"{v.message} (counterexample: {n} step{'s' if n != 1 else ''}, " \
              f"{len(names)} robots; `rmrc verify` prints it)"
        out.append(Diagnostic(v.code, msg, span(v.file, v.line, v.col)))
    for goal in report.goals:
        if goal.reached == "none":
            bound = "" if goal.complete else " within the quick check's bounds"
            out.append(Diagnostic("W500", f"goal {goal.text} is reached on no run{bound} "
                                  f"({len(names)} robots, {len(report.graph.keys)} states)",
                                  span(goal.file, goal.line, goal.col)))
    return out


__all__ = ["ChoiceScript", "Counterexample", "GoalVerdict", "ModelConfig", "Options",
           "PropertyError", "Report", "Verdict", "load_source", "parse_property",
           "quick_check", "verify"]
