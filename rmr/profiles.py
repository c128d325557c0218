"""Robot profiles (`robots/*.toml`): body, motion, radio and MCU limits.

`load(name)` reads one profile; `names()` lists them. `fit(program, size,
profile)` says how much of the target a compiled program uses: its bytecode
against the memory the profile gives to programs, and the VM's fixed data
against the RAM it gives to the VM. The VM data model is an estimate stated
here once (`vm_fixed_bytes`), so the compiler and the VM agree on it.
"""

from __future__ import annotations

import os
import tomllib
from dataclasses import dataclass

from rmr.codegen import format as fmt

ROBOTS_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "robots")


class ProfileError(Exception):
    pass


@dataclass(frozen=True, slots=True)
class Profile:
    name: str
    description: str
    radius_m: float
    height_m: float
    max_speed_m_s: float
    radio_protocol: str
    radio_bandwidth_bit_s: int
    radio_range_m: float
    ram_bytes: int
    flash_bytes: int
    program_store: str            # "flash" or "ram"
    program_share: float
    vm_ram_share: float
    fact_capacity: int
    control_rate_hz: float

    @property
    def program_bytes(self) -> int:
        store = self.flash_bytes if self.program_store == "flash" else self.ram_bytes
        return int(store * self.program_share)

    @property
    def vm_ram_bytes(self) -> int:
        return int(self.ram_bytes * self.vm_ram_share)


def _dir() -> str:
    if os.path.isdir(ROBOTS_DIR):
        return ROBOTS_DIR
    try:
        import rmr.robots as pkg          # installed layout
        return os.path.dirname(pkg.__file__)
    except ImportError:
        return ROBOTS_DIR


def names() -> list[str]:
    d = _dir()
    return sorted(f[:-5] for f in os.listdir(d) if f.endswith(".toml")) if os.path.isdir(d) else []


def load(name: str) -> Profile:
    path = name if name.endswith(".toml") else os.path.join(_dir(), f"{name}.toml")
    if not os.path.isfile(path):
        raise ProfileError(f"unknown target `{name}`; known profiles: {', '.join(names())}")
    try:
        with open(path, "rb") as f:
            t = tomllib.load(f)
        body, radio, mcu = t["body"], t["radio"], t["mcu"]
        p = Profile(
            name=str(t["name"]), description=str(t.get("description", "")),
            radius_m=float(body["radius_m"]), height_m=float(body.get("height_m", 0.0)),
            max_speed_m_s=float(body["max_speed_m_s"]),
            radio_protocol=str(radio["protocol"]), radio_bandwidth_bit_s=int(radio["bandwidth_bit_s"]),
            radio_range_m=float(radio["range_m"]),
            ram_bytes=int(mcu["ram_bytes"]), flash_bytes=int(mcu["flash_bytes"]),
            program_store=str(mcu.get("program_store", "flash")),
            program_share=float(mcu["program_share"]), vm_ram_share=float(mcu["vm_ram_share"]),
            fact_capacity=int(mcu["fact_capacity"]), control_rate_hz=float(mcu["control_rate_hz"]))
    except (OSError, tomllib.TOMLDecodeError, KeyError, TypeError, ValueError) as e:
        raise ProfileError(f"invalid robot profile {path}: {type(e).__name__}: {e}") from None
    if p.program_store not in ("flash", "ram") or not (0 < p.program_share <= 1) \
            or not (0 < p.vm_ram_share <= 1) or p.program_share + p.vm_ram_share > 1 and p.program_store == "ram":
        raise ProfileError(f"invalid robot profile {path}: memory shares out of range")
    return p


# ---------------------------------------------------------------- fit

VM_BASE_BYTES = 256               # interpreter state, event queue heads, PRNG
FACT_HEADER_BYTES = 8             # per stored fact: predicate, flags, links
RULE_STATE_BYTES = 8              # per rule: priority class, match cursor
ASSERTION_INSTANCES = 4           # armed instances kept per assertion
ASSERTION_INSTANCE_BYTES = 12     # deadline, flags, per-instance header


def vm_fixed_bytes(program, profile: Profile) -> int:
    """RAM the VM reserves for `program` on `profile` (the model both sides use)."""
    max_arity = max((p.arity for p in program.predicates), default=1)
    max_regs = max([r.nregs for r in program.rules] + [a.nregs for a in program.assertions] + [0])
    facts = profile.fact_capacity * (FACT_HEADER_BYTES + 4 * max_arity)
    rules = len(program.rules) * RULE_STATE_BYTES
    asserts = sum(ASSERTION_INSTANCES * (ASSERTION_INSTANCE_BYTES + 4 * a.nregs)
                  for a in program.assertions)
    frames = 4 * max_regs + 4 * fmt.MAX_STACK
    goals = 4 * ((len(program.goals) + 31) // 32)
    return VM_BASE_BYTES + facts + rules + asserts + frames + goals


@dataclass(frozen=True, slots=True)
class Fit:
    profile: Profile
    bytecode_bytes: int
    vm_bytes: int

    @property
    def program_ok(self) -> bool:
        return self.bytecode_bytes <= self.profile.program_bytes

    @property
    def ram_ok(self) -> bool:
        return self.vm_bytes <= self.profile.vm_ram_bytes

    def report(self) -> str:
        p = self.profile
        return (f"target {p.name}: bytecode {self.bytecode_bytes} of {p.program_bytes} bytes "
                f"({100 * self.bytecode_bytes / max(1, p.program_bytes):.1f}% of the "
                f"{p.program_store} given to programs); VM data {self.vm_bytes} of "
                f"{p.vm_ram_bytes} bytes ({100 * self.vm_bytes / max(1, p.vm_ram_bytes):.1f}% of "
                f"the RAM given to the VM, {p.fact_capacity} facts)")


def fit(program, bytecode_size: int, profile: Profile) -> Fit:
    return Fit(profile, bytecode_size, vm_fixed_bytes(program, profile))
