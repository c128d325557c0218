"""`rmrc fmt FILE... [--check] [--diff]`: rewrite files in the canonical layout.

`-` as a FILE reads the program from stdin and writes the formatted program
to stdout (for editors and pipes); with `--diff` nothing is written: a
unified diff per file that would change is printed on stdout.

Exit status: 0 when every file is (now) formatted; 1 when a file has syntax
errors (reported, file left alone), cannot be read, or, with `--check`, would
change; 2 on usage errors (click).
"""

from __future__ import annotations

import difflib
import sys

import click

from rmr.cli.base import FilePath
from rmr.diagnostics import sort_key
from rmr.diagnostics.render import Renderer, visible
from rmr.parser.formatter import FormatError, format_source
from rmr.parser.parse import MAX_FILE_BYTES, decode_source

STDIN = "-"
STDIN_NAME = "<stdin>"


def _render(diag, text: str | None) -> str:
    """The shared renderer (rmr.diagnostics.render): excerpts split lines as
    the lexer does and print control characters escaped."""
    return Renderer({diag.span.file: text} if text is not None else None).render(diag)


def read_input(path: str) -> bytes | None:
    """The bytes of `path` (`-`: stdin), at most one byte past the size limit."""
    try:
        if path == STDIN:
            return sys.stdin.buffer.read(MAX_FILE_BYTES + 1)
        with open(path, "rb") as f:
            return f.read(MAX_FILE_BYTES + 1)
    except OSError as e:
        click.echo(f"{visible(path)}: cannot read: {e.strerror}", err=True)
        return None


def formatted_text(data: bytes, name: str) -> tuple[str | None, str | None]:
    """(source text, canonical text); the latter None after reporting errors."""
    text, diags = decode_source(data, name)
    try:
        if text is None:
            raise FormatError(diags)
        return text, format_source(text, name)
    except FormatError as e:
        for d in sorted(e.diagnostics, key=sort_key):
            click.echo(_render(d, text), err=True)
        click.echo(f"{name}: not formatted: fix the syntax errors first", err=True)
        return text, None


def unified_diff(before: str, after: str, name: str) -> str:
    return "".join(difflib.unified_diff(before.splitlines(keepends=True),
                                        after.splitlines(keepends=True),
                                        f"{name} (original)", f"{name} (formatted)"))


def write_back(path: str, formatted: str) -> bool:
    try:
        with open(path, "w", encoding="utf-8", newline="") as f:
            f.write(formatted)
    except OSError as e:
        click.echo(f"{visible(path)}: cannot write: {e.strerror}", err=True)
        return False
    click.echo(f"reformatted {path}")
    return True


def format_one(path: str, check: bool, diff: bool) -> int:
    """Format one FILE (or stdin); its exit status."""
    data = read_input(path)
    if data is None:
        return 1
    name = STDIN_NAME if path == STDIN else path
    text, formatted = formatted_text(data, name)
    if formatted is None:
        return 1
    changed = formatted != text
    if diff:
        if changed:
            click.echo(unified_diff(text, formatted, name), nl=False)
        return 1 if check and changed else 0
    if check:
        if changed:
            click.echo(f"would reformat {name}", err=path == STDIN)
        return 1 if changed else 0
    if path == STDIN:
        click.echo(formatted, nl=False)
        return 0
    if changed and not write_back(path, formatted):
        return 1
    return 0


@click.command("fmt")
@click.argument("files", nargs=-1, required=True, type=FilePath(dir_okay=False, allow_dash=True))
@click.option("--check", is_flag=True,
              help="Change nothing; exit 1 if any file is not in the canonical layout.")
@click.option("--diff", is_flag=True,
              help="Change nothing; print a unified diff for each file that would change.")
def fmt(files: tuple[str, ...], check: bool, diff: bool) -> None:
    """Format RMR source files in place, in the one canonical layout.

    FILE `-` reads stdin and writes the formatted program to stdout."""
    if files.count(STDIN) > 1:
        raise click.UsageError("`-` (stdin) can be given once")
    status = 0
    for path in files:
        status = max(status, format_one(path, check, diff))
    sys.exit(status)
