"""The C VM under AddressSanitizer and UndefinedBehaviorSanitizer: the
extension is rebuilt with -fsanitize=address,undefined and the engine
differential tests (random programs and host scripts, the oracle's
programs, host symbols, E231) run against it in a subprocess; any sanitizer
report fails the run."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
C = ROOT / "rmr" / "vm" / "c"
SOURCES = ["_cvm.c", "program.c", "store.c", "match.c", "exec.c", "verify.c"]

DRIVER = """
import importlib.util, sys
spec = importlib.util.spec_from_file_location("rmr.vm._cvm", sys.argv[1])
mod = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mod)
sys.modules["rmr.vm._cvm"] = mod
import rmr.vm
rmr.vm._cvm = mod
from rmr.vm import cengine
assert cengine._cvm is mod
from tests.vm import test_engines as t
t.test_c_and_python_engines_give_the_same_run()
t.test_c_engine_agrees_with_the_oracle()
t.test_host_symbols_outside_the_string_table_round_trip()
t.test_a_c_vm_whose_memory_runs_out_stops_with_e231()
print("sanitized runs passed")
"""


def _runtime(name: str) -> str | None:
    out = subprocess.run(["gcc", f"-print-file-name={name}"], capture_output=True, text=True)
    path = out.stdout.strip()
    return path if out.returncode == 0 and os.path.isabs(path) and os.path.exists(path) else None


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc")
def test_the_engine_differential_runs_clean_under_asan_and_ubsan(tmp_path):
    asan, ubsan = _runtime("libasan.so"), _runtime("libubsan.so")
    if not asan or not ubsan:
        pytest.skip("gcc has no ASan/UBSan runtime")
    so = tmp_path / "_cvm_sanitized.so"
    build = subprocess.run(
        ["gcc", "-std=c99", "-g", "-O1", "-fsanitize=address,undefined",
         "-fno-sanitize-recover=undefined", "-fno-omit-frame-pointer", "-fPIC", "-shared",
         f"-I{C}", f"-I{sysconfig.get_paths()['include']}", *[str(C / s) for s in SOURCES],
         "-o", str(so)], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    env = dict(os.environ, LD_PRELOAD=f"{asan}:{ubsan}", ASAN_OPTIONS="detect_leaks=0",
               UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1", PYTHONPATH=str(ROOT))
    run = subprocess.run([sys.executable, "-c", DRIVER, str(so)], capture_output=True,
                         text=True, cwd=ROOT, env=env, timeout=1200)
    assert run.returncode == 0 and "sanitized runs passed" in run.stdout, \
        run.stdout[-3000:] + run.stderr[-3000:]
    assert "runtime error" not in run.stderr and "AddressSanitizer" not in run.stderr
