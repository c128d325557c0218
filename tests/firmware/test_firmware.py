"""The firmware image gives the same run as the logical fleet's robot r1:
the same final facts, actions, firings and assertion counts (the whole
`rmr run --robots 1 --json`), natively (also under ASan/UBSan) and on the
emulated Cortex-M3; the ATmega328P either runs it the same way or refuses
cleanly (E117) when the image does not fit."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import pytest
from hypothesis import given, settings

from rmr.codegen.decode import decode
from rmr.codegen.encode import encode
from rmr.firmware.build import MCUS, FirmwareError, emulator_missing, toolchain_missing
from rmr.firmware.run import run_image
from rmr.fleet.fleet import Fleet, FleetConfig, FleetError
from rmr.vm.errors import LoadError
from rmr.vm.machine import LoadedProgram
from tests.codegen.irgen import ir_programs
from tests.codegen.support import ROOT, compile_rel

SAMPLES = sorted((ROOT / "samples").glob("*.rmr"))
PROGRAMS = SAMPLES + sorted(p for p in (ROOT / "tests" / "programs").rglob("*.rmr")
                            if not p.name.startswith("_") and compile_rel(p).ok)


def reference(program: LoadedProgram, seed: int = 0, until_ms=None) -> dict | str:
    """`rmr run --robots 1 --json` of the reference VM, or the E-code it stops with."""
    try:
        return Fleet(program, FleetConfig(robots=("r1",), seed=seed, until_ms=until_ms)).run().as_json()
    except FleetError as e:
        return e.code


def firmware(code: bytes, program: LoadedProgram, mcu: str, seed: int = 0, until_ms=None) -> dict | str:
    try:
        return run_image(code, program, mcu, seed=seed, until_ms=until_ms).result.as_json()
    except FleetError as e:
        return e.code


def need(mcu: str, emulator: bool = True) -> None:
    why = toolchain_missing(MCUS[mcu]) or (emulator and emulator_missing(MCUS[mcu]))
    if why:
        pytest.skip(why)


def loaded(path):
    c = compile_rel(path)
    assert c.ok
    return c.bytecode, LoadedProgram(decode(c.bytecode))


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: str(p.relative_to(ROOT)))
def test_native_image_runs_like_the_fleet(path):
    need("native")
    code, program = loaded(path)
    assert firmware(code, program, "native") == reference(program)


@pytest.mark.parametrize("path", SAMPLES, ids=lambda p: p.name)
def test_native_image_under_sanitizers(path):
    need("native-asan")
    code, program = loaded(path)
    assert firmware(code, program, "native-asan", seed=7) == reference(program, seed=7)


@pytest.mark.parametrize("path", SAMPLES, ids=lambda p: p.name)
def test_cortex_m3_image_under_qemu_runs_like_the_fleet(path):
    need("cortex-m3")
    code, program = loaded(path)
    fw = firmware(code, program, "cortex-m3")
    ref = reference(program)
    assert fw == ref
    if isinstance(ref, dict):
        assert fw["robots"][0]["facts"] == ref["robots"][0]["facts"]


RANDOM = """
type action beep(robot, int).
pick(R, 1). pick(R, 2). pick(R, 3). pick(R, 4). pick(R, 5).
?chosen(R, 4).
pick(R, X) -o chosen(R, X), beep(R, X).
chosen(R, X), chosen(R, Y), X < Y -o chosen(R, Y).
assert(chosen(R, X), !done(R), 2, beep(R, 0)).
"""


@pytest.mark.parametrize("seed", [1, 2, 3, 12345])
@pytest.mark.parametrize("mcu", ["native", "cortex-m3"])
def test_seeds_and_until_give_the_fleet_s_draws(mcu, seed):
    need(mcu)
    from rmr.codegen.driver import compile_source
    c = compile_source(RANDOM, "random.rmr")
    assert c.ok
    program = LoadedProgram(decode(c.bytecode))
    for until in (0, 1500, None):
        fw = firmware(c.bytecode, program, mcu, seed=seed, until_ms=until)
        assert fw == reference(program, seed, until)
    assert fw["robots"][0]["facts"] == ["chosen(r1, 5)"] and fw["assertions"][0]["violated"] == 5


def test_atmega328p_runs_the_moveto_sample_or_refuses_cleanly():
    need("atmega328p")
    code, program = loaded(ROOT / "samples" / "s_to_t_moveto.rmr")
    try:
        fw = firmware(code, program, "atmega328p")
    except FirmwareError as e:
        assert e.code == "E117" and "does not fit" in e.message
    else:
        assert fw == reference(program)


@pytest.mark.parametrize("path", SAMPLES, ids=lambda p: p.name)
def test_avr_image_under_simavr_runs_like_the_fleet(path):
    """The 8-bit build (16-bit int and pointers) on the ATmega1284P, 16 KB RAM
    (a 12.5 KB pool for plan and arena): every sample gives the fleet's result."""
    need("atmega1284p")
    code, program = loaded(path)
    assert firmware(code, program, "atmega1284p") == reference(program)


