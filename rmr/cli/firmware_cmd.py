"""`rmr firmware`: one robot's firmware (the C VM core, the verifier and a
scripted host) cross-built for a microcontroller and run under its emulator.

    rmr firmware run PROGRAM --mcu cortex-m3|atmega328p [--seed S] [--json]
    rmr firmware size PROGRAM --mcu cortex-m3|atmega328p|all [--json]
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
from pathlib import Path

import click

from rmr.cli.base import FilePath
from rmr.cli.run_cmd import RunError, _limits, _report_faults, compile_source, report_result
from rmr.diagnostics.render import Renderer

MCU_NAMES = ("cortex-m3", "atmega328p", "atmega1284p")


def _program(path: str, renderer: Renderer):
    """(bytes, LoadedProgram of the reference VM) of an .rmr or .rmrb, verified."""
    from rmr.codegen.decode import decode
    from rmr.codegen.verify import BytecodeError
    from rmr.vm.errors import LoadError
    from rmr.vm.machine import LoadedProgram

    if path.endswith(".rmrb"):
        try:
            data = Path(path).read_bytes()
        except OSError as e:
            raise RunError("E207", f"cannot read {path}: {e.strerror}") from None
    else:
        data = compile_source(path, renderer)
    try:
        return data, LoadedProgram(decode(data))
    except BytecodeError as e:
        raise RunError(e.code, f"{path}: invalid bytecode: {e}") from None
    except LoadError as e:
        raise RunError("E201", f"{path}: {e}") from None


def _guard(fn):
    """FirmwareError / FleetError / RunError -> `error[E…]: message`, exit 1."""
    def wrapper(*args, **kwargs):
        from rmr.firmware.build import FirmwareError
        from rmr.fleet.fleet import FleetError
        try:
            code = fn(*args, **kwargs)
        except (RunError, FirmwareError, FleetError) as e:
            click.echo(f"error[{e.code}]: {e.message}" if e.code else e.message, err=True)
            sys.exit(1)
        sys.exit(code or 0)
    wrapper.__name__ = fn.__name__
    wrapper.__doc__ = fn.__doc__
    return wrapper


@click.group()
def firmware():
    """Cross-build one robot's firmware and run it on an emulated MCU."""


@firmware.command()
@click.argument("program", type=FilePath(dir_okay=False))
@click.option("--mcu", type=click.Choice(MCU_NAMES), required=True,
              help="cortex-m3 (QEMU lm3s6965evb) or atmega328p (simavr).")
@click.option("--seed", "-s", type=int, default=0, help="Seed of every random choice [0].")
@click.option("--until", type=float, default=None, help="Stop at this virtual time (seconds).")
@click.option("--profile", default=None, help="Robot profile giving the fact-store capacity [pibot].")
@click.option("--capacity", type=int, default=None, help="Fact-store capacity.")
@click.option("--work-budget", type=int, default=None, help="Matching/firing steps per event.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object, as `rmr run --json`.")
@click.option("--console", is_flag=True, help="Also print the firmware's raw console (stderr).")
@_guard
def run(program, mcu, seed, until, profile, capacity, work_budget, as_json, console):
    """Run PROGRAM (.rmr or .rmrb) as robot r1's firmware on an emulated MCU.

    Prints what `rmr run PROGRAM --robots 1` prints. Exit status 0 when the
    robot ran without a runtime error, 1 otherwise (or when the toolchain or
    emulator is missing, E118)."""
    from rmr.cli.run_cmd import DEFAULT_PROFILE
    from rmr.firmware.run import run_image
    from rmr.vm.machine import DEFAULT_CAPACITY, DEFAULT_WORK_BUDGET

    renderer = Renderer(color=not as_json and sys.stderr.isatty())
    if until is not None and not (math.isfinite(until) and until >= 0):
        raise RunError("E207", "--until is a time in seconds, a finite number >= 0")
    until_ms, cap, budget = _limits({}, until, capacity, work_budget, profile or DEFAULT_PROFILE)
    code, loaded = _program(program, renderer)
    fw = run_image(code, loaded, mcu, seed=seed, until_ms=until_ms, capacity=cap or DEFAULT_CAPACITY,
                   work_budget=budget or DEFAULT_WORK_BUDGET)
    if console:
        click.echo(fw.console.raw, err=True)
    report_result(fw.result, loaded, until_ms, as_json, show_all=False)   # as `rmr run` reports
    return _report_faults(fw.result, renderer)


