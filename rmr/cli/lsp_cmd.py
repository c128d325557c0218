"""`rmr lsp`: the language server, on stdio (editors) or TCP (debugging)."""

from __future__ import annotations

import gc
import logging
import os

import click


@click.command("lsp")
@click.option("--stdio", is_flag=True, help="Talk LSP on stdin/stdout (the default).")
@click.option("--tcp", "port", type=click.IntRange(1, 65535), metavar="PORT",
              help="Listen on HOST:PORT instead of stdio. Needs a token (--token or "
                   "RMR_LSP_TOKEN) that the client sends as initializationOptions.token.")
@click.option("--host", default="127.0.0.1", show_default=True,
              help="The address --tcp binds to (loopback unless you say otherwise).")
@click.option("--token", envvar="RMR_LSP_TOKEN", metavar="TOKEN",
              help="The secret a TCP client must give (default: $RMR_LSP_TOKEN).")
@click.option("--debounce-ms", type=click.IntRange(0, 10_000), default=150, show_default=True,
              help="Quiet time after an edit before diagnostics are recomputed.")
@click.option("-v", "--verbose", is_flag=True, help="Log to stderr.")
def lsp(stdio: bool, port: int | None, host: str, token: str | None, debounce_ms: int,
        verbose: bool) -> None:
    """Serve RMR to an editor over the Language Server Protocol."""
    if port is not None and not token:
        raise click.UsageError("--tcp needs a token: pass --token TOKEN or set RMR_LSP_TOKEN "
                               "(the client sends it as initializationOptions.token)")
    if port is not None and len(token) < 8:
        raise click.UsageError("the --tcp token must be at least 8 characters")
    logging.basicConfig(level=logging.DEBUG if verbose else logging.WARNING,
                        format="rmr lsp: %(levelname)s %(name)s: %(message)s")
    # Each analysis allocates a whole AST; with the default thresholds the
    # cyclic collector re-scans the live ones over and over (a third of the
    # time on a 10,000-line file). The AST has no cycles to collect.
    gc.set_threshold(100_000, 50, 100)
    from rmr.lsp.server import build_server, start_io, start_tcp
    server = build_server(debounce_ms / 1000)
    if port is not None:
        os.environ.pop("RMR_LSP_TOKEN", None)
        start_tcp(server, host, port, token)
    else:
        start_io(server)
