"""Shared CLI machinery: lazily loaded subcommands and the internal-error guard."""

from __future__ import annotations

import importlib
import sys
import traceback

import click


class LazyGroup(click.Group):
    """A click group whose subcommands are imported on first use.

    `commands` maps a command name to "module:attribute"."""

    def __init__(self, *args, lazy: dict[str, str], **kwargs):
        super().__init__(*args, **kwargs)
        self.lazy = lazy

    def list_commands(self, ctx):
        return sorted(set(super().list_commands(ctx)) | set(self.lazy))

    def get_command(self, ctx, name):
        if name in self.lazy:
            module, attr = self.lazy[name].split(":")
            return getattr(importlib.import_module(module), attr)
        return super().get_command(ctx, name)


def run_guarded(group: click.Group, prog: str) -> None:
    """Run a click group; an unexpected exception becomes a short report and
    exit status 3, never a traceback."""
    try:
        group.main(prog_name=prog, standalone_mode=False)
    except click.exceptions.Exit as e:
        sys.exit(e.exit_code)
    except click.ClickException as e:
        e.show()
        sys.exit(e.exit_code)
    except click.exceptions.Abort:
        click.echo("aborted", err=True)
        sys.exit(130)
    except KeyboardInterrupt:
        click.echo("interrupted", err=True)
        sys.exit(130)
    except BrokenPipeError:
        sys.exit(0)
    except SystemExit:
        raise
    except Exception as e:  # noqa: BLE001 - the last line of defence
        tb = traceback.extract_tb(e.__traceback__)
        where = f"{tb[-1].filename}:{tb[-1].lineno}" if tb else "?"
        click.echo(f"{prog}: internal error, please report: {type(e).__name__}: {e} "
                   f"(at {where})", err=True)
        sys.exit(3)
    sys.exit(0)
