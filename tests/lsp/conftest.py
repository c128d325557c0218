"""A pytest-lsp client talking to `rmr lsp` in a subprocess, and helpers."""

from __future__ import annotations

import asyncio
import sys
from pathlib import Path

import pytest_lsp
from lsprotocol import types as T
from pytest_lsp import ClientServerConfig, LanguageClient, client_capabilities

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = Path(__file__).resolve().parent / "fixtures"
SERVER = [sys.executable, "-m", "rmr.cli.rmr", "lsp", "--debounce-ms", "20"]


@pytest_lsp.fixture(config=ClientServerConfig(server_command=SERVER, server_env=None))
async def client(lsp_client: LanguageClient):
    params = T.InitializeParams(capabilities=client_capabilities("visual-studio-code"),
                                root_uri=FIXTURES.as_uri())
    await lsp_client.initialize_session(params)
    yield
    await lsp_client.shutdown_session()


@pytest_lsp.fixture(config=ClientServerConfig(
    server_command=[*SERVER[:-1], "400"], server_env=None))
async def slow_client(lsp_client: LanguageClient):
    """A server that waits 400 ms after an edit before re-checking."""
    params = T.InitializeParams(capabilities=client_capabilities("visual-studio-code"),
                                root_uri=FIXTURES.as_uri())
    await lsp_client.initialize_session(params)
    yield
    await lsp_client.shutdown_session()


class Doc:
    """An open document on the client side, kept in step with the server."""

    def __init__(self, client: LanguageClient, path: Path, text: str | None = None):
        self.client = client
        self.path = path
        self.uri = path.as_uri()
        self.text = path.read_text(encoding="utf-8") if text is None else text
        self.version = 1

    async def open(self) -> list[T.Diagnostic]:
        """Open the document and wait for its first diagnostics."""
        self.client.diagnostics.pop(self.uri, None)
        self.client.text_document_did_open(T.DidOpenTextDocumentParams(
            T.TextDocumentItem(self.uri, "rmr", self.version, self.text)))
        for _ in range(600):
            if self.uri in self.client.diagnostics:
                return self.client.diagnostics[self.uri]
            await asyncio.sleep(0.05)
        raise AssertionError(f"no diagnostics for {self.uri} within 30 s")

    def pos(self, needle: str, offset: int = 0, nth: int = 0) -> T.Position:
        """The LSP position of the nth occurrence of `needle`, plus `offset`
        code points (UTF-16 aware)."""
        at = -1
        for _ in range(nth + 1):
            at = self.text.index(needle, at + 1)
        at += offset
        line = self.text.count("\n", 0, at)
        start = self.text.rfind("\n", 0, at) + 1
        col = len(self.text[start:at].encode("utf-16-le")) // 2
        return T.Position(line, col)

    def edit(self, start: int, end: int, new: str):
        """Send a didChange replacing code points [start, end) with `new`."""
        a, b = self._pos_of(start), self._pos_of(end)
        self.text = self.text[:start] + new + self.text[end:]
        self.version += 1
        self.client.text_document_did_change(T.DidChangeTextDocumentParams(
            T.VersionedTextDocumentIdentifier(self.version, self.uri),
            [T.TextDocumentContentChangePartial(T.Range(a, b), new)]))

    async def edit_and_wait(self, start: int, end: int, new: str) -> list[T.Diagnostic]:
        waiter = self.client.wait_for_notification(T.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
        self.edit(start, end, new)
        await asyncio.wait_for(waiter, 20)
        return self.client.diagnostics[self.uri]

    def _pos_of(self, offset: int) -> T.Position:
        line = self.text.count("\n", 0, offset)
        start = self.text.rfind("\n", 0, offset) + 1
        return T.Position(line, len(self.text[start:offset].encode("utf-16-le")) // 2)

    def ident(self) -> T.TextDocumentIdentifier:
        return T.TextDocumentIdentifier(self.uri)

    def apply(self, edits: list[T.TextEdit]) -> str:
        """The text after applying LSP edits (non-overlapping)."""
        lines = self.text
        def off(p: T.Position) -> int:
            starts = [0] + [i + 1 for i, c in enumerate(lines) if c == "\n"]
            base = starts[p.line] if p.line < len(starts) else len(lines)
            units = 0
            i = base
            while i < len(lines) and lines[i] != "\n" and units < p.character:
                units += 2 if ord(lines[i]) > 0xFFFF else 1
                i += 1
            return i
        out = lines
        for e in sorted(edits, key=lambda e: (e.range.start.line, e.range.start.character), reverse=True):
            a, b = off(e.range.start), off(e.range.end)
            out = out[:a] + e.new_text + out[b:]
            lines = out
        return out
