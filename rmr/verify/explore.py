"""Breadth-first exploration of the ensemble's state graph, with the
reductions, and the verdicts read off the graph.

BFS order makes every counterexample a shortest one (in transitions of
the reduced graph). States are the compact tuples of rmr.verify.compact,
stored by canonical key (the tuple itself when there is no symmetry or
clock); when the key is not the state, the state is kept until it is
expanded, or rebuilt from its path then (`clone="replay"`). A robot's step
copies its VM by pickle (`clone="pickle"`, `"replay"`) or deepcopy, once
per local state and step.

Partial-order reduction (persistent sets): when some robot can fire, only
its firings are explored. They are persistent: a transition outside them
is a firing at another robot (commutes: it touches only that robot and
appends to that robot's own outgoing links), or a delivery or completion at
another robot (commutes likewise); nothing else can reach the firing robot
until it is quiescent, and the clock cannot advance while it can fire.
Otherwise, when some robot has a message to receive, only the deliveries
and completions at that robot are explored (the same argument; the clock
cannot advance while a message is in flight). Cycle proviso: when a reduced
expansion leads back to a state already seen, the state is expanded fully
(so every cycle of the reduced graph has a fully expanded state).

With `--always`/`--eventually` properties the reduction stays on under the
visibility condition: a persistent set is used only when none of its steps
changes its robot's facts of a predicate a property mentions (else the next
candidate set is tried, else every transition). With the cycle proviso this
is the ample-set reduction that preserves next-free LTL (stuttering
equivalence), which covers both `always P` and `eventually P`.
"""

from __future__ import annotations

import gc
import time
from collections import deque
from contextlib import contextmanager
from dataclasses import dataclass, field

from rmr.verify.canon import Canon
from rmr.verify.compact import Engine
from rmr.verify.model import Model
from rmr.verify.props import Property, Waiting


@dataclass(frozen=True)
class Options:
    max_states: int = 200_000
    max_depth: int | None = None
    symmetry: bool = True
    por: bool = True
    # how a changed VM is copied: "snapshot" (rmr.verify.snapshot, pickle where it does
    # not apply), "pickle", "deepcopy"; "replay" (pickle copies, states rebuilt from paths)
    clone: str = "snapshot"


@dataclass
class Found:
    """A violated property and the index of the state (or edge) that shows it."""
    kind: str                 # "fault", "assertion", "deadlock", "always"
    code: str
    message: str
    state: int                # the state reached by the violating edge / the bad state
    parent: int | None = None  # with `edge`: the edge that violates
    edge: tuple | None = None
    detail: dict = field(default_factory=dict)


@dataclass
class Graph:
    keys: list
    parent: list
    label: list
    depth: list
    succ: list                 # None: not expanded
    terminal: set
    frontier: set
    faulted: set
    goals_open: list           # per state: frozenset of (robot, goal id) still open
    good: list                 # per state: tuple of bools, one per eventually-property
    found: list
    truncated: bool
    transitions: int
    pruned: int
    folded: int
    seconds: float
    quiescent_facts: list      # per terminal state: per robot sorted facts
    key_of: object = None      # State -> its key in `keys` (comparable with them)


@contextmanager
def fewer_collections():
    """The checker allocates many long-lived containers (interned states, VM
    copies): collect cycles (dropped VMs) less often than the default, not
    never. (With the default threshold the collector took 15-40% of a small
    check's CPU time.)"""
    saved = gc.get_threshold()
    gc.set_threshold(max(saved[0], 50_000), *saved[1:])
    try:
        yield
    finally:
        gc.set_threshold(*saved)


def explore(model: Model, options: Options, always: list[Property] = (),
            eventually: list[Property] = (), want_facts: bool = False) -> Graph:
    with fewer_collections():
        return _explore(model, options, always, eventually, want_facts)