def rmr(*args):
    return subprocess.run([sys.executable, "-m", "rmr.cli.rmr", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=600)


def test_cli_run_json_equals_rmr_run():
    need("cortex-m3")
    sample = "samples/time_assertion.rmr"
    fw = rmr("firmware", "run", sample, "--mcu", "cortex-m3", "--json")
    ref = rmr("run", sample, "--robots", "1", "--json", "--engine", "py")
    assert fw.returncode == ref.returncode == 0, fw.stderr
    assert json.loads(fw.stdout) == json.loads(ref.stdout)
    table = rmr("firmware", "run", sample, "--mcu", "cortex-m3")
    assert table.returncode == 0 and "final facts" in table.stdout and "online(r1, l1)" in table.stdout


def test_cli_refusals_are_coded():
    r = rmr("firmware", "run", "samples/token_ring.rmr", "--mcu", "cortex-m3")
    assert r.returncode == 1 and "E206" in r.stderr
    r = rmr("firmware", "run", "no/such.rmr", "--mcu", "cortex-m3")
    assert r.returncode == 1 and "E207" in r.stderr
    r = rmr("firmware", "run", "samples/countdown.rmr", "--mcu", "pdp11")
    assert r.returncode == 2
    for until in ("nan", "inf", "-1"):
        r = rmr("firmware", "run", "samples/countdown.rmr", "--mcu", "cortex-m3", "--until", until)
        assert r.returncode == 1 and "E207" in r.stderr


def test_cli_size_reports_the_vm_core():
    need("cortex-m3", emulator=False)
    r = rmr("firmware", "size", "samples/s_to_t_moveto.rmr", "--mcu", "cortex-m3", "--json")
    assert r.returncode == 0, r.stderr
    (report,) = json.loads(r.stdout)
    assert report["mcu"] == "cortex-m3" and report["fits"]
    assert {"verify", "exec", "match", "program", "store"} <= set(report["linked"])
    assert report["image"]["text"] < report["flash"]
    if shutil.which("qemu-system-arm"):
        assert report["run"]["plan"] > 0 and report["run"]["stack"] > 0


def test_E118_missing_toolchain_is_reported(tmp_path):
    env = {"PATH": str(tmp_path), "HOME": str(tmp_path)}
    r = subprocess.run([sys.executable, "-m", "rmr.cli.rmr", "firmware", "run", "samples/countdown.rmr",
                        "--mcu", "cortex-m3"], capture_output=True, text=True, cwd=ROOT, env=env, timeout=120)
    assert r.returncode == 1 and "E118" in r.stderr and "arm-none-eabi-gcc" in r.stderr


def test_E119_an_image_without_a_final_report(tmp_path):
    from rmr.firmware.run import emulate
    silent = tmp_path / "silent"
    silent.write_text("#!/bin/sh\necho booted\n")
    silent.chmod(0o755)
    with pytest.raises(FirmwareError) as e:
        emulate(MCUS["native"], silent)
    assert e.value.code == "E119" and "without a final report" in e.value.message


@settings(max_examples=25)
@given(ir_programs().map(encode))
def test_native_image_runs_generated_programs_like_the_fleet(code):
    """The host's event order (actions, self-sends, timers, faults) on random programs."""
    need("native")
    try:
        program = LoadedProgram(decode(code))
    except LoadError:
        return
    try:
        ref = Fleet(program, FleetConfig(robots=("r1",), until_ms=5000, capacity=512,
                                         work_budget=20000)).run().as_json()
    except FleetError as e:
        ref = e.code
    try:
        fw = run_image(code, program, "native", until_ms=5000, capacity=512,
                       work_budget=20000).result.as_json()
    except FleetError as e:
        fw = e.code
    if isinstance(fw, dict) and fw["robots"][0].get("error", {}).get("code") == "E231":
        # the firmware's arena is fixed (1 MB here), the fleet's VM grows: outputs piling up
        # within one event can exhaust it first; then it stops earlier, never later
        assert fw["robots"][0]["firings"] <= ref["robots"][0]["firings"]
        return
    assert fw == ref


@pytest.mark.parametrize("mcu", ["native", "cortex-m3", "atmega1284p"])
def test_wide_facts_cross_the_console_whole(mcu):
    """A fact of 12 words prints as one console line longer than the host's buffer."""
    need(mcu)
    from rmr.codegen.driver import compile_source
    c = compile_source("big(R, -1111111, 2222222, 3333333, 4444444, 5555555, 6666666, 7777777, "
                       "8888888, 9999999, 1.5, true).\n", "big.rmr")
    program = LoadedProgram(decode(c.bytecode))
    fw = firmware(c.bytecode, program, mcu)
    assert fw == reference(program)
    assert fw["robots"][0]["facts"] == ["big(r1, -1111111, 2222222, 3333333, 4444444, 5555555, 6666666, "
                                        "7777777, 8888888, 9999999, 1.5, true)"]


def test_cli_size_on_the_atmega328p_says_what_is_missing():
    need("atmega328p", emulator=False)
    r = rmr("firmware", "size", "samples/countdown.rmr", "--mcu", "atmega328p", "--json")
    assert r.returncode == 0, r.stderr
    (report,) = json.loads(r.stdout)
    core = sum(report["objects"][k]["text"] for k in ("verify", "exec", "match", "program", "store"))
    if report["fits"]:
        assert report["image"]["text"] + report["image"]["data"] <= report["flash"]
    else:
        assert "E117" in report["error"] and "flash short by" in report["error"] and core > 0
        if shutil.which("simavr"):       # then measured on the larger AVR
            assert report["larger_avr"]["run"]["plan"] > 0


# ------------------------------------------------------------ footprint targets (issue #10)
# Size checks, not timings: the linked image's parts and what the image measured
# on the emulated MCU (plan, stack). Targets: the Cortex-M3 VM core at most 16 KB
# of flash and 1 KB of RAM besides the arena; on the ATmega328P the VM plus
# samples/s_to_t_moveto.rmr within 32 KB of flash and 2 KB of RAM.
KB = 1024


def _size_report(mcu: str) -> dict:
    from rmr.cli.firmware_cmd import measure
    code, program = loaded(ROOT / "samples" / "s_to_t_moveto.rmr")
    return measure(code, program, mcu)


@pytest.fixture(scope="module")
def cm3_report():
    need("cortex-m3")
    return _size_report("cortex-m3")


def test_cortex_m3_size_report_has_every_part(cm3_report):
    r = cm3_report
    assert r["fits"] and set(r["parts"]) == {"VM core", "verifier", "host", "program", "libraries"}
    parts = sum(p["flash"] for p in r["parts"].values())
    # the rest: the vector table (64 bytes) and alignment fill, in no object's .text
    assert parts <= r["image"]["text"] + r["image"]["data"] <= parts + 128
    assert r["parts"]["program"]["flash"] >= r["program_bytes"]
    assert r["run"]["plan_rules"] > 0 and r["run"]["plan_rules"] < r["run"]["plan"]
    lean = r["without_verifier"]
    assert lean["fits"] and lean["parts"]["verifier"]["flash"] < r["parts"]["verifier"]["flash"]


def test_cortex_m3_core_without_the_verifier_is_within_16_kb(cm3_report):
    lean = cm3_report["without_verifier"]["parts"]
    assert lean["VM core"]["flash"] + lean["verifier"]["flash"] <= 16 * KB
    assert lean["VM core"]["ram"] == 0 and cm3_report["parts"]["VM core"]["ram"] == 0   # no static data


@pytest.mark.xfail(strict=True, reason="open: the core with the verifier is ~21.5 KB on the Cortex-M3")
def test_cortex_m3_core_with_the_verifier_is_within_16_kb(cm3_report):
    parts = cm3_report["parts"]
    assert parts["VM core"]["flash"] + parts["verifier"]["flash"] <= 16 * KB


@pytest.mark.xfail(strict=True, reason="open: the plan (~1.3 KB) and the stack (~0.9 KB) exceed 1 KB")
def test_cortex_m3_core_ram_besides_the_arena_is_within_1_kb(cm3_report):
    run = cm3_report["run"]
    assert run["plan"] + run["stack"] + cm3_report["parts"]["VM core"]["ram"] <= 1 * KB


def test_the_image_without_the_verifier_refuses_bytes_that_do_not_verify(tmp_path):
    need("native", emulator=False)
    from rmr.firmware.build import link, without_verifier
    from rmr.firmware.run import settings_for, strip_debug
    code, program = loaded(ROOT / "samples" / "countdown.rmr")
    bad = bytearray(strip_debug(code))
    bad[4] ^= 0xFF                                   # the header's version/flags: the verifier says no
    with pytest.raises(FirmwareError) as e:
        link(without_verifier(MCUS["native"]), bytes(bad), settings_for(program, 0, None, 64, 1000), tmp_path)
    assert e.value.code.startswith("E1")


@pytest.mark.parametrize("mcu", ["native", "cortex-m3"])
def test_the_image_without_the_verifier_runs_like_the_fleet(mcu):
    need(mcu)
    code, program = loaded(ROOT / "samples" / "s_to_t_moveto.rmr")
    assert run_image(code, program, mcu, verifier=False).result.as_json() == reference(program)


@pytest.mark.xfail(strict=True, reason="open: the AVR image is ~61 KB of code and needs ~5 KB of RAM")
def test_atmega328p_image_of_the_moveto_sample_fits_32_kb_and_2_kb():
    need("atmega328p", emulator=False)
    r = _size_report("atmega328p")
    assert r["fits"]
    assert r["image"]["text"] + r["image"]["data"] <= 32 * KB
    assert r["image"]["data"] + r["image"]["bss"] + r["run"]["stack"] <= 2 * KB
