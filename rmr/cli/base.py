"""Shared CLI machinery: lazily loaded subcommands and the internal-error guard."""

from __future__ import annotations

import importlib
import io
import sys
import traceback

import click

from rmr.diagnostics.render import visible


class LazyGroup(click.Group):
    """A click group whose subcommands are imported on first use, and whose
    usage errors (click's own, which quote the command line back) are printed
    with control characters escaped.

    `lazy` maps a command name to "module:attribute"."""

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

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        try:
            rv = super().main(args, prog_name, complete_var, False, **extra)
        except click.ClickException as e:
            # escaped before click writes it (it drops ESC sequences it finds
            # in text for a non-terminal, hiding what was typed), and after
            e.message = visible(e.message)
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


class FilePath(click.Path):
    """click.Path for every path argument and option: a NUL byte is a usage
    error (click.Path would stat it and raise ValueError inside). A real
    command line cannot carry NUL; a program invoking the commands can."""

    def convert(self, value, param, ctx):
        if isinstance(value, str) and "\x00" in value:
            self.fail(f"{visible(value)!s} contains a NUL byte", param, ctx)
        return super().convert(value, param, ctx)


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