def _explore(model: Model, options: Options, always, eventually, want_facts: bool) -> Graph:
    t0 = time.perf_counter()
    fixed = set()
    for p in list(always) + list(eventually):
        fixed |= p.robots_named
    canon = Canon(model, options.symmetry, fixed)
    engine = Engine(model, canon)
    por = options.por
    # names of the predicates the properties read: a step that changes the
    # acting robot's facts of these is visible (see `_invisible`)
    watched = frozenset(item.atom.name for p in list(always) + list(eventually)
                        for item in p.items if hasattr(item, "atom"))
    waiting = Waiting(model.program)
    g = Graph([], [], [], [], [], set(), set(), set(), [], [], [], False, 0, 0, 0, 0.0, [])
    g.key_of = engine.concrete_key
    plain = engine.plain
    if plain:                                # a state's key is its compact form
        g.goals_open = _Goals(engine, g.keys)
    index: dict = {}
    objects: dict[int, tuple] = {}           # a state not yet expanded (unless its key is it)
    keep = not plain and options.clone != "replay"
    seen_faults: set = set()
    seen_violations: set = set()
    props = bool(always or eventually)

    def add(cs: tuple, parent: int | None, label, key) -> int:
        i = len(g.keys)
        index[key] = i
        g.keys.append(key)
        g.parent.append(parent)
        g.label.append(label)
        g.depth.append(0 if parent is None else g.depth[parent] + 1)
        g.succ.append(None)
        if not plain:
            g.goals_open.append(engine.open_goals(cs))
        if keep:
            objects[i] = cs
        if props:
            facts = engine.facts(cs)
            if eventually:
                g.good.append(tuple(p.holds(facts, model.robots) for p in eventually))
            for p in always:
                if not p.holds(facts, model.robots) and ("always", p.text) not in seen_violations:
                    seen_violations.add(("always", p.text))
                    g.found.append(Found("always", "E504", f"--always '{p.text}' does not hold",
                                         i, detail={"property": p.text}))
        for f in engine.faults(cs) if engine.faulted else ():
            k = (f.code, f.where.name if f.where else "")
            if k not in seen_faults:
                seen_faults.add(k)
                g.found.append(Found("fault", "E501", f"a run reaches a runtime error: {f}",
                                     i, detail={"fault": f.code, "robot": f.robot,
                                                "rule": f.where.name if f.where else None,
                                                "line": f.where.line if f.where else None,
                                                "message": f.message}))
        return i

    init = engine.initial()
    add(init, None, None, engine.key(init))
    key_of = engine.key
    expand = engine.expand
    queue = deque([0])
    stored, max_states, max_depth = g.keys, options.max_states, options.max_depth
    parents, label_of, depth = g.parent, g.label, g.depth
    # a new state needs only the graph's lists: its key is its compact form, no
    # property reads its facts, and a fault shows in a Local first (`faulted`)
    fast = plain and not props and not keep
    while queue:
        i = queue.popleft()
        if plain:
            cs = g.keys[i]
        else:
            cs = objects.pop(i, None)
            if cs is None:
                cs = _rebuild(engine, g, i)
        if engine.faulted and engine.faults(cs):
            g.faulted.add(i)
            g.succ[i] = []
            continue
        if max_depth is not None and g.depth[i] >= max_depth:
            g.frontier.add(i)
            continue
        labels = engine.labels(cs)
        if not labels:
            g.terminal.add(i)
            g.succ[i] = []
            if want_facts or waiting.rules:
                state = engine.state(cs)
            if want_facts:
                g.quiescent_facts.append(tuple(tuple(sorted(state.vms[r].facts()))
                                               for r in model.robots))
            w = waiting.waiting(state) if waiting.rules else None
            if w and "deadlock" not in seen_violations:
                seen_violations.add("deadlock")
                rid, rule, pred = w[0]
                g.found.append(Found("deadlock", "E502",
                                     f"deadlock: robot {rid} waits for a {pred} fact ({rule}) "
                                     "that no one can still send", i,
                                     detail={"robot": rid, "rule": rule, "waits_for": pred}))
            continue
        chosen, succ = labels, None
        if por:
            for ample in _ample(model, labels):
                succ = expand(cs, ample)
                if not watched or _invisible(engine, cs, ample, succ, watched):
                    chosen = ample
                    break
            else:
                succ = None
        if succ is None:
            succ = expand(cs, chosen)
        keys = None if plain else [key_of(t) for t, _ in succ]
        if len(chosen) < len(labels) and any(
                k in index for k in (keys or [t for t, _ in succ])):
            chosen = labels                       # cycle proviso
            succ = expand(cs, chosen)
            keys = None if plain else [key_of(t) for t, _ in succ]
        g.pruned += len(labels) - len(chosen)
        out = []
        g.transitions += len(succ)
        if fast and not engine.faulted:     # `add` inlined: nothing else to record
            d = depth[i] + 1
            for label, (key, violated) in zip(chosen, succ):
                j = index.get(key)
                if j is None:
                    j = len(stored)
                    if j >= max_states:
                        g.truncated = True
                        continue
                    index[key] = j
                    stored.append(key)
                    parents.append(i)
                    label_of.append(label)
                    depth.append(d)
                    g.succ.append(None)
                    queue.append(j)
                if violated:
                    _violations(model, label, violated, i, j, g, seen_violations)
                out.append(j)
        else:
            for label, (nxt, violated), key in zip(chosen, succ, keys or [t for t, _ in succ]):
                j = index.get(key)
                if j is None:
                    if len(stored) >= max_states:
                        g.truncated = True
                        continue
                    j = add(nxt, i, label, key)
                    queue.append(j)
                if violated:
                    _violations(model, label, violated, i, j, g, seen_violations)
                out.append(j)
        if g.truncated and len(out) < len(succ):
            g.frontier.add(i)
        g.succ[i] = out
    g.folded = canon.folded
    g.seconds = time.perf_counter() - t0
    return g


