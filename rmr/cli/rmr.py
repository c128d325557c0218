"""`rmr`: run RMR programs on a fleet, and serve editors."""

from __future__ import annotations

import io
import sys

import click

from rmr import __version__
from rmr.cli.base import LazyGroup, run_guarded
from rmr.diagnostics.render import visible

COMMANDS: dict[str, str] = {
    "lsp": "rmr.cli.lsp_cmd:lsp",
    "run": "rmr.cli.run_cmd:run",
    "experiment": "rmr.cli.experiment_cmd:experiment",
    "robot": "rmr.cli.net_cmd:robot",
    "router": "rmr.cli.net_cmd:router",
    "fleet": "rmr.cli.net_cmd:fleet",
    "firmware": "rmr.cli.firmware_cmd:firmware",
}


class RmrGroup(LazyGroup):
    """The `rmr` group: click's own usage errors are printed with control
    characters escaped (they quote the command line back)."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        try:
            rv = super().main(args, prog_name, complete_var, False, **extra)
        except click.ClickException as e:
            buffer = io.StringIO()
            e.show(file=buffer)
            text = "\n".join(visible(line) for line in buffer.getvalue().rstrip("\n").split("\n"))
            click.echo(text, err=True)
            sys.exit(e.exit_code)
        except click.exceptions.Exit as e:
            if not standalone_mode:
                raise
            sys.exit(e.exit_code)
        except click.exceptions.Abort:
            if not standalone_mode:
                raise
            click.echo("aborted", err=True)
            sys.exit(130)
        if standalone_mode:
            sys.exit(0)
        return rv


@click.group(cls=RmrGroup, lazy=COMMANDS,
             context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="rmr")
def rmr():
    """Run RMR programs on a simulated robot fleet; serve editors."""


def main():
    run_guarded(rmr, "rmr")


if __name__ == "__main__":
    main()
