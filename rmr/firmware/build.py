"""Cross-building a robot's firmware image: the C VM core + verifier
(rmr/vm/c), the scripted host (host.c), an MCU port and one program.

The VM and host objects are compiled once per MCU and source state into a
cache directory; an image is then one generated C file (the program's bytes
and the host settings, image.c) linked with them.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

HERE = Path(__file__).resolve().parent
VM_C = HERE.parent / "vm" / "c"


class FirmwareError(Exception):
    """A firmware build or run failed; `code` is a registered E11x code."""

    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code = code
        self.message = message


@dataclass(frozen=True)
class Mcu:
    name: str
    cc: str
    size_tool: str
    cflags: tuple[str, ...]
    ldflags: tuple[str, ...]
    port: str
    flash: int                  # bytes of program memory
    ram: int                    # bytes of data memory
    pool: int                   # bytes of the static pool: plan + arena
    events: int                 # host event queue
    arity: int                  # words per queued fact
    emulator: tuple[str, ...]   # command before the ELF path
    packages: str               # Debian packages providing cc and emulator
    defines: tuple[str, ...] = field(default=())


MCUS: dict[str, Mcu] = {
    "cortex-m3": Mcu(
        "cortex-m3", "arm-none-eabi-gcc", "arm-none-eabi-size",
        ("-Os", "-std=c99", "-mthumb", "-mcpu=cortex-m3", "-ffunction-sections", "-fdata-sections",
         "-ffreestanding", "-fno-common"),
        ("-nostartfiles", "--specs=nano.specs", f"-T{HERE / 'cm3.ld'}", "-Wl,--gc-sections"),
        "port_cm3.c", 256 * 1024, 64 * 1024, 48 * 1024, 32, 32,
        ("qemu-system-arm", "-M", "lm3s6965evb", "-nographic", "-monitor", "none", "-serial", "none",
         "-semihosting-config", "enable=on,target=native", "-kernel"),
        "gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm",
        ("-DRMR_VERIFY_NO_MESSAGES",)),
    "atmega328p": Mcu(
        "atmega328p", "avr-gcc", "avr-size",
        ("-Os", "-std=gnu99", "-mmcu=atmega328p", "-ffunction-sections", "-fdata-sections",
         "-fno-common", "-mcall-prologues", "-fno-inline-small-functions",
         "-fno-inline-functions-called-once", "-mstrict-X", "-fno-tree-loop-optimize",
         "-fno-move-loop-invariants",            # the smallest code avr-gcc 5 makes of the core
         "-fno-ivopts"),                         # gnu99: tables in flash (__flash); avr-gcc 5 ICEs with ivopts
        ("-mmcu=atmega328p", "-Wl,--gc-sections"),
        "port_avr.c", 32 * 1024, 2 * 1024, 640, 6, 6,
        ("simavr", "-m", "atmega328p", "-f", "16000000"),
        "gcc-avr avr-libc simavr",
        ("-DRMR_VERIFY_NO_MESSAGES",)),
}
# The same AVR core with 128 KB flash and 16 KB RAM: where an image too
# large for the ATmega328P still runs, to check the 8-bit build and to
# measure what it needs.
MCUS["atmega1284p"] = Mcu(
    "atmega1284p", "avr-gcc", "avr-size",
    tuple(f.replace("atmega328p", "atmega1284p") for f in MCUS["atmega328p"].cflags),
    ("-mmcu=atmega1284p", "-Wl,--gc-sections"),
    "port_avr.c", 128 * 1024, 16 * 1024, 12 * 1024 + 512, 8, 8,
    ("simavr", "-m", "atmega1284p", "-f", "16000000"),
    "gcc-avr avr-libc simavr",
    ("-DRMR_VERIFY_NO_MESSAGES",))
# The same image as a desktop process (tests: the host's logic without an
# emulator, and under AddressSanitizer/UBSan).
_NATIVE = ("-std=c99", "-O1", "-g", "-fno-omit-frame-pointer")
_SANITIZE = ("-fsanitize=address,undefined", "-fno-sanitize-recover=all")
MCUS["native"] = Mcu("native", "gcc", "size", _NATIVE, (), "port_native.c",
                     1 << 30, 1 << 30, 1 << 20, 64, 32, (), "gcc")
MCUS["native-asan"] = Mcu("native-asan", "gcc", "size", _NATIVE + _SANITIZE, _SANITIZE, "port_native.c",
                          1 << 30, 1 << 30, 1 << 20, 64, 32, (), "gcc")


NO_VERIFY = "-DRMR_NO_VERIFY"


def without_verifier(mcu: Mcu) -> Mcu:
    """The same MCU's build with the C verifier left out of the image: the
    host verifies the bytecode when it builds the image (link), so the
    firmware only ever loads bytes that passed rmr/codegen/verify.py."""
    import dataclasses
    if NO_VERIFY in mcu.defines:
        return mcu
    return dataclasses.replace(mcu, name=f"{mcu.name}-noverify", defines=(*mcu.defines, NO_VERIFY))


def has_verifier(mcu: Mcu) -> bool:
    return NO_VERIFY not in mcu.defines


def vm_sources() -> list[Path]:
    """The C VM core and the verifier: every .c of rmr/vm/c but the CPython extension."""
    return sorted(p for p in VM_C.glob("*.c") if p.name != "_cvm.c")


def host_sources(mcu: Mcu) -> list[Path]:
    return [HERE / "host.c", HERE / mcu.port]


def toolchain_missing(mcu: Mcu) -> str | None:
    if shutil.which(mcu.cc) is None:
        return f"{mcu.cc} is not installed (Debian: apt-get install {mcu.packages})"
    return None


def emulator_missing(mcu: Mcu) -> str | None:
    if mcu.emulator and shutil.which(mcu.emulator[0]) is None:
        return f"{mcu.emulator[0]} is not installed (Debian: apt-get install {mcu.packages})"
    return None


def cache_root() -> Path:
    base = os.environ.get("RMR_FIRMWARE_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "rmr", "firmware")
    return Path(base)


def _flags(mcu: Mcu) -> list[str]:
    return [*mcu.cflags, "-Wall", *mcu.defines, f"-DRMR_POOL_BYTES={mcu.pool}u",
            f"-DRMR_HOST_EVENTS={mcu.events}u", f"-DRMR_HOST_ARITY={mcu.arity}u",
            f"-I{VM_C}", f"-I{HERE}"]


def _run(cmd: list[str], what: str) -> subprocess.CompletedProcess:
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode:
        if "overflow" in r.stderr or "will not fit" in r.stderr:
            over = re.findall(r"region `(\w+)' overflowed by (\d+) bytes", r.stderr)
            raise FirmwareError("E117", f"{what}: the image does not fit the MCU ("
                                + (", ".join(f"{'flash' if k == 'text' else 'RAM'} short by {n} bytes"
                                             for k, n in over) or "memory overflow") + ")")
        raise FirmwareError("E119", f"{what} failed:\n{r.stderr.strip()[-2000:]}")
    return r


def objects(mcu: Mcu) -> tuple[list[Path], list[Path]]:
    """(VM core objects, host objects) for the MCU, compiled once per source state."""
    missing = toolchain_missing(mcu)
    if missing:
        raise FirmwareError("E118", missing)
    srcs = vm_sources() + host_sources(mcu)
    h = hashlib.sha256(" ".join([mcu.cc, *_flags(mcu)]).encode())
    for p in sorted(srcs + list(VM_C.glob("*.h")) + list(HERE.glob("*.h"))):
        h.update(p.name.encode() + b"\0" + p.read_bytes())
    out = cache_root() / mcu.name / h.hexdigest()[:16]
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError:                     # no writable cache: build in a fresh temporary directory
        import tempfile
        out = Path(tempfile.mkdtemp(prefix=f"rmr-fw-{mcu.name}-"))
    objs = []
    for src in srcs:
        obj = out / (src.stem + ".o")
        if not obj.exists():
            tmp = obj.with_suffix(f".{os.getpid()}.tmp")
            _run([mcu.cc, *_flags(mcu), "-c", str(src), "-o", str(tmp)], f"{mcu.cc} {src.name}")
            tmp.replace(obj)
        objs.append(obj)
    n = len(vm_sources())
    return objs[:n], objs[n:]


@dataclass(frozen=True)
class HostSettings:
    seed: int                   # the robot's PRNG seed (robot_seed(run seed, 0))
    until_ms: int | None
    capacity: int
    work_budget: int
    robot: int                  # the robot's word
    moveto_ms: int
    moveto_pred: int | None
    trace: bool = True


def image_source(code: bytes, s: HostSettings) -> str:
    body = ",".join(str(b) for b in code)
    return (
        '#include "image.h"\n'
        f"const uint8_t rmr_image_code[{len(code)}] __attribute__((aligned(8))) = {{{body}}};\n"
        f"const uint32_t rmr_image_len = {len(code)}u;\n"
        "const rmr_image_config rmr_image_cfg = {\n"
        f"    {s.seed & (2**64 - 1)}ull, {-1 if s.until_ms is None else s.until_ms}ll, {s.capacity}u,"
        f" {s.work_budget}u, {s.robot}u, {s.moveto_ms}u,"
        f" {0xFFFF if s.moveto_pred is None else s.moveto_pred}u, {int(s.trace)}u, 0u\n}};\n")


def link(mcu: Mcu, code: bytes, settings: HostSettings, out_dir: Path) -> Path:
    """The ELF image of one program for the MCU."""
    if not has_verifier(mcu):
        from rmr.codegen.verify import verify
        bad = verify(code)
        if bad is not None:         # the image's loader would trust these bytes: refuse them here
            raise FirmwareError(bad.code, f"the bytecode does not verify: {bad}")
    core, host = objects(mcu)
    out_dir.mkdir(parents=True, exist_ok=True)
    src = out_dir / "image.c"
    src.write_text(image_source(code, settings))
    obj = out_dir / "image.o"
    _run([mcu.cc, *_flags(mcu), "-c", str(src), "-o", str(obj)], f"{mcu.cc} image.c")
    elf = out_dir / f"rmr-{mcu.name}.elf"
    _run([mcu.cc, *_flags(mcu), str(obj), *map(str, host), *map(str, core), *mcu.ldflags,
          f"-Wl,-Map={out_dir / 'image.map'}", "-o", str(elf)], f"linking the {mcu.name} image")
    return elf


@dataclass(frozen=True)
class Size:
    text: int
    data: int
    bss: int

    @property
    def flash(self) -> int:
        return self.text + self.data

    @property
    def ram(self) -> int:
        return self.data + self.bss


def size_of(mcu: Mcu, paths: list[Path]) -> Size:
    """Summed text/data/bss (Berkeley format) of object files or an ELF."""
    r = _run([mcu.size_tool, "-B", *map(str, paths)], mcu.size_tool)
    text = data = bss = 0
    for line in r.stdout.splitlines()[1:]:
        parts = line.split()
        if len(parts) >= 3 and parts[0].isdigit():
            text, data, bss = text + int(parts[0]), data + int(parts[1]), bss + int(parts[2])
    return Size(text, data, bss)


def elf_symbol_size(mcu: Mcu, elf: Path, names: set[str]) -> int:
    """Total size of the named symbols in an ELF (nm), 0 when absent."""
    nm = mcu.size_tool.replace("size", "nm")
    r = subprocess.run([nm, "-S", str(elf)], capture_output=True, text=True)
    total = 0
    for line in r.stdout.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[3] in names:
            total += int(parts[1], 16)
    return total


def map_sizes(map_path: Path) -> dict[str, Size]:
    """Per object file (by stem), what the linker kept of it: from a GNU ld map."""
    sizes: dict[str, list[int]] = {}
    text = map_path.read_text(errors="replace")
    start = text.find("Linker script and memory map")
    pending = None
    for raw in text[start:].splitlines():
        parts = raw.split()
        if not parts:
            pending = None
            continue
        if raw.startswith(" .") or raw.startswith(" COMMON"):
            if len(parts) == 1:
                pending = parts[0]
                continue
            name, rest = parts[0], parts[1:]
        elif pending and raw.startswith("  ") and parts[0].startswith("0x"):
            name, rest = pending, parts
        else:
            pending = None
            continue
        pending = None
        if len(rest) < 3 or not rest[0].startswith("0x") or not rest[1].startswith("0x"):
            continue
        obj = Path(rest[2].split("(")[0]).stem
        kind = (0 if name.startswith((".text", ".rodata", ".progmem")) else
                1 if name.startswith(".data") else 2 if name.startswith((".bss", "COMMON")) else None)
        if kind is None:
            continue
        sizes.setdefault(obj, [0, 0, 0])[kind] += int(rest[1], 16)
    return {k: Size(*v) for k, v in sizes.items()}
