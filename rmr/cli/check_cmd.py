"""`rmrc check` and `rmrc explain`."""

from __future__ import annotations

import sys

import click

from rmr.cli.base import FilePath
from rmr.diagnostics import CODES
from rmr.diagnostics.render import Renderer, summary, to_json, visible
from rmr.typecheck import check_file


@click.command()
@click.argument("files", nargs=-1, required=True, type=FilePath(dir_okay=False))
@click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text",
              show_default=True, help="`json`: one JSON object per diagnostic, per line.")
@click.option("--werror", is_flag=True, help="Treat warnings as errors.")
@click.option("--quiet", "-q", is_flag=True, help="Print only diagnostics, no summary.")
@click.option("--include-path", "-I", "include_paths", multiple=True,
              type=FilePath(file_okay=False), metavar="DIR",
              help="Also let `include` read files under DIR (repeatable). Without it, "
                   "includes stay in the main file's directory tree and the stdlib.")
def check(files, fmt, werror, quiet, include_paths):
    """Parse and type-check RMR programs, reporting every problem.

    Exit status: 0 without errors, 1 with errors, 2 on usage errors."""
    renderer = Renderer(color=fmt == "text" and sys.stdout.isatty())
    failed = False
    total = []
    for path in files:
        program = check_file(path, include_paths=include_paths)
        diags = list(program.diagnostics)
        total.extend(diags)
        if any(d.is_error or werror for d in diags):
            failed = True
        for d in diags:
            click.echo(to_json(d) if fmt == "json" else renderer.render(d))
        if fmt == "text" and not quiet:
            rules = sum(1 for s in program.main.statements if s.__class__.__name__ == "Rule") \
                if program.main else 0
            click.echo(f"{visible(path)}: {summary(diags)} ({rules} rule{'s' if rules != 1 else ''})",
                       err=bool(diags) and False)
    if fmt == "text" and not quiet and len(files) > 1:
        click.echo(f"checked {len(files)} files: {summary(total)}")
    sys.exit(1 if failed else 0)


@click.command(short_help="Explain a diagnostic code, or list them all.")
@click.argument("code", required=False)
def explain(code):
    """Explain a diagnostic code (e.g. `rmrc explain E045`); without a code, list them all."""
    if code is None:
        for c in CODES.values():
            click.echo(f"{c.code}  {c.severity:<7}  {c.title}")
        return
    c = CODES.get(code.upper())
    if c is None:
        raise click.UsageError(f"unknown diagnostic code `{code}`; `rmrc explain` lists them")
    click.echo(f"{c.code} ({c.severity}): {c.title}\n\n{c.explanation}")
