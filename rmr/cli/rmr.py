"""`rmr`: run RMR programs on a fleet, and serve editors."""

from __future__ import annotations

import click

from rmr import __version__
from rmr.cli.base import LazyGroup, run_guarded

COMMANDS: dict[str, str] = {
    "lsp": "rmr.cli.lsp_cmd:lsp",
    "run": "rmr.cli.run_cmd:run",
    "experiment": "rmr.cli.experiment_cmd:experiment",
    "robot": "rmr.cli.net_cmd:robot",
    "router": "rmr.cli.net_cmd:router",
    "fleet": "rmr.cli.net_cmd:fleet",
    "firmware": "rmr.cli.firmware_cmd:firmware",
}


@click.group(cls=LazyGroup, lazy=COMMANDS,
             context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="rmr")
def rmr():
    """Run RMR programs on a simulated robot fleet; serve editors."""


def main():
    run_guarded(rmr, "rmr")


if __name__ == "__main__":
    main()
