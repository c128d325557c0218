"""Build the libFuzzer target and run one campaign: `make fuzz-c` and the
bounded CI run (tests/codegen/test_c_fuzz.py) both come here.

    python rmr/vm/c/fuzz/campaign.py [--seconds S] [--seed N] [--out DIR]

Seeds: every sample and every valid program under tests/, compiled with and
without debug info. The target links the verifier and the whole C VM core (rmr/vm/c/*.c but
the CPython extension), and runs each file the verifier accepts. Prints
libFuzzer's final statistics; exit status is libFuzzer's (0: nothing found).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[4]
CDIR = ROOT / "rmr" / "vm" / "c"
CFLAGS = ["-g", "-O1", "-fsanitize=fuzzer,address,undefined", "-fno-sanitize-recover=all", "-std=c99"]


def sources() -> tuple[list[str], list[str]]:
    """(C files, defines): the verifier alone, or every VM file but the CPython extension."""
    files = sorted(str(p) for p in CDIR.glob("*.c") if p.name != "_cvm.c")
    if len(files) > 1:                  # the VM core beside verify.c
        return files, ["-DRMR_FUZZ_VM"]
    return [str(CDIR / "verify.c")], []


def build(out: Path, cc: str = "clang") -> Path:
    out.mkdir(parents=True, exist_ok=True)
    exe = out / "fuzz_rmrb"
    files, defines = sources()
    subprocess.run([cc, *CFLAGS, *defines, f"-I{CDIR}", str(CDIR / "fuzz" / "fuzz_rmrb.c"), *files,
                    "-o", str(exe), "-lm"], check=True)
    return exe


def seeds(out: Path) -> Path:
    sys.path.insert(0, str(ROOT))
    from rmr.codegen.driver import compile_file
    corpus = out / "corpus"
    corpus.mkdir(parents=True, exist_ok=True)
    paths = sorted((ROOT / "samples").glob("*.rmr")) + sorted(p for p in (ROOT / "tests").rglob("*.rmr")
                                                             if not p.name.startswith("_"))
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        for i, p in enumerate(paths):
            for debug in (True, False):
                c = compile_file(str(p.relative_to(ROOT)), debug=debug)
                if c.ok:
                    (corpus / f"{i:03d}-{p.stem}{'' if debug else '-nd'}.rmrb").write_bytes(c.bytecode)
    finally:
        os.chdir(cwd)
    return corpus


def run(seconds: int, seed: int, out: Path, extra=()) -> subprocess.CompletedProcess:
    exe = build(out)
    corpus = seeds(out)
    work = out / "work"
    work.mkdir(exist_ok=True)
    artifacts = out / "crashes"
    artifacts.mkdir(exist_ok=True)
    cmd = [str(exe), f"-seed={seed}", f"-max_total_time={seconds}", "-max_len=65536", "-timeout=10",
           "-rss_limit_mb=1024", "-print_final_stats=1", f"-artifact_prefix={artifacts}/", *extra,
           str(work), str(corpus)]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode and "LeakSanitizer has encountered a fatal error" in r.stderr:
        # LSan cannot run here (no ptrace in some containers): fuzz on without the leak check
        r = subprocess.run([cmd[0], "-detect_leaks=0", *cmd[1:]], capture_output=True, text=True)
    return r


def stats(stderr: str) -> dict[str, int]:
    out = {}
    for line in stderr.splitlines():
        if line.startswith("stat::"):
            key, _, value = line[6:].partition(":")
            out[key.strip()] = int(value.strip())
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=int, default=int(os.environ.get("FUZZ_SECONDS", "3600")))
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--runs", type=int, default=0, help="stop after this many executions (0: time only)")
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "fuzz")
    args = ap.parse_args()
    if shutil.which("clang") is None:
        print("campaign: clang is not installed (apt-get install clang)", file=sys.stderr)
        return 2
    r = run(args.seconds, args.seed, args.out, [f"-runs={args.runs}"] if args.runs else [])
    tail = [line for line in r.stderr.splitlines() if line.startswith(("stat::", "Done", "==", "SUMMARY"))]
    print("\n".join(tail))
    s = stats(r.stderr)
    if s:
        print(f"campaign: {s.get('number_of_executed_units', 0)} executions, "
              f"{s.get('average_exec_per_sec', 0)}/s, exit {r.returncode}")
    if r.returncode:
        print(r.stderr[-4000:], file=sys.stderr)
    return r.returncode


if __name__ == "__main__":
    sys.exit(main())
