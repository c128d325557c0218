"""`rmrc`: the RMR compiler."""

from __future__ import annotations

import click

from rmr import __version__
from rmr.cli.base import LazyGroup, run_guarded

COMMANDS = {
    "compile": "rmr.cli.compile_cmd:compile_",
    "disasm": "rmr.cli.compile_cmd:disasm",
    "check": "rmr.cli.check_cmd:check",
    "explain": "rmr.cli.check_cmd:explain",
    "fmt": "rmr.cli.fmt_cmd:fmt",
    "verify": "rmr.cli.verify_cmd:verify",
}


@click.group(cls=LazyGroup, lazy=COMMANDS,
             context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="rmrc")
def rmrc():
    """The RMR compiler: check, compile, disassemble and format RMR programs."""


def main():
    run_guarded(rmrc, "rmrc")


if __name__ == "__main__":
    main()
