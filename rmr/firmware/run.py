"""Running one robot's firmware image on an emulated MCU, and reading its
console back into the logical fleet's result (rmr.fleet.fleet.RunResult),
so that `rmr firmware run` prints what `rmr run --robots 1` prints.

The console protocol is host.c's (one line per event, words in hex).
"""

from __future__ import annotations

import re
import struct
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from rmr.firmware.build import (MCUS, FirmwareError, HostSettings, Mcu, emulator_missing, link, map_sizes,
                                size_of, without_verifier)
from rmr.fleet.fleet import (Fleet, FleetConfig, RobotReport, RunResult, goal_report,
                             unimplemented_warning)
from rmr.fleet.network import NetworkStats
from rmr.fleet.world import DEFAULT_WORLD
from rmr.vm.cengine import fault_of
from rmr.vm.errors import VMFault
from rmr.vm.machine import LoadedProgram
from rmr.vm.values import Text, robot_seed

ROBOT = "r1"
_F32 = struct.Struct("<f")
_ANSI = re.compile(r"\x1b\[[0-9;]*m")


@dataclass
class Console:
    """What the image printed, parsed."""
    lines: list[list[str]] = field(default_factory=list)
    raw: str = ""

    def tagged(self, tag: str) -> list[list[str]]:
        return [parts[1:] for parts in self.lines if parts[0] == tag]


@dataclass
class FirmwareRun:
    result: RunResult
    console: Console
    elf: Path
    memory: dict                  # plan, arena, vm_fixed, bytes_per_fact, used (bytes)


class _Words:
    """Words <-> values by the predicates' argument types, as the C engine numbers symbols."""

    def __init__(self, program: LoadedProgram) -> None:
        self.strings = list(program.ir.strings)
        self.types = program.types
        self.robot = self.strings.index(ROBOT) if ROBOT in self.strings else len(self.strings)

    def value(self, t: str, w: int):
        if t == "int":
            return w - (1 << 32) if w & 0x80000000 else w
        if t == "float":
            return _F32.unpack(struct.pack("<I", w))[0]
        if t == "bool":
            return bool(w)
        name = ROBOT if w == self.robot else self.strings[w] if w < len(self.strings) else f"#{w}"
        return Text(name) if t == "string" else name

    def fact(self, pred: int, words) -> tuple:
        return tuple(self.value(t, w) for t, w in zip(self.types[pred], words))


def settings_for(program: LoadedProgram, seed: int, until_ms: int | None, capacity: int,
                 work_budget: int, trace: bool = True) -> HostSettings:
    """The host settings that make the image behave as robot r1 of `rmr run --robots 1`."""
    moveto = program.pred_by_name.get("moveto")
    return HostSettings(seed=robot_seed(seed, 0), until_ms=until_ms, capacity=capacity,
                        work_budget=work_budget, robot=_Words(program).robot,
                        moveto_ms=DEFAULT_WORLD.travel_ms(None, ""), moveto_pred=moveto, trace=trace)


def emulate(mcu: Mcu, elf: Path, timeout: float = 120.0) -> Console:
    missing = emulator_missing(mcu)
    if missing:
        raise FirmwareError("E118", missing)
    try:
        r = subprocess.run([*mcu.emulator, str(elf)], capture_output=True, text=True, timeout=timeout,
                           errors="replace")
    except subprocess.TimeoutExpired:
        raise FirmwareError("E119", f"the {mcu.name} emulator did not finish within {timeout:g} s") from None
    text = r.stdout + "\n" + r.stderr            # QEMU writes semihosting output to stderr
    console = Console(raw=text)
    for raw in text.splitlines():
        s = _ANSI.sub("", raw).strip()
        if mcu.emulator[:1] == ("simavr",) and s.endswith("."):
            s = s[:-1]                            # simavr shows the newline as '.'
        parts = s.split()
        if parts and len(parts[0]) == 1 and parts[0] in "MLRADWEHFSNXKG":
            console.lines.append(parts)
    if not console.tagged("N") and not console.tagged("L") and not console.tagged("H"):
        raise FirmwareError("E119", f"the {mcu.name} image stopped without a final report "
                                    f"(exit {r.returncode}):\n{text.strip()[-1500:]}")
    return console


def _fault(program: LoadedProgram, words: _Words, f: list[int], capacity: int, work_budget: int) -> VMFault:
    code, where, index, detail, value, time_ms, pred = f[:7]
    return fault_of(program, ROBOT, code, where, index, detail, value, time_ms,
                    lambda: program.fact_text(pred, words.fact(pred, f[7:])), capacity,
                    work_budget, "the VM ran out of memory (the firmware's arena)")


def result_of(program: LoadedProgram, console: Console, seed: int, capacity: int,
              work_budget: int) -> RunResult:
    """The fleet's RunResult for robot r1, from the image's console."""
    try:
        return _result_of(program, console, seed, capacity, work_budget)
    except (ValueError, IndexError, KeyError) as e:
        raise FirmwareError("E119", f"the firmware's console is unreadable ({e}):\n"
                                    f"{console.raw.strip()[-1500:]}") from None


