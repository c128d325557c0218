"""A plain `pip install .` carries everything the toolchain needs at run
time: the grammar, the stdlib, the robot profiles and the samples."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[2]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    target = tmp_path_factory.mktemp("site")
    r = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                        "--target", str(target), str(ROOT)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.fail(f"pip install . failed:\n{r.stdout}\n{r.stderr}")
    return target


def run_installed(target: Path, code: str, cwd: Path):
    env = dict(os.environ, PYTHONPATH=str(target))
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=cwd, env=env)


def test_installed_package_has_its_data(installed, tmp_path):
    code = (
        "import rmr, sys\n"
        "from importlib import resources\n"
        "assert not rmr.__file__.startswith(sys.argv[0] or '/nonexistent')\n"
        "names = {p.name for p in resources.files('rmr.stdlib').iterdir()}\n"
        "assert {'prelude.rmr', 'formation.rmr'} <= names, names\n"
        "samples = {p.name for p in resources.files('rmr.samples').iterdir()}\n"
        "assert 's_to_t_moveto.rmr' in samples, samples\n"
        "print(rmr.__file__)\n")
    r = run_installed(installed, code, tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().startswith(str(installed))


def test_installed_rmrc_checks_a_sample(installed, tmp_path):
    code = (
        "import sys\n"
        "from importlib import resources\n"
        "path = str(resources.files('rmr.samples') / 's_to_t_moveto.rmr')\n"
        "sys.argv = ['rmrc', 'check', path]\n"
        "from rmr.cli.rmrc import main\n"
        "main()\n")
    r = run_installed(installed, code, tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "no problems" in r.stdout


def test_installed_rmrc_compiles_for_every_shipped_profile(installed, tmp_path):
    code = (
        "import sys\n"
        "from importlib import resources\n"
        "from click.testing import CliRunner\n"
        "from rmr.cli.rmrc import rmrc\n"
        "profiles = sorted(p.name[:-5] for p in resources.files('rmr.robots').iterdir()\n"
        "                  if p.name.endswith('.toml'))\n"
        "assert {'pibot', 'kilobot', 'epuck', 'khepera4', 'rone', 'scarab'} <= set(profiles)\n"
        "path = str(resources.files('rmr.samples') / 's_to_t_moveto.rmr')\n"
        "for p in profiles:\n"
        "    r = CliRunner().invoke(rmrc, ['compile', path, '-o', p + '.rmrb', '--target', p])\n"
        "    assert r.exit_code == 0, (p, r.output)\n"
        "print(len(profiles))\n")
    r = run_installed(installed, code, tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert int(r.stdout.strip()) >= 6


def test_installed_rmr_runs_a_sample_on_a_fleet(installed, tmp_path):
    code = (
        "import json\n"
        "from importlib import resources\n"
        "from click.testing import CliRunner\n"
        "from rmr.cli.rmr import rmr\n"
        "path = str(resources.files('rmr.samples') / 's_to_t_moveto.rmr')\n"
        "r = CliRunner().invoke(rmr, ['run', path, '--robots', '2', '--json'])\n"
        "assert r.exit_code == 0, r.output\n"
        "print(json.dumps([x['facts'] for x in json.loads(r.output)['robots']]))\n")
    r = run_installed(installed, code, tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert json.loads(r.stdout) == [["location(r1, t)"], ["location(r2, t)"]]


def test_installed_firmware_builds_and_runs_an_image(installed, tmp_path):
    """The firmware's C sources (rmr/firmware, rmr/vm/c) ship: an image builds from them."""
    code = (
        "import os, shutil\n"
        f"os.environ['RMR_FIRMWARE_CACHE'] = {str(tmp_path / 'cache')!r}\n"
        "from importlib import resources\n"
        "from rmr.codegen.driver import compile_file\n"
        "from rmr.codegen.decode import decode\n"
        "from rmr.vm.machine import LoadedProgram\n"
        "from rmr.firmware import build\n"
        "from rmr.firmware.run import run_image\n"
        "assert str(build.HERE).startswith(os.environ['PYTHONPATH'])\n"
        "assert (build.HERE / 'cm3.ld').is_file() and len(build.vm_sources()) >= 2\n"
        "if shutil.which('gcc'):\n"
        "    c = compile_file(str(resources.files('rmr.samples') / 's_to_t_moveto.rmr'))\n"
        "    fw = run_image(c.bytecode, LoadedProgram(decode(c.bytecode)), 'native')\n"
        "    print(fw.result.robots[0].facts)\n")
    r = run_installed(installed, code, tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    if shutil.which("gcc"):
        assert "location(r1, t)" in r.stdout


def test_installed_package_writes_a_replay(installed, tmp_path):
    """The replay viewer's page (rmr/sim/replay.html) is package data."""
    code = (
        "from rmr.sim.replay import Recording, write_replay\n"
        "rec = Recording('x', 1.0, 1.0, 0.07, 1.7, 0.03, [], [], times=[0.0],\n"
        "                poses=[[[0.5, 0.5, 0.0]]])\n"
        "page = write_replay('r.html', rec).read_text()\n"
        "assert 'window.replay' in page and '__DATA__' not in page\n")
    r = run_installed(installed, code, tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr


def test_every_package_of_the_source_tree_is_installed(installed):
    """Each directory of rmr/ holding an __init__.py is a package a plain
    install carries (rmr.verify was missing: `rmrc verify` failed after
    `pip install .`)."""
    packages = sorted(str(p.parent.relative_to(ROOT)).replace(os.sep, ".")
                      for p in (ROOT / "rmr").rglob("__init__.py"))
    assert "rmr.verify" in packages
    missing = [p for p in packages if not (installed / p.replace(".", os.sep) / "__init__.py").is_file()]
    assert not missing, f"not installed by `pip install .`: {missing}"


def test_installed_rmrc_verifies_a_sample(installed, tmp_path):
    code = (
        "from importlib import resources\n"
        "from click.testing import CliRunner\n"
        "from rmr.cli.rmrc import rmrc\n"
        "path = str(resources.files('rmr.samples') / 's_to_t_moveto.rmr')\n"
        "r = CliRunner().invoke(rmrc, ['verify', path, '--robots', '2'])\n"
        "print(r.exit_code)\n"
        "print(r.output)\n")
    r = run_installed(installed, code, tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    status, _, output = r.stdout.partition("\n")
    assert status == "0", output
