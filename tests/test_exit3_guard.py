"""The exit-3 guard of tests/conftest.py fails a test in which a CLI command
exits 3, naming the command, in-process and in a subprocess."""

from __future__ import annotations

from pathlib import Path

pytest_plugins = ["pytester"]

CONFTEST = (Path(__file__).resolve().parent / "conftest.py").read_text(encoding="utf-8")
ROOT = Path(__file__).resolve().parents[1]


def test_the_guard_fails_tests_whose_command_exits_3(pytester, monkeypatch):
    pytester.makeconftest(CONFTEST)
    # a subprocess whose checker is sabotaged: `python -m rmr.cli.rmrc check` exits 3
    site = pytester.mkdir("site")
    (site / "sitecustomize.py").write_text(
        "import rmr.cli.check_cmd as k\n"
        "def boom(*a, **kw): raise RuntimeError('sabotage')\n"
        "k.check_file = boom\n", encoding="utf-8")
    monkeypatch.setenv("PYTHONPATH", f"{site}:{ROOT}")
    pytester.makepyfile(test_inner=f'''
import subprocess, sys
import pytest
from click.testing import CliRunner

def _sabotage(monkeypatch):
    import rmr.cli.run_cmd as rc
    def boom(*a, **k): raise RuntimeError("sabotage")
    monkeypatch.setattr(rc, "_run", boom)

def test_in_process(monkeypatch):
    _sabotage(monkeypatch)
    from rmr.cli.rmr import rmr
    CliRunner().invoke(rmr, ["run", "x.rmr"])

def test_subprocess(tmp_path):
    (tmp_path / "x.rmr").write_text("p(R).\\n")
    subprocess.run([sys.executable, "-m", "rmr.cli.rmrc", "check", str(tmp_path / "x.rmr")],
                   capture_output=True)

@pytest.mark.allows_exit3
def test_allowed(monkeypatch):
    _sabotage(monkeypatch)
    from rmr.cli.rmr import rmr
    CliRunner().invoke(rmr, ["run", "x.rmr"])

def test_clean():
    from rmr.cli.rmr import rmr
    assert CliRunner().invoke(rmr, ["--help"]).exit_code == 0
''')
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider")
    result.assert_outcomes(passed=2, failed=2)
    out = result.stdout.str()
    assert "`rmr run x.rmr` raised RuntimeError: sabotage" in out
    assert "`python -m rmr.cli.rmrc check" in out and "exited 3" in out
