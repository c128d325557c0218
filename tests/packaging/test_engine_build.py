"""`pip install .` builds the C VM (rmr.vm._cvm) with the machine's compiler
and ships its sources; without a working compiler the install still
succeeds, says why, and rmr runs the Python reference VM (E230 for
`--engine c`)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[2]


def install(tmp: Path, env: dict | None = None) -> Path:
    """pip install a clean copy of the tree (no build/ or built extension
    left from a development install) into tmp/site."""
    src, target = tmp / "src", tmp / "site"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        ".git", ".venv", "build", "*.so", "*.egg-info", "__pycache__", ".hypothesis", "demo-out",
        "out", "node_modules"))
    r = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-cache-dir",
                        "--target", str(target), str(src)], capture_output=True, text=True,
                       env=dict(os.environ, **(env or {})))
    assert r.returncode == 0, r.stdout + r.stderr
    return target


def run_installed(target: Path, code: str, cwd: Path):
    env = dict(os.environ, PYTHONPATH=str(target))
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=cwd, env=env)


ENGINE = ("from rmr.vm import engine\n"
          "from importlib import resources\n"
          "c = resources.files('rmr.vm') / 'c'\n"
          "print(engine.default_engine(), (c / 'vm.h').is_file(), (c / 'exec.c').is_file())\n")

RUN_C = ("import sys\n"
         "from importlib import resources\n"
         "sys.argv = ['rmr', 'run', str(resources.files('rmr.samples') / 'countdown.rmr'),"
         " '--engine', 'c', '--json']\n"
         "from rmr.cli.rmr import main\n"
         "main()\n")


@pytest.mark.skipif(not (shutil.which("cc") or shutil.which("gcc")), reason="no C compiler")
def test_an_install_with_a_compiler_has_the_c_engine(tmp_path):
    target = install(tmp_path)
    out = run_installed(target, ENGINE, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["c", "True", "True"]
    run = run_installed(target, RUN_C, tmp_path)
    assert run.returncode == 0 and '"firings"' in run.stdout, run.stdout + run.stderr


def test_an_install_without_a_compiler_falls_back_to_the_python_vm(tmp_path):
    target = install(tmp_path, {"CC": "/bin/false"})
    out = run_installed(target, ENGINE, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["py", "True", "True"]
    run = run_installed(target, RUN_C, tmp_path)
    assert run.returncode == 1 and "error[E230]" in run.stderr, run.stdout + run.stderr
