"""The C engine behind rmr.vm.VM's interface: rmr.vm._cvm (rmr/vm/c) with
Python values, names and messages.

The C core works on 32-bit words; this module converts by the predicates'
argument types (int32, binary32, bool, and string ids for robot, area, atom
and string values) and formats every fault and trace event exactly as the
reference VM (rmr/vm/machine.py) does, so a fleet's output, traces and JSON
do not depend on the engine. Robots, areas and atoms the program never
names get words of their own (>= the program's string count), shared by
the program's VMs.
"""

from __future__ import annotations

import struct
from typing import Iterable

from rmr.codegen import ir
from rmr.vm.errors import LoadError, VMFault, Where
from rmr.vm.machine import DEFAULT_CAPACITY, DEFAULT_WORK_BUDGET, AssertionCounts, LoadedProgram, Output
from rmr.vm.values import Text

try:
    from rmr.vm import _cvm
except ImportError:  # built without a C compiler
    _cvm = None

_F32 = struct.Struct("<f")
_U32 = struct.Struct("<I")


def built() -> bool:
    return _cvm is not None


def _float_word(v) -> int:
    return _U32.unpack(_F32.pack(v))[0]


def _word_float(w: int) -> float:
    return _F32.unpack(_U32.pack(w))[0]


def _int_value(w: int) -> int:
    return w - 0x100000000 if w & 0x80000000 else w


class CProgram(LoadedProgram):
    """A LoadedProgram (names, types, plans for reporting) plus the C plan.
    `_word`/`_strings`: the symbol table the extension converts names with
    (the program's strings first, then names the host brings, in arrival order)."""

    engine = "c"

    def __init__(self, code: bytes, program: ir.Program) -> None:
        super().__init__(program)
        self._strings = list(program.strings)
        self._word: dict[str, int] = {}
        for i, s in enumerate(self._strings):
            self._word.setdefault(s, i)
        try:
            self.native = _cvm.Program(bytes(code), self._word, self._strings, Text)
        except ValueError as e:          # the C verifier or planner refused it
            raise LoadError(f"the C VM cannot load the program: {e}") from None
        self._assert_from = [tuple(self._from_word_fn(t) for t in a.reg_types)
                             for a in program.assertions]

    # ---------------------------------------------------------------- symbols

    def symbol(self, name: str) -> int:
        w = self._word.get(name)
        if w is None:
            w = self._word[name] = len(self._strings)
            self._strings.append(name)
        return w

    def _from_word_fn(self, t: str):
        if t == "int":
            return _int_value
        if t == "float":
            return _word_float
        if t == "bool":
            return bool
        if t == "string":
            return lambda w: Text(self._strings[w])
        return self._strings.__getitem__


_ARITH = {
    2: "integer division by zero",
    3: "integer remainder by zero",
    4: "float overflow (beyond binary32 range)",
    5: "float division by zero",
    6: "float remainder by zero",
}


class _Store:
    """`vm.store.items()` as the reference VM's FactStore gives it."""

    def __init__(self, vm: "CVM") -> None:
        self._vm = vm

    def items(self):
        vm = self._vm
        p = vm.program
        for pred in range(len(p.names)):
            for fact, n in vm.native.facts(pred):
                yield pred, fact, n

    def count(self, pred: int, fact: tuple) -> int:
        return self._vm.native.count(pred, fact)

    @property
    def size(self) -> int:
        return self._vm.native.size


