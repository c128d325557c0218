"""`rmr lsp`: the language server, on stdio (editors) or TCP (debugging)."""

from __future__ import annotations

import gc
import logging

import click


@click.command("lsp")
@click.option("--stdio", is_flag=True, help="Talk LSP on stdin/stdout (the default).")
@click.option("--tcp", "port", type=click.IntRange(1, 65535), metavar="PORT",
              help="Listen on 127.0.0.1:PORT instead of stdio, for debugging.")
@click.option("--debounce-ms", type=click.IntRange(0, 10_000), default=150, show_default=True,
              help="Quiet time after an edit before diagnostics are recomputed.")
@click.option("-v", "--verbose", is_flag=True, help="Log to stderr.")
def lsp(stdio: bool, port: int | None, debounce_ms: int, verbose: bool) -> None:
    """Serve RMR to an editor over the Language Server Protocol."""
    logging.basicConfig(level=logging.DEBUG if verbose else logging.WARNING,
                        format="rmr lsp: %(levelname)s %(name)s: %(message)s")
    # Each analysis allocates a whole AST; with the default thresholds the
    # cyclic collector re-scans the live ones over and over (a third of the
    # time on a 10,000-line file). The AST has no cycles to collect.
    gc.set_threshold(100_000, 50, 100)
    from rmr.lsp.server import build_server
    server = build_server(debounce_ms / 1000)
    if port is not None:
        server.start_tcp("127.0.0.1", port)
    else:
        server.start_io()
