"""The two engines that run `.rmrb`, behind one interface.

    py  the reference VM (rmr.vm.machine): readable, always available
    c   the C VM (rmr/vm/c, the extension rmr.vm._cvm): the firmware's core,
        the default when the extension is built

Both give the same trace for the same bytecode, seed and host events
(docs/runtime.md). Hosts (the logical fleet, the physical host, benchmarks)
create VMs only through this module:

    program = load_program(engine, code)          # verified, shared by a fleet
    vm = new_vm(engine_of(program), program, "r1", seed)

A loaded program of either engine has the attributes of
rmr.vm.machine.LoadedProgram (names, types, pred_by_name, fact_text, ...);
a VM has the public interface of rmr.vm.machine.VM.
"""

from __future__ import annotations

from rmr.vm.machine import DEFAULT_CAPACITY, DEFAULT_WORK_BUDGET, VM, LoadedProgram

ENGINES = ("c", "py")


def _cvm():
    """The C extension module, or None when it was not built."""
    try:
        from rmr.vm import cengine
    except ImportError:
        return None
    return cengine if cengine.built() else None


def available(engine: str) -> bool:
    if engine == "py":
        return True
    if engine == "c":
        return _cvm() is not None
    return False


def default_engine() -> str:
    """"c" when the extension is built, else "py"."""
    return "c" if available("c") else "py"


def unavailable_reason(engine: str) -> str:
    if engine not in ENGINES:
        return f"unknown engine {engine!r} (engines: {', '.join(ENGINES)})"
    return ("the C engine was not built (no C compiler when rmr was installed); "
            "reinstall with gcc available, or use --engine py")


def load_program(engine: str, code: bytes, ir_program=None):
    """Verified bytecode -> a program ready to run, shared by a fleet's VMs.
    `ir_program`: the decoded IR when the caller already has it. Raises
    rmr.codegen.verify.BytecodeError (E1xx) or rmr.vm.LoadError."""
    if ir_program is None:
        from rmr.codegen.decode import decode
        ir_program = decode(code)
    if engine == "py":
        return LoadedProgram(ir_program)
    if engine == "c":
        cvm = _cvm()
        if cvm is None:
            raise ValueError(unavailable_reason("c"))
        return cvm.CProgram(code, ir_program)
    raise ValueError(unavailable_reason(engine))


def engine_of(program) -> str:
    """The engine a loaded program belongs to."""
    return getattr(program, "engine", "py")


def new_vm(engine: str, program, robot: str, seed: int, *, capacity: int = DEFAULT_CAPACITY,
           work_budget: int = DEFAULT_WORK_BUDGET, observe=None):
    """One robot's VM running `program` (loaded by the same engine)."""
    if engine != engine_of(program):
        raise ValueError(f"a program loaded by the {engine_of(program)} engine "
                         f"cannot run on the {engine} engine")
    if engine == "py":
        return VM(program, robot, seed, capacity=capacity, work_budget=work_budget,
                  observe=observe)
    return _cvm().CVM(program, robot, seed, capacity=capacity, work_budget=work_budget,
                      observe=observe)


__all__ = ["ENGINES", "available", "default_engine", "engine_of", "load_program", "new_vm",
           "unavailable_reason"]