@firmware.command()
@click.argument("program", type=FilePath(dir_okay=False))
@click.option("--mcu", type=click.Choice(MCU_NAMES + ("all",)), default="all", show_default=True)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@_guard
def size(program, mcu, as_json):
    """What PROGRAM's firmware takes on an MCU: flash and RAM per part.

    Builds the image; when the emulator is installed, also runs it to
    measure the program's plan, the VM's memory and the stack."""
    renderer = Renderer(color=sys.stderr.isatty())
    code, loaded = _program(program, renderer)
    names = ("cortex-m3", "atmega328p") if mcu == "all" else (mcu,)
    reports = [measure(code, loaded, name) for name in names]
    if as_json:
        click.echo(json.dumps(reports))
    else:
        for r in reports:
            print_size(r, program)
    return 0


def measure(code: bytes, loaded, mcu_name: str) -> dict:
    """A size report of one program's image on one MCU (see print_size)."""
    from rmr.firmware.build import MCUS, FirmwareError, emulator_missing, objects, size_of
    from rmr.firmware.run import run_image

    mcu = MCUS[mcu_name]
    core, host = objects(mcu)
    parts = {p.stem: size_of(mcu, [p]) for p in core + host}
    from rmr.firmware.run import strip_debug
    report = {"mcu": mcu.name, "flash": mcu.flash, "ram": mcu.ram, "pool": mcu.pool,
              "program_bytes": len(strip_debug(code)), "rules": len(loaded.rules),
              "predicates": len(loaded.names), "objects": {k: vars(v) for k, v in parts.items()}}
    report["parts"] = parts_of(report["objects"])
    report["without_verifier"] = _without_verifier(code, loaded, mcu)
    with tempfile.TemporaryDirectory(prefix="rmr-fw-size-") as tmp:
        try:
            if emulator_missing(mcu):
                from rmr.firmware.build import link
                from rmr.firmware.run import settings_for, strip_debug
                link(mcu, strip_debug(code), settings_for(loaded, 0, None, 4096, 100_000), Path(tmp))
                report["note"] = f"{emulator_missing(mcu)}: sizes only, nothing measured at run time"
                from rmr.firmware.build import map_sizes
                linked = map_sizes(Path(tmp) / "image.map")
                report["image"] = vars(size_of(mcu, [Path(tmp) / f"rmr-{mcu.name}.elf"]))
            else:
                fw = run_image(code, loaded, mcu.name, out_dir=Path(tmp), timeout=300)
                linked = fw.memory.pop("map")
                report["image"] = vars(fw.memory.pop("image"))
                report["run"] = fw.memory
        except FirmwareError as e:
            report["fits"] = False
            report["error"] = f"error[{e.code}]: {e.message}"
            if mcu.name == "atmega328p" and e.code == "E117":
                report["larger_avr"] = _on_larger_avr(code, loaded)
            return report
    report["fits"] = True
    report["linked"] = {k: vars(v) for k, v in linked.items()}
    report["parts"] = parts_of(report["linked"])
    return report


# The parts of an image, by object file stem (the rest: libraries).
PARTS = {"VM core": ("program", "store", "match", "exec"), "verifier": ("verify",),
         "host": ("host", "port_cm3", "port_avr", "port_native"), "program": ("image",)}


def parts_of(sizes: dict) -> dict:
    """{part: {"flash", "ram"}} of a {object stem: text/data/bss} table."""
    out = {name: {"flash": 0, "ram": 0} for name in (*PARTS, "libraries")}
    for stem, v in sizes.items():
        part = next((n for n, stems in PARTS.items() if stem in stems), "libraries")
        out[part]["flash"] += v["text"] + v["data"]
        out[part]["ram"] += v["data"] + v["bss"]
    return out


def _without_verifier(code: bytes, loaded, mcu) -> dict:
    """The same image linked with the verifier left out (the host verified the bytes)."""
    from rmr.firmware.build import FirmwareError, link, map_sizes, size_of, without_verifier
    from rmr.firmware.run import settings_for, strip_debug
    lean = without_verifier(mcu)
    with tempfile.TemporaryDirectory(prefix="rmr-fw-size-") as tmp:
        try:
            elf = link(lean, strip_debug(code), settings_for(loaded, 0, None, 4096, 100_000), Path(tmp))
        except FirmwareError as e:
            return {"fits": False, "error": f"error[{e.code}]: {e.message}"}
        linked = {k: vars(v) for k, v in map_sizes(Path(tmp) / "image.map").items()}
        return {"fits": True, "image": vars(size_of(lean, [elf])), "parts": parts_of(linked)}


