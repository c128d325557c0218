"""`rmrc fmt FILE... [--check]`: rewrite files in the canonical layout.

Exit status: 0 when every file is (now) formatted; 1 when a file has syntax
errors (reported, file left alone), cannot be read, or, with `--check`, would
change; 2 on usage errors (click).
"""

from __future__ import annotations

import sys

import click

from rmr.diagnostics import sort_key
from rmr.diagnostics.render import Renderer
from rmr.parser.formatter import FormatError, format_source
from rmr.parser.parse import MAX_FILE_BYTES, decode_source


def _render(diag, text: str | None) -> str:
    """The shared renderer (rmr.diagnostics.render): excerpts split lines as
    the lexer does and print control characters escaped."""
    return Renderer({diag.span.file: text} if text is not None else None).render(diag)


@click.command("fmt")
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--check", is_flag=True,
              help="Change nothing; exit 1 if any file is not in the canonical layout.")
def fmt(files: tuple[str, ...], check: bool) -> None:
    """Format RMR source files in place, in the one canonical layout."""
    status = 0
    for path in files:
        try:
            with open(path, "rb") as f:
                data = f.read(MAX_FILE_BYTES + 1)
        except OSError as e:
            click.echo(f"{path}: cannot read: {e.strerror}", err=True)
            status = 1
            continue
        text, diags = decode_source(data, path)
        try:
            if text is None:
                raise FormatError(diags)
            formatted = format_source(text, path)
        except FormatError as e:
            for d in sorted(e.diagnostics, key=sort_key):
                click.echo(_render(d, text), err=True)
            click.echo(f"{path}: not formatted: fix the syntax errors first", err=True)
            status = 1
            continue
        if formatted == text:
            continue
        if check:
            click.echo(f"would reformat {path}")
            status = 1
            continue
        try:
            with open(path, "w", encoding="utf-8", newline="") as f:
                f.write(formatted)
        except OSError as e:
            click.echo(f"{path}: cannot write: {e.strerror}", err=True)
            status = 1
            continue
        click.echo(f"reformatted {path}")
    sys.exit(status)