def _result_of(program: LoadedProgram, console: Console, seed: int, capacity: int,
               work_budget: int) -> RunResult:
    words = _Words(program)
    load = console.tagged("L")
    if load:
        code = int(load[0][0])
        raise FirmwareError("E117" if code == 231 else f"E{code}",
                            "the program does not fit the firmware's memory pool" if code == 231
                            else f"the firmware refused the program (E{code})")
    limit = console.tagged("H")
    if limit:
        raise FirmwareError("E117", f"the firmware host's {limit[0][0]} limit was exceeded")
    actions, warnings, warned, fault, unimplemented = [], [], set(), None, []
    moveto = program.pred_by_name.get("moveto")
    for parts in console.lines:
        tag, rest = parts[0], parts[1:]
        if tag == "A":
            t, pred = int(rest[0]), int(rest[1])
            fact = words.fact(pred, [int(x, 16) for x in rest[2:]])
            actions.append({"t": t / 1000, "action": program.fact_text(pred, fact)})
            if pred != moveto:
                name = program.names[pred]
                if name not in warned:
                    warned.add(name)
                    unimplemented.append(name)
                    warnings.append(unimplemented_warning(name, Fleet.HOST_NAME))
        elif tag == "W":
            pred = int(rest[1])
            fact = words.fact(pred, [int(x, 16) for x in rest[2:]])
            key = f"send:{fact[0]}"
            if key not in warned:
                warned.add(key)
                warnings.append(f"robot {ROBOT} sent {program.fact_text(pred, fact)} to {fact[0]}, "
                                "which is not in the fleet; it was dropped")
        elif tag == "E":
            nums = [int(x) for x in rest[:7]] + [int(x, 16) for x in rest[7:]]
            fault = _fault(program, words, nums, capacity, work_budget)
    facts = []
    for pred_s, copies, *ws in console.tagged("F"):
        pred = int(pred_s)
        if program.generated[pred]:
            continue
        text = ("!" if program.persistent[pred] else "") + program.fact_text(
            pred, words.fact(pred, [int(x, 16) for x in ws]))
        facts.extend([text] * int(copies))
    counts = {int(a): (int(m), int(v), int(p)) for a, m, v, p in console.tagged("S")}
    assertions = []
    for a in program.assertions:
        met, violated, pending = counts.get(a.id, (0, 0, 0))
        assertions.append({"assertion": a.where.name, "line": a.where.line, "text": a.where.text,
                           "met": met, "violated": violated, "pending": pending})
    firings, events, end_ms, _, hit_limit = (int(x) for x in console.tagged("N")[-1][:5])
    open_goals = {int(g[0]) for g in console.tagged("G")}
    robot = RobotReport(ROBOT, facts, actions, firings, fault,
                        goal_report(program, ROBOT, open_goals))
    return RunResult(seed, [robot], assertions, NetworkStats().as_dict(), end_ms, warnings, events,
                     [fault] if fault else [], unimplemented, bool(hit_limit))


def strip_debug(code: bytes) -> bytes:
    """The same program without its DEBUG_* sections."""
    import dataclasses

    from rmr.codegen.decode import decode
    from rmr.codegen.encode import encode
    ir = decode(code)
    return code if ir.debug is None else encode(dataclasses.replace(ir, debug=None))


def check_fleet(program: LoadedProgram) -> None:
    """The logical fleet's checks for a one-robot run (E206 robots, E204 areas)."""
    Fleet(program, FleetConfig(robots=(ROBOT,)))


def run_image(code: bytes, program: LoadedProgram, mcu_name: str, seed: int = 0,
              until_ms: int | None = None, capacity: int = 4096, work_budget: int = 100_000,
              out_dir: Path | None = None, timeout: float = 120.0, verifier: bool = True) -> FirmwareRun:
    """Run `code` as robot r1's firmware. The image carries the program without
    its debug sections (they only name things; the robot runs the same), the
    reference program here supplies the names for the report. `verifier=False`:
    the image without the C verifier (the host verifies the bytes instead)."""
    mcu = MCUS[mcu_name] if verifier else without_verifier(MCUS[mcu_name])
    check_fleet(program)
    settings = settings_for(program, seed, until_ms, capacity, work_budget)
    code = strip_debug(code)
    with tempfile.TemporaryDirectory(prefix="rmr-fw-") as tmp:
        where = out_dir or Path(tmp)
        elf = link(mcu, code, settings, where)
        console = emulate(mcu, elf, timeout)
        result = result_of(program, console, seed, capacity, work_budget)
        mem = console.tagged("M")
        memory = {}
        if mem:
            plan, arena, fixed, per_fact, rule_bytes = (int(x) for x in mem[0][:5])
            memory = {"plan": plan, "arena": arena, "vm_fixed": fixed, "bytes_per_fact": per_fact,
                      "plan_rules": rule_bytes, "rules": len(program.rules),
                      "used": int(console.tagged("N")[-1][3])}
            stack = console.tagged("K")
            if stack:
                memory["stack"] = int(stack[-1][0])
        memory["map"] = map_sizes(where / "image.map") if (where / "image.map").exists() else {}
        memory["image"] = size_of(mcu, [elf])
        free = mcu.ram - memory["image"].ram
        if memory.get("stack", 0) >= free - 16:       # the painted gap is gone: it overflowed
            raise FirmwareError("E117", f"the stack ({memory['stack']} bytes) overran the "
                                        f"{free} bytes of RAM the image leaves free on the {mcu.name}")
        return FirmwareRun(result, console, elf if out_dir else Path(elf.name), memory)