class _Goals:
    """Per state: frozenset of (robot, goal id) still open, computed when asked."""

    def __init__(self, engine: Engine, states: list) -> None:
        self.engine, self.states, self.memo = engine, states, {}

    def __len__(self) -> int:
        return len(self.states)

    def __getitem__(self, i: int) -> frozenset:
        got = self.memo.get(i)
        if got is None:
            got = self.memo[i] = self.engine.open_goals(self.states[i])
        return got

    def __iter__(self):
        return (self[i] for i in range(len(self.states)))


def _ample(model: Model, labels: list[tuple]) -> list[list[tuple]]:
    """Persistent subsets of `labels` (proper ones, smallest first; see the
    module docstring): the firings of one robot, else the deliveries and
    completions at one robot."""
    by_robot: dict[str, list] = {}
    for lab in labels:
        if lab[0] == "fire":
            by_robot.setdefault(lab[1], []).append(lab)
    if by_robot:
        out = sorted(by_robot.values(), key=len)
    else:
        local: dict[str, list] = {}
        delivering = set()
        for lab in labels:
            if lab[0] == "deliver":
                local.setdefault(lab[2], []).append(lab)
                delivering.add(lab[2])
            elif lab[0] == "complete":
                local.setdefault(lab[1], []).append(lab)
        out = sorted((v for r, v in local.items() if r in delivering or not model.timed), key=len)
    return [a for a in out if len(a) < len(labels)]


def _invisible(engine: Engine, cs: tuple, ample: list[tuple], succ: list, watched) -> bool:
    """No step of `ample` changes its robot's facts of a watched predicate.
    (A step changes only its own robot's facts, and how it changes them does
    not depend on the other robots, so a step invisible here is invisible in
    every state the other robots' steps lead to: the visibility condition.)"""
    for label, (nxt, _) in zip(ample, succ):
        if label[0] == "tick":
            continue
        k = engine.position[label[2] if label[0] == "deliver" else label[1]]
        if engine.watched(cs[0][k], watched) != engine.watched(nxt[0][k], watched):
            return False
    return True


def _violations(model, label, violated, i, j, g, seen) -> None:
    rid = label[1]
    for a in model.program.assertions:
        if a.id in violated and ("assertion", a.id) not in seen:
            seen.add(("assertion", a.id))
            w = a.where
            g.found.append(Found("assertion", "E503",
                                 f"{w.name} can be violated: {w.text or ''}".strip(), j,
                                 parent=i, edge=label,
                                 detail={"assertion": a.id, "robot": rid, "line": w.line}))


