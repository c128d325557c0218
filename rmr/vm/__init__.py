"""The reference VM: one robot's fact database, rule selection, actions and
time assertions, executing a verified node program (`rmr.codegen.ir`, as the
decoder returns it from `.rmrb`) — never the AST.

    machine.py  VM and LoadedProgram: compute_predicate / select_one_rule / fire,
                host API (insert_fact, retract_fact, complete_action,
                take_outputs, fire_timers, next_deadline)
    plan.py     load time: bodies -> matching plans, the indexes they need
    code.py     load time: stack code -> closures
    store.py    the fact store: multisets, sets, access-pattern indexes
    values.py   int32 / binary32 arithmetic, SplitMix64 PRNG, RMR printing
    errors.py   VMFault (E2xx), Where

May import: rmr.codegen.ir. Nothing in rmr.vm imports the parser or checker.
"""

from rmr.vm.errors import LoadError, VMFault, Where
from rmr.vm.machine import VM, LoadedProgram, Output

__all__ = ["LoadError", "LoadedProgram", "Output", "VM", "VMFault", "Where"]
