"""The compact state encoding the explorer works on: interned robot-local
states and ensemble states as small tuples.

A *local state* is one robot's VM, its fired `:-` matches and its area.
Local states are hash-consed: two that have the same canonical key (the
robot, its facts as a multiset, open goals, armed assertions, fired
matches, area, fault code and, in a timed program, the VM's clock) are one
`Local`, numbered in the order they are first met. Invariant: a Local's VM
is never mutated, so everything derived from it (its choices, its key, the
result of each of its steps) is computed once and kept.

An *ensemble state* is the tuple

    (locals, channels, actions, now)

with `locals` a Local number per robot (in `Model.robots` order),
`channels` the non-empty links as ((src, dst), ((pred, args), ...)) sorted
by (src, dst), `actions` the InFlight tuple of `Model` (times zeroed in an
untimed program, where they are never read) and `now` the clock. A
successor replaces one robot's number and, if the step sent or started
anything, the channels or actions: no VM is copied or matched again for a
step some robot already took from the same local state.

Its transitions are `Model`'s, label for label (the same labels in the same
order); `Model.step` is the one definition of a robot's step. Without
symmetry, in an untimed program, the tuple itself is the state's canonical
key (it is equal for exactly the states `Canon` gives equal keys);
otherwise the key is `Canon`'s key of the materialized `State`.
"""

from __future__ import annotations

import pickle
from collections import OrderedDict

from rmr.verify.model import InFlight, Model, State
from rmr.verify.props import fact_index
from rmr.vm.errors import VMFault


LIVE_VMS = 2048      # VM objects kept alive; the others are kept as their pickle


class Local:
    """One interned robot-local state (see the module docstring). Its VM is
    `Engine.vm(n)`: a live object for the recently used ones, else rebuilt
    from its pickle (memory: a pickle is a few hundred bytes to a few KB,
    a live VM several times that)."""

    __slots__ = ("rid", "data", "parts", "fired", "area", "fault", "choices", "fire_labels",
                 "quiescent", "goals", "steps", "facts", "deadline")

    def __init__(self, rid: str, vm, parts: tuple, fired: frozenset, area, choices) -> None:
        self.rid = rid
        self.data = None                           # the VM's pickle, once it is dropped
        self.parts = parts                         # Canon's part of the VM
        self.deadline = None if vm.fault else vm.next_deadline()
        self.fired = fired
        self.area = area
        self.fault = vm.fault
        self.choices = choices                     # list of (draws, rule, frame, matched) | VMFault
        if isinstance(choices, VMFault):
            self.fire_labels = (("fire", rid, ()),)
        else:
            self.fire_labels = tuple(("fire", rid, c[0]) for c in choices)
        self.quiescent = not self.fire_labels
        self.goals = frozenset((rid, gid) for gid in vm.open_goals)
        self.steps: dict = {}                      # event key -> (Local number, outputs, violated)
        self.facts = None                          # name -> [args], on demand