def _on_larger_avr(code: bytes, loaded) -> dict:
    """What the same 8-bit build needs at run time, measured on the ATmega1284P."""
    from rmr.firmware.build import MCUS, FirmwareError, emulator_missing
    from rmr.firmware.run import run_image
    if emulator_missing(MCUS["atmega1284p"]):
        return {"error": emulator_missing(MCUS["atmega1284p"])}
    try:
        fw = run_image(code, loaded, "atmega1284p", timeout=300)
    except FirmwareError as e:
        return {"error": f"error[{e.code}]: {e.message}"}
    fw.memory.pop("map", None)
    image = fw.memory.pop("image")
    return {"image": vars(image), "run": fw.memory,
            "fault": fw.result.robots[0].fault.code if fw.result.robots[0].fault else None}


def print_size(r: dict, program: str) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console(highlight=False, soft_wrap=True)
    title = (f"{program} on {r['mcu']}: {r['flash'] // 1024} KB flash, {r['ram'] // 1024} KB RAM; "
             f"bytecode {r['program_bytes']} bytes, {r['rules']} rules, {r['predicates']} predicates")
    table = Table(title=title)
    for col in ("part", "flash", "RAM", "what"):
        table.add_column(col, justify="left" if col in ("part", "what") else "right")
    parts = r["parts"]
    what = {"VM core": "program.c store.c match.c exec.c", "verifier": "verify.c",
            "host": "host.c + port (event queue, console, pool)", "program": "image.c: bytecode + settings",
            "libraries": "libgcc (soft float, 64-bit division), libc"}
    for name in ("VM core", "verifier", "host", "program", "libraries"):
        if "linked" not in r and name in ("program", "libraries"):
            table.add_row(name, "-", "-", what[name] + " (not linked)")
            continue
        table.add_row(name, str(parts[name]["flash"]), str(parts[name]["ram"]), what[name])
    core = parts["VM core"]["flash"] + parts["verifier"]["flash"]
    table.add_row("[bold]VM core + verifier[/bold]", f"[bold]{core}[/bold]",
                  str(parts["VM core"]["ram"] + parts["verifier"]["ram"]), "")
    if "image" in r:
        i = r["image"]
        table.add_row("[bold]image[/bold]", str(i["text"] + i["data"]), str(i["data"] + i["bss"]),
                      "as linked (RAM: static data, pool included)")
    console.print(table)
    if "linked" not in r:
        console.print("(object sizes before the linker's garbage collection)")
    lean = r.get("without_verifier")
    if lean and lean.get("fits"):
        lp = lean["parts"]
        console.print(f"verifier left out (-DRMR_NO_VERIFY; the host verifies the bytecode when it builds "
                      f"the image): VM core {lp['VM core']['flash'] + lp['verifier']['flash']} bytes of flash, "
                      f"image {lean['image']['text'] + lean['image']['data']}")
    elif lean:
        console.print(f"verifier left out (-DRMR_NO_VERIFY): {lean['error']}")
    if not r["fits"]:
        console.print(f"[red]{r['error']}[/red]")
    run = r.get("run")
    if run:
        _print_run(console, "measured at run time", run)
    if r.get("note"):
        console.print(r["note"])
    big = r.get("larger_avr")
    if big:
        if "run" in big:
            _print_run(console, "the same build on an ATmega1284P (16 KB RAM)", big["run"])
            if big.get("fault"):
                console.print(f"  the VM stopped with {big['fault']}")
        else:
            console.print(f"the same build on an ATmega1284P: {big['error']}")


def _print_run(console, lead: str, run: dict) -> None:
    per_rule = run["plan_rules"] // run["rules"] if run.get("rules") else 0
    console.print(f"{lead}: program plan {run['plan']} bytes ({per_rule} per rule), VM fixed part "
                  f"{run['vm_fixed']} bytes, VM memory used {run['used']} bytes of a "
                  f"{run['arena']}-byte arena, ~{run['bytes_per_fact']} bytes per stored fact"
                  + (f", stack high-water {run['stack']} bytes" if "stack" in run else ""))
    if "stack" in run:
        console.print(f"  RAM besides the arena: plan + stack = {run['plan'] + run['stack']} bytes")
