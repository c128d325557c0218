"""Memory per stored fact and per rule of the firmware VM, measured by the
image itself on each emulated MCU (docs/firmware.md, "Memory").

    python bench/bench_firmware_memory.py [--mcu cortex-m3,atmega1284p]

Per fact: the VM memory used (console `N` line) by programs holding n, 2n
and 4n facts `item(R, I)` (arity 2, no rule reads them), differenced.
Per rule: the plan (console `M` line) of chains `s0(R). s_i(R) -o s_i+1(R).`
of 1, 2, 4 and 8 rules, differenced between 4 and 8 rules (each rule with
its one new predicate), and the rules' own part (rmr_program_rule_bytes).
The ATmega1284P stands for the 8-bit build (16-bit pointers) that does not
fit the ATmega328P yet; it keeps the bytecode in RAM, so its n is smaller.
Sizes, not times: the figures do not depend on the machine's load.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rmr.codegen.decode import decode  # noqa: E402
from rmr.codegen.driver import compile_source  # noqa: E402
from rmr.firmware.build import MCUS, emulator_missing, toolchain_missing  # noqa: E402
from rmr.firmware.run import run_image  # noqa: E402
from rmr.vm.machine import LoadedProgram  # noqa: E402


def memory(src: str, mcu: str) -> dict:
    c = compile_source(src, "memory.rmr")
    assert c.ok, src
    return run_image(c.bytecode, LoadedProgram(decode(c.bytecode)), mcu, timeout=300).memory


def measure(mcu: str) -> dict:
    n = 10 if mcu.startswith("atmega") else 25
    used = {k: memory("".join(f"item(R, {i}).\n" for i in range(k)), mcu)["used"] for k in (n, 2 * n, 4 * n)}
    plans = {}
    for k in (1, 2, 4, 8):
        m = memory("s0(R).\n" + "".join(f"s{i}(R) -o s{i + 1}(R).\n" for i in range(k)), mcu)
        plans[k] = (m["plan"], m["plan_rules"])
    return {"fact": ((used[4 * n] - used[2 * n]) / (2 * n), (used[2 * n] - used[n]) / n),
            "facts": (n, 4 * n),
            "rule": (plans[8][0] - plans[4][0]) / 4, "rule_own": plans[8][1] / 8,
            "plan_1": plans[1][0]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mcu", default="cortex-m3,atmega1284p")
    args = ap.parse_args()
    print(f"{'MCU':<12} {'bytes/fact':>12} {'(facts)':>9} {'plan/rule':>10} {'own':>5} {'plan, 1 rule':>13}")
    for mcu in args.mcu.split(","):
        why = toolchain_missing(MCUS[mcu]) or emulator_missing(MCUS[mcu])
        if why:
            print(f"{mcu:<12} skipped: {why}")
            continue
        r = measure(mcu)
        lo, hi = sorted(r["fact"])
        print(f"{mcu:<12} {lo:>5.0f}-{hi:<6.0f} {r['facts'][0]:>4}-{r['facts'][1]:<4} {r['rule']:>10.0f} "
              f"{r['rule_own']:>5.0f} {r['plan_1']:>13}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
