"""Canonical state keys, with robot-id symmetry.

The key of a state is built from what decides its future and nothing else:
per robot its facts (a sorted multiset of printed facts; persistent ones
are a set already), open goal ids, armed assertions (deadline relative to
the clock), fired `:-` matches, area and fault code; the channels; the
actions in flight (times relative to the clock). Insertion order, stamps,
counters and caches are left out: the VM's choices depend on them only
through which fact sits where in a list, and the checker enumerates every
draw, so states equal up to that order have the same successors.

Symmetry: robots the program does not name (and no property names) run the
same program from the same initial facts, so renaming them maps runs to
runs. The key of a state is then the least key over renamings, found by
ordering the robots by their local state with robot names abstracted and
trying every order of robots whose abstracted states tie (capped; past the
cap one order is used, which is still sound, only less reducing).
"""

from __future__ import annotations

import itertools
import re
import weakref

from rmr.vm.values import format_value

PERMUTATION_CAP = 720


class Canon:
    def __init__(self, model, symmetry: bool, fixed: set[str] = frozenset()) -> None:
        self.model = model
        program = model.program
        robots = model.robots
        named = set(program.robots) | set(fixed)
        # a constant spelled like a robot (an atom `r2`, a string "r2 ...") pins it
        for k, c in enumerate(program.ir.constants):
            if c.type in ("atom", "area", "string", "robot"):
                words = set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", str(program.ir.constant_value(k))))
                named |= words & set(robots)
        self.movable = [r for r in robots if r not in named] if symmetry else []
        if len(self.movable) < 2:
            self.movable = []
        self.symmetric = bool(self.movable)
        if self.symmetric:
            self._word = re.compile(r'"(?:[^"\\]|\\.)*"|(?<![A-Za-z0-9_])(' + "|".join(
                re.escape(r) for r in sorted(self.movable, key=len, reverse=True))
                + r')(?![A-Za-z0-9_(])')
        self.folded = 0                     # successors that matched only after a renaming
        self._vm_parts: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    # ---------------------------------------------------------------- parts

    def _of_vm(self, vm) -> tuple:
        """The VM's part of a robot's key (cached: a stored VM never changes)."""
        got = self._vm_parts.get(vm)
        if got is None:
            facts = tuple(sorted(vm.facts(generated=True)))
            goals = tuple(sorted(vm.open_goals))
            armed = tuple(sorted(
                (f"{aid}:{','.join('_' if v is None else format_value(v) for v in key)}:",
                 deadline) for aid, key, _gen, deadline in vm.armed())) if self.model.timed \
                else ()
            got = self._vm_parts[vm] = (facts, goals, armed)
        return got

    def local(self, state, rid: str) -> tuple:
        vm = state.vms[rid]
        program = self.model.program
        facts, goals, armed = self._of_vm(vm)
        if armed:
            armed = tuple(sorted(f"{text}{deadline - state.now}" for text, deadline in armed))
        fired = tuple(sorted(
            f"{rule}:" + "|".join(program.fact_text(p, f) for p, f in matched)
            for rule, matched in state.fired[rid]))
        return (facts, goals, armed, fired, state.area.get(rid) or "",
                vm.fault.code if vm.fault else "")

    def shared(self, state) -> tuple:
        program = self.model.program
        channels = tuple(sorted(
            (src, dst, tuple(program.fact_text(p, a) for p, a in queue))
            for (src, dst), queue in state.channels.items() if queue))
        now = state.now if self.model.timed else 0
        actions = tuple(sorted(
            (a.robot, program.fact_text(a.pred, a.args),
             max(0, a.earliest - now) if self.model.timed else 0,
             a.latest - now if self.model.timed else 0) for a in state.actions))
        return channels, actions

    # ---------------------------------------------------------------- keys

    def key(self, state) -> tuple:
        robots = self.model.robots
        locals_ = {r: self.local(state, r) for r in robots}
        shared = self.shared(state)
        plain = (tuple(locals_[r] for r in robots), shared)
        if not self.symmetric:
            return plain
        best = None
        for mapping in self._candidates(locals_, shared):
            k = self._renamed(locals_, shared, mapping)
            if best is None or k < best:
                best = k
        if best != plain:
            self.folded += 1
        return best

    def _sub(self, text: str, mapping: dict) -> str:
        return self._word.sub(lambda m: mapping.get(m.group(1), m.group(1))
                              if m.group(1) else m.group(0), text)

    def _renamed(self, locals_: dict, shared: tuple, mapping: dict) -> tuple:
        robots = self.model.robots
        inverse = {v: k for k, v in mapping.items()}
        per = []
        for r in robots:
            src = inverse.get(r, r)
            part = locals_[src]
            facts = tuple(sorted(self._sub(f, mapping) for f in part[0]))
            armed = tuple(sorted(self._sub(a, mapping) for a in part[2]))
            fired = tuple(sorted(self._sub(f, mapping) for f in part[3]))
            area = mapping.get(part[4], part[4])
            per.append((facts, part[1], armed, fired, area, part[5]))
        channels, actions = shared
        channels = tuple(sorted((mapping.get(s, s), mapping.get(d, d),
                                 tuple(self._sub(f, mapping) for f in q))
                                for s, d, q in channels))
        actions = tuple(sorted((mapping.get(r, r), self._sub(t, mapping), e, l)
                               for r, t, e, l in actions))
        return (tuple(per), (channels, actions))

    def _candidates(self, locals_: dict, shared: tuple):
        """Renamings of the movable robots to try: sort them by their local
        state with every movable name abstracted; permute only within ties."""
        movable = self.movable
        star = {r: "*" for r in movable}
        channels, actions = shared

        def signature(r: str):
            m = dict(star)
            m[r] = "@"
            part = locals_[r]
            sub = (lambda t: self._sub(t, m))
            return (tuple(sorted(map(sub, part[0]))), part[1],
                    tuple(sorted(map(sub, part[2]))), tuple(sorted(map(sub, part[3]))),
                    part[4] if part[4] not in m else m[part[4]], part[5],
                    tuple(sorted((m.get(s, s), m.get(d, d), tuple(map(sub, q)))
                                 for s, d, q in channels if s == r or d == r)),
                    tuple(sorted((sub(t), e, l) for rr, t, e, l in actions if rr == r)))

        sigs = {r: signature(r) for r in movable}
        ordered = sorted(movable, key=lambda r: sigs[r])
        names = sorted(movable, key=self.model.robots.index)
        if "*" not in repr(sigs):
            # No robot's part mentions another movable robot: a renaming's key
            # depends only on which signature lands on which name, and robots
            # that tie have equal signatures, so one order gives the least key.
            yield dict(zip(ordered, names))
            return
        groups = [list(g) for _, g in itertools.groupby(ordered, key=lambda r: sigs[r])]
        count = 1
        for g in groups:
            for i in range(2, len(g) + 1):
                count *= i
        if count > PERMUTATION_CAP:
            groups = [[r] for g in groups for r in g]
        for combo in itertools.product(*(itertools.permutations(g) for g in groups)):
            order = [r for g in combo for r in g]
            yield dict(zip(order, names))