class CVM:
    """One robot's C VM with the public interface of rmr.vm.machine.VM."""

    def __init__(self, program: CProgram, robot: str, seed: int, *,
                 capacity: int = DEFAULT_CAPACITY, work_budget: int = DEFAULT_WORK_BUDGET,
                 observe=None, memory_limit: int = 0) -> None:
        self.program = program
        self.robot = robot
        self.capacity = capacity
        self.work_budget = work_budget
        self.observe = observe
        self.fault: VMFault | None = None
        self.native = _cvm.Machine(program.native, robot,
                                   seed & 0xFFFFFFFFFFFFFFFF, capacity, work_budget,
                                   self._event if observe else None, memory_limit)
        self.store = _Store(self)

    # ---------------------------------------------------------------- state

    @property
    def now(self) -> int:
        return self.native.now

    @now.setter
    def now(self, ms: int) -> None:
        self.native.set_now(ms)

    @property
    def firings(self) -> int:
        return self.native.firings

    @property
    def arming_seq(self) -> int:
        return self.native.arming_seq

    @property
    def open_goals(self) -> dict[int, tuple]:
        return {gid: (self.robot, *args) for gid, _, owner, args in self.program.goals
                if self.native.goal_open(gid)}

    @property
    def assertion_counts(self) -> list[AssertionCounts]:
        return [AssertionCounts(*self.native.counts(a.id)) for a in self.program.assertions]

    # ---------------------------------------------------------------- faults

    def _check(self, rc: int) -> None:
        if rc:
            self.fault = self._fault()
            raise self.fault

    def _fault(self) -> VMFault:
        code, where, index, detail, value, time_ms, pred, words = self.native.fault()
        return fault_of(self.program, self.robot, code, where, index, detail, value, time_ms,
                        lambda: self.program.fact_text(pred, words), self.capacity,
                        self.work_budget, "the C VM ran out of memory (its arena and the host's blocks)")

    # ---------------------------------------------------------------- the thesis' loop

    def start(self, now: int = 0) -> None:
        self._check(self.native.start(now))

    def compute_predicate(self) -> int:
        if self.fault:
            return 0
        rc, fired = self.native.run()
        self._check(rc)
        return fired

    run = compute_predicate

    # ---------------------------------------------------------------- host API

    def _pred(self, pred: int | str) -> int:
        if isinstance(pred, str):
            found = self.program.pred_by_name.get(pred)
            if found is None:
                raise KeyError(f"the program has no predicate {pred}")
            return found
        return pred

    def insert_fact(self, pred: int | str, args: Iterable) -> None:
        pred = self._pred(pred)
        self._check(self.native.insert(pred, args))

    def retract_fact(self, pred: int | str, args: Iterable) -> bool:
        pred = self._pred(pred)
        fact = tuple(args)
        if self.program.persistent[pred]:
            raise VMFault("E205", f"the host tried to retract the persistent fact "
                          f"{self.program.fact_text(pred, fact)}", self.robot, None, self.now)
        rc, removed = self.native.retract(pred, fact)
        self._check(rc)
        return bool(removed)

    def complete_action(self, pred: int, args: tuple) -> None:
        self._check(self.native.complete(pred, args))

    def take_outputs(self) -> list[Output]:
        out = []
        for kind, pred, args in self.native.take_outputs():
            if kind == 1:
                out.append(Output("action", pred, args))
            else:
                out.append(Output("send", pred, args, args[0]))
        return out

    def facts(self, generated: bool = False) -> list[str]:
        p = self.program
        out = []
        for pred, fact, n in self.store.items():
            if p.generated[pred] and not generated:
                continue
            text = ("!" if p.persistent[pred] else "") + p.fact_text(pred, fact)
            out.extend([text] * n)
        return out

    def has_fact(self, name: str, *args) -> bool:
        pred = self.program.pred_by_name.get(name)
        return pred is not None and self.store.count(pred, (self.robot, *args)) > 0

    # ---------------------------------------------------------------- time assertions

    def armed(self) -> list[tuple[int, tuple, int, int]]:
        p = self.program
        out = []
        for a in p.assertions:
            conv = p._assert_from[a.id]
            for words, bound, gen, deadline in self.native.armed(a.id, a.nregs):
                key = tuple(conv[r](w) if bound[r >> 3] >> (r & 7) & 1 else None
                            for r, w in enumerate(words))
                out.append((a.id, key, gen, deadline))
        return out

    def next_deadline(self) -> int | None:
        return self.native.next_deadline()

    def fire_timers(self, now: int) -> None:
        self._check(self.native.fire_timers(now))

    # ---------------------------------------------------------------- trace events

    def _event(self, kind, index, pred, words, facts, deadline) -> None:
        p = self.program
        observe = self.observe
        if kind == 1:
            w = p.rules[index].where
            observe("fire", rule=w.name, line=w.line,
                    match=[p.fact_text(fp, fa) for fp, fa in facts])
            return
        text = p.fact_text(pred, words) if words is not None else None
        if kind == 2:
            observe("action", action=text)
        elif kind == 3:
            observe("insert", fact=text)
        elif kind == 4:
            observe("remove", fact=text)
        elif kind == 5:
            observe("goal_reached", fact=text)
        else:
            w = p.assertions[index].where
            if kind == 6:
                observe("timer", assertion=w.name, line=w.line, start=text, deadline=deadline / 1000)
            elif kind == 7:
                observe("assert_met", assertion=w.name, line=w.line, finish=text)
            else:
                observe("assert_violated", assertion=w.name, line=w.line, deadline=deadline / 1000)


__all__ = ["CProgram", "CVM", "built"]


def fault_of(program, robot: str, code: int, where: int, index: int, detail: int, value: int,
             time_ms: int, fact_text, capacity: int, work_budget: int,
             out_of_memory: str) -> VMFault:
    """A C VM's fault report as the VMFault the Python VM raises, worded as it
    words them (`fact_text()` gives the E202 fact; `where`: 1 a rule, 2 an
    assertion, else the host). Used by this engine and the firmware runner."""
    w = (program.rules[index].where if where == 1 else
         program.assertions[index].where if where == 2 else None)
    if code == 200:
        message = (f"integer overflow: {value} is outside the 32-bit range" if detail == 1
                   else _ARITH.get(detail, "arithmetic error"))
    elif code == 202:
        message = (f"fact store full: inserting {fact_text()} "
                   f"would exceed the capacity of {capacity} facts")
        w = w or Where("a fact from the host")
    elif code == 203:
        message = (f"work budget of {work_budget} steps per event exceeded "
                   "(the rules keep firing or matching without reaching quiescence)")
    else:
        message = out_of_memory
    return VMFault(f"E{code}", message, robot, w, time_ms)
