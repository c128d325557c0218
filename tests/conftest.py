"""Shared test configuration.

Hypothesis runs a modest number of examples in CI (profile "ci"); `make
fuzz` sets RMR_FUZZ=1, which selects the long "fuzz" profile and enables
the tests marked `@pytest.mark.fuzz` (skipped otherwise).

The exit-3 guard: exit status 3 (an internal error) is always a bug, so any
test in which an `rmr` or `rmrc` command exits 3 fails, naming the command —
whatever the test itself asserts. It watches the three ways tests run a
command: `run_guarded` (the entry points, called in-process), click's
`CliRunner.invoke` (an exception escaping a command is what the entry point
turns into exit 3), and `subprocess.run` / `Popen` of `rmr`, `rmrc` or
`python -m rmr.cli.rmr[c]`. A test that means to provoke exit 3 says so with
`@pytest.mark.allows_exit3`.
"""

from __future__ import annotations

import os
import subprocess

import click.testing
import pytest
from hypothesis import HealthCheck, settings

FUZZ = os.environ.get("RMR_FUZZ") == "1"

settings.register_profile("ci", max_examples=50, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("fuzz", max_examples=5000, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("fuzz" if FUZZ else "ci")


def pytest_configure(config):
    config.addinivalue_line("markers", "allows_exit3: the test provokes exit status 3 on "
                            "purpose (the exit-3 guard lets it pass)")


def pytest_collection_modifyitems(config, items):
    if FUZZ:
        return
    skip = pytest.mark.skip(reason="long fuzz run: `make fuzz` (RMR_FUZZ=1)")
    for item in items:
        # the marker, not `"fuzz" in item.keywords`: keywords also hold the
        # names of the test's packages, which skipped all of tests/fuzz/
        if item.get_closest_marker("fuzz") is not None:
            item.add_marker(skip)


# ---------------------------------------------------------------- the exit-3 guard

EXIT3: list[str] = []               # commands that exited 3 during the current test
CLI_MODULES = ("rmr.cli.rmr", "rmr.cli.rmrc")
CLI_PROGRAMS = ("rmr", "rmrc")


def _command_text(args) -> str | None:
    """The command line if `args` runs rmr or rmrc, else None."""
    if isinstance(args, (str, bytes)):
        args = str(args).split()
    args = [str(a) for a in args]
    if not args:
        return None
    head = os.path.basename(args[0])
    if head in CLI_PROGRAMS:
        return " ".join(args)
    for k, a in enumerate(args[:-1]):
        if a == "-m" and args[k + 1] in CLI_MODULES:
            return " ".join(["python -m", *args[k + 1:]])
    return None


def _watch_cli_runner():
    invoke = click.testing.CliRunner.invoke

    def guarded_invoke(self, cli, args=None, *rest, **kw):
        result = invoke(self, cli, args, *rest, **kw)
        exc = result.exception
        if result.exit_code == 3 or (exc is not None and not isinstance(exc, SystemExit)):
            name = getattr(cli, "name", None) or "command"
            shown = args if isinstance(args, str) else " ".join(map(str, args or []))
            why = f"raised {type(exc).__name__}: {exc}" if exc is not None and \
                not isinstance(exc, SystemExit) else "exited 3"
            EXIT3.append(f"`{name} {shown}` {why}")
        return result

    click.testing.CliRunner.invoke = guarded_invoke


def _watch_subprocess():
    """Popen.wait is where every subprocess.run / communicate learns the status."""
    wait = subprocess.Popen.wait

    def guarded_wait(self, *args, **kw):
        code = wait(self, *args, **kw)
        cmd = _command_text(self.args)
        if cmd is not None and code == 3 and not getattr(self, "_rmr_exit3_seen", False):
            self._rmr_exit3_seen = True
            EXIT3.append(f"`{cmd}` exited 3")
        return code

    subprocess.Popen.wait = guarded_wait


def _watch_entry_points():
    from rmr.cli import base
    run_guarded = base.run_guarded

    def guarded(group, prog):
        try:
            run_guarded(group, prog)
        except SystemExit as e:
            if e.code == 3:
                import sys
                EXIT3.append(f"`{prog} {' '.join(sys.argv[1:])}` exited 3")
            raise

    base.run_guarded = guarded
    for module in ("rmr.cli.rmr", "rmr.cli.rmrc"):
        import importlib
        m = importlib.import_module(module)
        if getattr(m, "run_guarded", None) is run_guarded:
            m.run_guarded = guarded


_watch_cli_runner()
_watch_subprocess()
_watch_entry_points()


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item):
    EXIT3.clear()
    try:
        return (yield)
    finally:
        seen = list(EXIT3)
        EXIT3.clear()
        if seen and item.get_closest_marker("allows_exit3") is None:
            pytest.fail("a CLI command exited 3 (an internal error is always a bug):\n  "
                        + "\n  ".join(seen), pytrace=False)
