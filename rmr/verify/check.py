"""The checker: explore, then decide every property and build its shortest
counterexample as a concrete, replayable run."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from rmr.verify.canon import Canon
from rmr.verify.explore import (Found, Graph, Options, avoid, cycle_from, explore,
                                fewer_collections, path_to, sccs)
from rmr.verify.model import Model, ModelConfig
from rmr.verify.props import Property
from rmr.verify.replay import label_to_step


@dataclass
class Counterexample:
    labels: list[tuple]
    steps: list[dict]
    loop_from: int | None = None        # a lasso: steps[loop_from:] repeat forever

    @property
    def length(self) -> int:
        return len(self.labels)


@dataclass
class Verdict:
    name: str                 # "quiescence", "faults", "deadlock", "assertion N", "--always ..."
    holds: bool | None        # None: undecided within the bounds
    code: str | None = None
    message: str = ""
    line: int | None = None
    file: str | None = None
    col: int | None = None
    counterexample: Counterexample | None = None
    detail: dict = field(default_factory=dict)


@dataclass
class GoalVerdict:
    goal: int
    text: str
    reached: str              # "every", "some", "none"
    complete: bool            # False: the bounds cut the exploration
    line: int | None
    file: str | None
    col: int | None
    counterexample: Counterexample | None = None   # a run that does not reach it
    per_robot: dict = field(default_factory=dict)  # robot -> its own instance's verdict


@dataclass
class Report:
    robots: tuple[str, ...]
    graph: Graph
    verdicts: list[Verdict]
    goals: list[GoalVerdict]
    options: Options
    symmetric_robots: list[str]

    @property
    def complete(self) -> bool:
        return not self.graph.truncated and not self.graph.frontier

    @property
    def failed(self) -> bool:
        return any(v.holds is False for v in self.verdicts)

    def as_json(self) -> dict:
        g = self.graph
        return {
            "robots": list(self.robots),
            "complete": self.complete,
            "states": len(g.keys), "transitions": g.transitions,
            "terminal_states": len(g.terminal), "max_depth": max(g.depth, default=0),
            "seconds": round(g.seconds, 4),
            "states_per_second": round(len(g.keys) / g.seconds) if g.seconds else None,
            "reductions": {
                "symmetry": {"on": self.options.symmetry, "robots": self.symmetric_robots,
                             "folded_successors": g.folded},
                "partial_order": {"on": self.options.por, "pruned_transitions": g.pruned},
            },
            "bounds": {"max_states": self.options.max_states,
                       "max_depth": self.options.max_depth, "hit": not self.complete},
            "properties": [_verdict_json(v) for v in self.verdicts],
            "goals": [{"goal": x.goal, "text": x.text, "reached": x.reached,
                       "complete": x.complete, "line": x.line, "file": x.file,
                       "per_robot": x.per_robot,
                       **({"counterexample": _cex_json(x.counterexample)}
                          if x.counterexample else {})} for x in self.goals],
        }


def _cex_json(c: Counterexample) -> dict:
    out = {"length": c.length, "steps": c.steps}
    if c.loop_from is not None:
        out["loop_from"] = c.loop_from
    return out


def _verdict_json(v: Verdict) -> dict:
    out = {"property": v.name, "holds": v.holds, "message": v.message}
    if v.code:
        out["code"] = v.code
    if v.line:
        out["line"], out["file"] = v.line, v.file
    if v.detail:
        out["detail"] = v.detail
    if v.counterexample:
        out["counterexample"] = _cex_json(v.counterexample)
    return out


def verify(program, config: ModelConfig, options: Options = Options(),
           always: list[Property] = (), eventually: list[Property] = ()) -> Report:
    with fewer_collections():
        return _verify(program, config, options, always, eventually)


def _verify(program, config: ModelConfig, options: Options,
            always: list[Property], eventually: list[Property]) -> Report:
    model = Model(program, config, clone="pickle" if options.clone == "replay" else options.clone)
    g = explore(model, options, always, eventually)
    fixed = set()
    for p in list(always) + list(eventually):
        fixed |= p.robots_named
    canon = Canon(model, options.symmetry, fixed)
    complete = not g.truncated and not g.frontier
    verdicts: list[Verdict] = []

    # Partial-order reduction keeps every violation but may reach it later
    # than the shortest run does: a breadth-first pass without it, no deeper
    # than the deepest violation found, gives the shortest counterexamples.
    short = g
    if options.por and g.found:
        depth = max(g.depth[f.state] for f in g.found)
        short = explore(model, replace(options, por=False, max_depth=depth + 1),
                        always, eventually)

    def shortest(f: Found) -> tuple[Graph, Found]:
        for h in short.found:
            if _identity(h) == _identity(f):
                return short, h
        return g, f

    def concrete(states: list[int], loop_from: int | None = None, last_edge=None,
                 graph: Graph | None = None):
        labels = _concretize(model, canon, graph or g, states, last_edge)
        steps, state = [], model.initial()
        for label in labels:
            steps.append(label_to_step(label, state, program))
            state = model.apply(state, label)
        return Counterexample(labels, steps, loop_from)

    # quiescence: no infinite run
    comps = sccs(g)
    if comps:
        entry = min((v for c in comps for v in c), key=lambda v: g.depth[v])
        comp = next(set(c) for c in comps if entry in c)
        prefix = path_to(g, entry)
        loop = cycle_from(g, entry, comp)
        cex = concrete(prefix + loop[1:], loop_from=len(prefix) - 1)
        verdicts.append(Verdict("quiescence", False, "E500",
                                f"a run never reaches quiescence: after {len(prefix) - 1} "
                                f"step(s) it repeats a cycle of {len(loop) - 1}",
                                counterexample=cex))
    else:
        verdicts.append(Verdict("quiescence", True if complete else None,
                                message="every run reaches quiescence" + _within(complete)))
    by_kind: dict[str, list[Found]] = {}
    for f in g.found:
        by_kind.setdefault(f.kind, []).append(f)
    # faults
    faults = by_kind.get("fault", [])
    if faults:
        for f in faults:
            fg, f = shortest(f)
            verdicts.append(Verdict(f"fault {f.detail['fault']}", False, f.code, f.message,
                                    line=f.detail.get("line"), detail=f.detail,
                                    counterexample=concrete(path_to(fg, f.state), graph=fg)))
    else:
        verdicts.append(Verdict("faults", True if complete else None,
                                message="no run reaches a runtime error" + _within(complete)))
    # deadlock
    dl = by_kind.get("deadlock", [])
    if dl:
        fg, f = shortest(dl[0])
        verdicts.append(Verdict("deadlock", False, f.code, f.message, detail=f.detail,
                                counterexample=concrete(path_to(fg, f.state), graph=fg)))
    else:
        verdicts.append(Verdict("deadlock", True if complete else None,
                                message="no run ends with a robot waiting for a message"
                                + _within(complete)))
    # assertions
    violated = {f.detail["assertion"]: f for f in by_kind.get("assertion", [])}
    for a in program.assertions:
        w = a.where
        f = violated.get(a.id)
        if f is not None:
            fg, f = shortest(f)
            cex = concrete(path_to(fg, f.parent) + [f.state], last_edge=f.edge, graph=fg)
            verdicts.append(Verdict(f"{w.name}", False, "E503",
                                    f"{w.name} is violated on some run: {w.text}",
                                    line=w.line, file=w.file, col=w.col, detail=f.detail,
                                    counterexample=cex))
        else:
            verdicts.append(Verdict(f"{w.name}", True if complete else None,
                                    message=f"{w.name} holds on every run" + _within(complete),
                                    line=w.line, file=w.file, col=w.col))
    # user properties
    bad_always = {f.detail["property"]: f for f in by_kind.get("always", [])}
    for p in always:
        f = bad_always.get(p.text)
        if f is not None:
            fg, f = shortest(f)
            verdicts.append(Verdict(f"--always {p.text}", False, "E504", f.message,
                                    counterexample=concrete(path_to(fg, f.state), graph=fg)))
        else:
            verdicts.append(Verdict(f"--always {p.text}", True if complete else None,
                                    message="holds in every state" + _within(complete)))
    for k, p in enumerate(eventually):
        how, states = avoid(g, lambda i, k=k: not g.good[i][k], cyclic=bool(comps))
        if how in ("terminal", "cycle"):
            loop = None
            if how == "cycle":
                loop = states.index(states[-1])
            verdicts.append(Verdict(f"--eventually {p.text}", False, "E505",
                                    f"--eventually '{p.text}': a run never reaches it "
                                    f"({'it ends' if how == 'terminal' else 'it loops'} first)",
                                    counterexample=concrete(states, loop)))
        else:
            verdicts.append(Verdict(f"--eventually {p.text}",
                                    True if complete and how == "none" else None,
                                    message="every run reaches it" + _within(
                                        complete and how == "none")))
    # goals. A goal once reached stays reached (the VM never reopens one), so
    # in an acyclic graph of concrete states (no symmetry folding) a run that
    # misses it ends in a terminal state that misses it, and it is reached on
    # no run when no leaf reaches it (every state leads to a leaf).
    goals = []
    monotone = not comps and not canon.symmetric
    if monotone and program.goals:
        leaves = [i for i, out in enumerate(g.succ) if not out or i in g.frontier]
        terminals = sorted(g.terminal)
    debug = program.ir.debug
    for gid, pred, owner, args in program.goals:
        text = "?" + program.fact_text(pred, ((owner or "R"), *args))
        span = debug.goals[gid] if debug is not None and gid < len(debug.goals) else None
        file = debug.files[span.file] if span is not None else None
        applies = [r for r in model.robots if owner is None or owner == r]

        def judge(missing):
            """missing(i): state i has not reached the goal."""
            if monotone:
                if all(missing(i) for i in leaves):
                    return "none", None
                for t in terminals:
                    if missing(t):
                        return "some", path_to(g, t), "terminal"
                return "every", None
            bad = [missing(i) for i in range(len(g.keys))]
            if all(bad):
                return "none", None
            how, states = avoid(g, bad.__getitem__, cyclic=bool(comps))
            if how in ("terminal", "cycle"):
                return "some", states, how
            return "every", None

        opens = g.goals_open
        verdict, *rest = judge(lambda i: any((r, gid) in opens[i] for r in applies))
        cex = None
        if verdict == "some":
            states, how = rest
            cex = concrete(states, states.index(states[-1]) if how == "cycle" else None)
        per_robot = {}
        if len(applies) > 1:
            for r in applies:
                per_robot[r] = judge(lambda i, r=r: (r, gid) in opens[i])[0]
        goals.append(GoalVerdict(gid, text, verdict, complete, span.line if span else None,
                                 file, span.col if span else None, cex, per_robot))
    return Report(config.robots, g, verdicts, goals, options, canon.movable)


def _identity(f: Found) -> tuple:
    """Which property a violation breaks (the same one in another graph)."""
    d = f.detail
    return (f.kind, d.get("fault"), d.get("rule"), d.get("assertion"), d.get("property"))


def _within(complete: bool) -> str:
    return "" if complete else " (within the bounds: the exploration was cut)"


def _concretize(model: Model, canon: Canon, g: Graph, states: list[int], last_edge=None):
    """Concrete labels for a path of abstract states: from the initial state,
    at each step take a transition whose successor has the next state's key
    (a state may be reached as a renaming or reordering of the stored one)."""
    state = model.initial()
    labels = []
    for n, j in enumerate(states[1:], 1):
        target = g.keys[j]
        last = n == len(states) - 1 and last_edge is not None
        for label, nxt in model.successors(state, model.labels(state)):
            if g.key_of(nxt) != target:
                continue
            if last and not _violates(model, state, nxt, label):
                continue
            labels.append(label)
            state = nxt
            break
        else:
            raise RuntimeError(f"counterexample step {n} cannot be rebuilt")
    return labels


def _violates(model, state, nxt, label) -> bool:
    if label[0] != "timer":
        return False
    rid = label[1]
    return any(nxt.vms[rid].assertion_counts[a.id].violated >
               state.vms[rid].assertion_counts[a.id].violated for a in model.program.assertions)