def _rebuild(engine: Engine, g: Graph, i: int) -> tuple:
    """State i rebuilt by replaying its path from the initial state."""
    path = []
    while g.parent[i] is not None:
        path.append(g.label[i])
        i = g.parent[i]
    cs = engine.initial()
    for label in reversed(path):
        cs = engine.successor(cs, label)[0]
    return cs


def path_to(g: Graph, i: int) -> list[int]:
    out = [i]
    while g.parent[out[-1]] is not None:
        out.append(g.parent[out[-1]])
    return out[::-1]


# ------------------------------------------------------------------ graph analysis

def acyclic(g: Graph) -> bool:
    """No cycle in the explored graph (Kahn's algorithm: cheaper than `sccs`)."""
    succ = g.succ
    n = len(succ)
    indegree = [0] * n
    for out in succ:
        for w in out or ():
            indegree[w] += 1
    ready = [v for v in range(n) if not indegree[v]]
    done = 0
    while ready:
        v = ready.pop()
        done += 1
        for w in succ[v] or ():
            indegree[w] -= 1
            if not indegree[w]:
                ready.append(w)
    return done == n


def sccs(g: Graph) -> list[list[int]]:
    """Strongly connected components with a cycle (size > 1 or a self-loop)."""
    if acyclic(g):
        return []
    n = len(g.keys)
    index = [-1] * n
    low = [0] * n
    on = [False] * n
    stack: list[int] = []
    out = []
    counter = 0
    for root in range(n):
        if index[root] != -1:
            continue
        work = [(root, 0)]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on[root] = True
        while work:
            v, k = work[-1]
            succ = g.succ[v] or []
            if k < len(succ):
                work[-1] = (v, k + 1)
                w = succ[k]
                if index[w] == -1:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on[w] = True
                    work.append((w, 0))
                elif on[w]:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                u = work[-1][0]
                low[u] = min(low[u], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on[w] = False
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1 or v in (g.succ[v] or []):
                    out.append(comp)
    return out


def cycle_from(g: Graph, start: int, members: set[int]) -> list[int]:
    """A shortest cycle start -> ... -> start inside `members`."""
    prev = {start: None}
    q = deque([start])
    while q:
        v = q.popleft()
        for w in g.succ[v] or []:
            if w == start:
                path = [v]
                while prev[path[-1]] is not None:
                    path.append(prev[path[-1]])
                return path[::-1] + [start]
            if w in members and w not in prev:
                prev[w] = v
                q.append(w)
    return [start]


def avoid(g: Graph, bad, cyclic: bool = True) -> tuple[str, list[int]]:
    """Is there a maximal run that stays in states where `bad(i)` holds?
    ("terminal"|"cycle", the run's states) or ("unknown", []) when only
    unexplored states could tell, or ("none", []). `cyclic` False: the
    caller knows `g` has no cycle (nor then has any part of it)."""
    if not bad(0):
        return "none", []
    prev = {0: None}
    order = [0]
    q = deque([0])
    unknown = False
    while q:
        v = q.popleft()
        if v in g.terminal:
            path = [v]
            while prev[path[-1]] is not None:
                path.append(prev[path[-1]])
            return "terminal", path[::-1]
        if g.succ[v] is None or v in g.frontier:
            unknown = True
        for w in g.succ[v] or []:
            if bad(w) and w not in prev:
                prev[w] = v
                order.append(w)
                q.append(w)
    if not cyclic:
        return ("unknown", []) if unknown else ("none", [])
    members = set(order)
    sub = Graph(g.keys, g.parent, g.label, g.depth,
                [[w for w in (g.succ[v] or []) if w in members] if v in members else []
                 for v in range(len(g.keys))],
                set(), set(), set(), [], [], [], False, 0, 0, 0, 0.0, [])
    comps = sccs(sub)
    if comps:
        entry = min((v for c in comps for v in c), key=lambda v: _dist(prev, v))
        comp = next(set(c) for c in comps if entry in c)
        path = [entry]
        while prev[path[-1]] is not None:
            path.append(prev[path[-1]])
        return "cycle", path[::-1] + cycle_from(sub, entry, comp)[1:]
    return ("unknown", []) if unknown else ("none", [])


def _dist(prev: dict, v: int) -> int:
    d = 0
    while prev[v] is not None:
        v = prev[v]
        d += 1
    return d