class Engine:
    def __init__(self, model: Model, canon) -> None:
        self.model = model
        self.canon = canon
        self.robots = model.robots
        self.position = {r: k for k, r in enumerate(self.robots)}
        self.timed = model.timed
        self.plain = not canon.symmetric and not self.timed   # the tuple is the key
        self.locals: list[Local] = []
        self._numbers: dict = {}
        self._live: OrderedDict = OrderedDict()     # Local number -> its VM, least recent first
        self._pinned: dict = {}
        self.has_goals = bool(model.program.goals)
        self.faulted = 0                          # how many Locals have a fault
        self._watched: dict = {}

    # ---------------------------------------------------------------- locals

    def intern(self, rid: str, vm, fired: frozenset, area) -> int:
        parts = self.canon._of_vm(vm)
        facts, goals, armed = parts
        key = (rid, facts, goals, armed, fired, area or "",
               vm.fault.code if vm.fault else "", vm.now if self.timed else 0)
        n = self._numbers.get(key)
        if n is None:
            n = self._numbers[key] = len(self.locals)
            self.faulted += vm.fault is not None
            self.locals.append(Local(rid, vm, parts, fired, area,
                                     [] if vm.fault is not None else self.model.vm_choices(vm)))
            self._keep(n, vm)
        return n

    def vm(self, n: int):
        """Local n's VM (never mutate it)."""
        vm = self._live.get(n)
        if vm is not None:
            self._live.move_to_end(n)
            return vm
        loc = self.locals[n]
        if loc.data is None:
            return self._pinned[n]
        vm = pickle.loads(loc.data)
        self.model._pickle_copy.adopt(vm, loc.data)
        self.canon._vm_parts[vm] = loc.parts
        self._keep(n, vm)
        return vm

    def _keep(self, n: int, vm) -> None:
        self._live[n] = vm
        if len(self._live) > LIVE_VMS:
            old, old_vm = self._live.popitem(last=False)
            loc = self.locals[old]
            if loc.fault is not None:
                self._pinned[old] = old_vm         # a faulted VM is never copied: kept
            elif loc.data is None:
                loc.data = self.model._pickle_copy.pickled(old_vm)

    def _step(self, n: int, event_key: tuple, event: tuple, now: int):
        """(Local number, outputs, violated assertion ids) of robot-local
        state n's step by `event` (memoized per Local)."""
        loc = self.locals[n]
        got = loc.steps.get(event_key)
        if got is None:
            vm, fired, area, outputs, violated = self.model.step(
                self.vm(n), loc.fired, loc.area, now, loc.rid, event)
            got = loc.steps[event_key] = (self.intern(loc.rid, vm, fired, area),
                                          tuple(outputs), violated)
        return got

    # ---------------------------------------------------------------- states

    def initial(self) -> tuple:
        return self.encode(self.model.initial())

    def encode(self, state: State) -> tuple:
        """The compact form of a concrete `State`."""
        locs = tuple(self.intern(r, state.vms[r], state.fired[r], state.area.get(r))
                     for r in self.robots)
        chans = tuple(sorted((k, q) for k, q in state.channels.items() if q))
        acts = state.actions if self.timed else tuple(
            InFlight(a.robot, a.pred, a.args, 0, 0) for a in state.actions)
        return (locs, chans, acts, state.now)

    def state(self, cs: tuple) -> State:
        """The concrete `State` of a compact one (its VMs are the Locals' own:
        never mutate them)."""
        locs, chans, acts, now = cs
        vms, fired, area = {}, {}, {}
        for r, n in zip(self.robots, locs):
            loc = self.locals[n]
            vms[r], fired[r], area[r] = self.vm(n), loc.fired, loc.area
        return State(vms, fired, area, dict(chans), acts, now)

    def key(self, cs: tuple):
        return cs if self.plain else self.canon.key(self.state(cs))

    def concrete_key(self, state: State):
        """The key of a concrete `State`, comparable with `key`'s."""
        return self.key(self.encode(state))

    # ---------------------------------------------------------------- reading a state

    def faults(self, cs: tuple) -> list[VMFault]:
        return [self.locals[n].fault for n in cs[0] if self.locals[n].fault is not None]

    def open_goals(self, cs: tuple) -> frozenset:
        if not self.has_goals:
            return frozenset()
        return frozenset().union(*(self.locals[n].goals for n in cs[0]))

    def facts(self, cs: tuple) -> dict:
        """name -> [args] over every robot (what properties match)."""
        out: dict = {}
        for n in cs[0]:
            loc = self.locals[n]
            if loc.facts is None:
                loc.facts = fact_index(self.vm(n))
            for name, rows in loc.facts.items():
                out.setdefault(name, []).extend(rows)
        return out

    def watched(self, n: int, names: frozenset) -> tuple:
        """Local n's facts of the predicates `names`, as a sorted tuple."""
        got = self._watched.get(n)
        if got is None:
            loc = self.locals[n]
            if loc.facts is None:
                loc.facts = fact_index(self.vm(n))
            got = self._watched[n] = tuple(sorted(
                (name, tuple(sorted(map(repr, rows)))) for name, rows in loc.facts.items()
                if name in names))
        return got

    # ---------------------------------------------------------------- transitions

    def labels(self, cs: tuple) -> list[tuple]:
        """`Model.labels` of the state, in the same order."""
        locs, chans, acts, now = cs
        L = self.locals
        out: list[tuple] = []
        for n in locs:
            out.extend(L[n].fire_labels)
        busy = bool(out)
        pos = self.position
        for (src, dst), _ in chans:
            if L[locs[pos[dst]]].quiescent:
                out.append(("deliver", src, dst))
                busy = True
        for i, a in enumerate(acts):
            if (not self.timed or a.earliest <= now) and L[locs[pos[a.robot]]].quiescent:
                out.append(("complete", a.robot, i))
        if self.timed and not busy and not chans and all(a.latest > now for a in acts):
            due = False
            for r, n in zip(self.robots, locs):
                d = L[n].deadline
                if d is not None and d <= now:
                    out.append(("timer", r))
                    due = True
            if not due:
                t = self._next_time(cs)
                if t is not None:
                    out.append(("tick", t))
        return out

    def _next_time(self, cs: tuple) -> int | None:
        locs, _, acts, now = cs
        points = [a.earliest for a in acts if a.earliest > now]
        points += [a.latest for a in acts]
        for n in locs:
            d = self.locals[n].deadline
            if d is not None:
                points.append(d)
        later = [p for p in points if p > now]
        return min(later) if later else None

    def expand(self, cs: tuple, labels: list[tuple]) -> list[tuple[tuple, tuple]]:
        """`successor` of each label (the common case, a firing some robot
        already took from its local state, without a call per label)."""
        locs, chans, acts, now = cs
        L, pos = self.locals, self.position
        out = []
        for label in labels:
            if label[0] == "fire":
                k = pos[label[1]]
                got = L[locs[k]].steps.get(label)
                if got is not None:
                    m, outputs, violated = got
                    if not outputs:
                        out.append(((locs[:k] + (m,) + locs[k + 1:], chans, acts, now), violated))
                        continue
            out.append(self.successor(cs, label))
        return out

    def successor(self, cs: tuple, label: tuple) -> tuple[tuple, tuple]:
        """(the successor by `label`, ids of the assertions its step violated)."""
        locs, chans, acts, now = cs
        kind = label[0]
        if kind == "tick":
            return (locs, chans, acts, label[1]), ()
        rid = label[1]
        k = self.position[rid]
        n = locs[k]
        if kind == "fire":
            loc = self.locals[n]
            c = loc.choices
            if isinstance(c, VMFault):
                m, outputs, violated = self._fault_local(n, c, now), (), ()
            else:
                got = loc.steps.get(label)
                if got is None:
                    draws = label[2]
                    picked = next(tuple(x[1:]) for x in c if x[0] == draws)
                    got = self._step(n, label, ("fire", draws, picked), now)
                m, outputs, violated = got
        elif kind == "deliver":
            src, dst = rid, label[2]
            k = self.position[dst]
            n = locs[k]
            i = next(j for j, (link, _) in enumerate(chans) if link == (src, dst))
            queue = chans[i][1]
            (pred, args), rest = queue[0], queue[1:]
            chans = chans[:i] + (((src, dst), rest),) + chans[i + 1:] if rest \
                else chans[:i] + chans[i + 1:]
            rid = dst
            if self.model.program.is_action[pred]:
                acts = self._start(acts, dst, self.locals[n].area, pred, args, now)
                return (locs, chans, acts, now), ()
            t = now if self.timed else 0
            m, outputs, violated = self._step(n, ("d", pred, args, t), ("insert", pred, args), now)
        elif kind == "complete":
            i = label[2]
            a = acts[i]
            acts = acts[:i] + acts[i + 1:]
            t = now if self.timed else 0
            m, outputs, violated = self._step(n, ("c", a.pred, a.args, t),
                                              ("complete", a.pred, a.args), now)
        elif kind == "timer":
            m, outputs, violated = self._step(n, ("t", now), ("timer",), now)
        else:
            raise ValueError(f"unknown transition {label!r}")
        locs = locs[:k] + (m,) + locs[k + 1:]
        if outputs:
            chans, acts = self._route(chans, acts, rid, self.locals[m].area, outputs, now)
        return (locs, chans, acts, now), violated

    def _fault_local(self, n: int, fault: VMFault, now: int) -> int:
        """Robot-local state n after its matching raised `fault`."""
        loc = self.locals[n]
        got = loc.steps.get("fault")
        if got is None:
            vm = self.model.copy_vm(self.vm(n))
            self.model._fault(now, vm, loc.rid, fault)
            got = loc.steps["fault"] = self.intern(loc.rid, vm, loc.fired, loc.area)
        return got

    def _route(self, chans, acts, rid, area, outputs, now):
        """`Model._route` on the compact form."""
        links = None
        for out in outputs:
            if out.kind == "action":
                acts = self._start(acts, rid, area, out.pred, out.args, now)
            elif out.to in self.position:
                if links is None:
                    links = dict(chans)
                key = (rid, out.to)
                links[key] = links.get(key, ()) + ((out.pred, out.args),)
        if links is not None:
            chans = tuple(sorted(links.items()))
        return chans, acts

    def _start(self, acts, rid, area, pred, args, now):
        """`Model._start_action` on the compact form."""
        span = self.model.duration(area, pred, args)
        if span is None:
            return acts
        lo, hi = (now + span[0], now + span[1]) if self.timed else (0, 0)
        return tuple(sorted(acts + (InFlight(rid, pred, args, lo, hi),),
                            key=lambda a: (a.robot, a.pred, repr(a.args), a.earliest, a.latest)))
