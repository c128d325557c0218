"""The C unit tests (rmr/vm/c/tests/*.c), built with AddressSanitizer and
UndefinedBehaviorSanitizer and run on the compiled samples."""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest

from tests.codegen.support import ROOT, compile_rel

CDIR = ROOT / "rmr" / "vm" / "c"
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"]

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed")


def sanitizers_work(tmp_path) -> bool:
    probe = tmp_path / "probe.c"
    probe.write_text("int main(void) { return 0; }\n")
    r = subprocess.run(["gcc", *SANITIZE, str(probe), "-o", str(tmp_path / "probe")], capture_output=True)
    return r.returncode == 0 and subprocess.run([str(tmp_path / "probe")]).returncode == 0


@pytest.fixture(scope="module")
def samples(tmp_path_factory):
    out = tmp_path_factory.mktemp("rmrb")
    paths = []
    for src in sorted((ROOT / "samples").glob("*.rmr")):
        for debug in (True, False):
            c = compile_rel(src, debug=debug)
            assert c.ok
            path = out / f"{src.stem}{'' if debug else '.nodebug'}.rmrb"
            path.write_bytes(c.bytecode)
            paths.append(path)
    return paths


def test_verifier_units_under_sanitizers(tmp_path, samples):
    if not sanitizers_work(tmp_path):
        pytest.skip("gcc has no ASan/UBSan runtime here")
    exe = tmp_path / "test_verify"
    subprocess.run(["gcc", "-std=c99", "-g", "-O1", "-Wall", "-Wextra", "-Werror", *SANITIZE, f"-I{CDIR}",
                    str(CDIR / "tests" / "test_verify.c"), str(CDIR / "verify.c"), "-o", str(exe)],
                   check=True, capture_output=True)
    small = [p for p in samples if p.stat().st_size < 4000][:6]      # bit flips are quadratic-ish: keep it short
    assert len(small) >= 3
    r = subprocess.run([str(exe), *map(str, small)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert f"{len(small)} files, 0 failures" in r.stdout


def vm_sources() -> list[str]:
    return sorted(str(p) for p in CDIR.glob("*.c") if p.name != "_cvm.c")


@pytest.mark.skipif(not (CDIR / "exec.c").exists(), reason="the C VM core is not there")
def test_vm_memory_units_under_sanitizers(tmp_path, samples):
    if not sanitizers_work(tmp_path):
        pytest.skip("gcc has no ASan/UBSan runtime here")
    exe = tmp_path / "test_vm"
    subprocess.run(["gcc", "-std=c99", "-g", "-O1", "-Wall", "-Wextra", *SANITIZE, f"-I{CDIR}",
                    str(CDIR / "tests" / "test_vm.c"), *vm_sources(), "-o", str(exe)],
                   check=True, capture_output=True)
    r = subprocess.run([str(exe), *map(str, samples)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    m = re.search(r"(\d+) files, (\d+) runs, (\d+) ended in E231, (\d+) failures", r.stdout)
    files, runs, faults, failures = (int(w) for w in m.groups())
    assert files == len(samples) and failures == 0
    assert 0 < faults < runs            # small arenas do run out (E231), large ones do not
