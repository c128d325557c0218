"""Every position the server sends or reads is in the encoding negotiated at
`initialize`: UTF-8, UTF-16 or UTF-32 (`general.positionEncodings`), or
Neovim 0.7's `offsetEncoding`. The same edits and answers in each."""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys

import pytest
import pytest_lsp
from lsprotocol import types as T
from pytest_lsp import ClientServerConfig, LanguageClient, client_capabilities

from tests.lsp.conftest import FIXTURES, ROOT, SERVER

ENCODINGS = ["utf-8", "utf-16", "utf-32"]
REPRO = "/* café ☕ */ foo(X, Y) -o beep(X).\n"


def units(s: str, enc: str) -> int:
    return {"utf-8": len(s.encode()), "utf-16": len(s.encode("utf-16-le")) // 2,
            "utf-32": len(s)}[enc]


class EncDoc:
    """A document on the client side whose positions count `enc` units."""

    def __init__(self, client: LanguageClient, name: str, text: str, enc: str):
        self.client, self.text, self.enc = client, text, enc
        self.uri = (FIXTURES / name).as_uri()
        self.version = 1

    def pos(self, offset: int) -> T.Position:
        line = self.text.count("\n", 0, offset)
        start = self.text.rfind("\n", 0, offset) + 1
        return T.Position(line, units(self.text[start:offset], self.enc))

    def at(self, needle: str, plus: int = 0) -> T.Position:
        return self.pos(self.text.index(needle) + plus)

    def offset(self, p: T.Position) -> int:
        starts = [0] + [i + 1 for i, c in enumerate(self.text) if c == "\n"]
        i = starts[p.line]
        n = 0
        while i < len(self.text) and self.text[i] != "\n" and n < p.character:
            n += units(self.text[i], self.enc)
            i += 1
        assert n == p.character, f"{p} is inside a character in {self.enc}"
        return i

    def apply(self, edits) -> str:
        out = self.text
        for e in sorted(edits, key=lambda e: (e.range.start.line, e.range.start.character),
                        reverse=True):
            out = out[:self.offset(e.range.start)] + e.new_text + out[self.offset(e.range.end):]
        return out

    async def open(self):
        self.client.diagnostics.pop(self.uri, None)
        self.client.text_document_did_open(T.DidOpenTextDocumentParams(
            T.TextDocumentItem(self.uri, "rmr", self.version, self.text)))
        return await self.wait()

    async def wait(self):
        for _ in range(600):
            got = self.client.diagnostics.get(self.uri)
            if got is not None:
                return got
            await asyncio.sleep(0.05)
        raise AssertionError("no diagnostics")

    async def edit(self, start: int, end: int, new: str):
        a, b = self.pos(start), self.pos(end)
        self.text = self.text[:start] + new + self.text[end:]
        self.version += 1
        self.client.diagnostics.pop(self.uri, None)
        self.client.text_document_did_change(T.DidChangeTextDocumentParams(
            T.VersionedTextDocumentIdentifier(self.version, self.uri),
            [T.TextDocumentContentChangePartial(T.Range(a, b), new)]))
        return await self.wait()

    def ident(self):
        return T.TextDocumentIdentifier(self.uri)


@pytest_lsp.fixture(params=ENCODINGS, config=ClientServerConfig(server_command=SERVER, server_env=None))
async def enc_client(lsp_client: LanguageClient, request):
    caps = client_capabilities("visual-studio-code")
    caps.general = T.GeneralClientCapabilities(position_encodings=[request.param, "utf-16"])
    result = await lsp_client.initialize_session(T.InitializeParams(
        capabilities=caps, root_uri=FIXTURES.as_uri()))
    assert result.capabilities.position_encoding == request.param
    lsp_client.encoding = request.param
    yield
    await lsp_client.shutdown_session()


@pytest.mark.asyncio
async def test_rename_after_non_ascii_text(enc_client: LanguageClient):
    doc = EncDoc(enc_client, "enc_rename.rmr", REPRO, enc_client.encoding)
    await doc.open()
    at = doc.at("beep", 2)
    prep = await enc_client.text_document_prepare_rename_async(T.PrepareRenameParams(doc.ident(), at))
    assert prep == T.Range(doc.at("beep"), doc.at("beep", 4))
    edit = await enc_client.text_document_rename_async(T.RenameParams(doc.ident(), at, "honk"))
    assert doc.apply(edit.changes[doc.uri]) == "/* café ☕ */ foo(X, Y) -o honk(X).\n"


@pytest.mark.asyncio
async def test_diagnostics_land_on_the_characters(enc_client: LanguageClient):
    text = "// ü\nx(é, 🤖) -o y(🤖).\n"
    doc = EncDoc(enc_client, "enc_diags.rmr", text, enc_client.encoding)
    diags = await doc.open()
    bad = sorted((d.range.start.line, d.range.start.character, d.range.end.character)
                 for d in diags if d.code == "E001")
    want = sorted((1, doc.at(ch, 0).character if k == 0 else doc.pos(text.rindex(ch)).character,
                   (doc.at(ch) if k == 0 else doc.pos(text.rindex(ch))).character + units(ch, doc.enc))
                  for k, ch in ((0, "é"), (0, "🤖"), (1, "🤖")))
    assert bad == want, (bad, want)


@pytest.mark.asyncio
async def test_incremental_edits_hover_definition_and_tokens(enc_client: LanguageClient):
    text = "type action beep(robot).\n/* 🤖 ☕ é */ ready(R) -o beep(R).\nready(r1).\n"
    doc = EncDoc(enc_client, "enc_edit.rmr", text, enc_client.encoding)
    assert [d.code for d in await doc.open()] == []
    # Insert a variable right after the emoji-laden comment, in this encoding's units.
    at = text.index("ready(R)")
    diags = await doc.edit(at, at, "idle(R), ")
    assert [d.code for d in diags] == ["W002"]
    (w,) = diags
    assert w.range == T.Range(doc.at("idle(R)"), doc.at("idle(R)", 4))
    hover = await enc_client.text_document_hover_async(T.HoverParams(doc.ident(), doc.at("beep(R).", 1)))
    assert "type action beep(robot)." in hover.contents.value
    assert hover.range == T.Range(doc.at("beep(R)."), doc.at("beep(R).", 4))
    (loc,) = await enc_client.text_document_definition_async(T.DefinitionParams(doc.ident(), doc.at("beep(R).")))
    assert loc.range == T.Range(doc.at("beep"), doc.at("beep", 4))
    toks = await enc_client.text_document_semantic_tokens_full_async(T.SemanticTokensParams(doc.ident()))
    line = char = 0
    seen = []
    for k in range(0, len(toks.data), 5):
        dl, dc, length = toks.data[k:k + 3]
        line, char = line + dl, (char + dc if dl == 0 else dc)
        start = doc.offset(T.Position(line, char))
        end = doc.offset(T.Position(line, char + length))
        seen.append(doc.text[start:end])
    assert "/* 🤖 ☕ é */" in seen and "idle" in seen and seen.count("beep") == 2
    # Remove the insertion again (a range that ends after non-ASCII text on its line).
    start = doc.text.index("idle(R), ")
    assert [d.code for d in await doc.edit(start, start + len("idle(R), "), "")] == []
    fmt = await enc_client.text_document_formatting_async(T.DocumentFormattingParams(
        doc.ident(), T.FormattingOptions(tab_size=4, insert_spaces=True)))
    assert "ready(R) -o beep(R)." in doc.apply(fmt)


def _frame(msg: dict) -> bytes:
    body = json.dumps(msg).encode()
    return b"Content-Length: %d\r\n\r\n" % len(body) + body


def _read(stream) -> dict:
    length = None
    while True:
        line = stream.readline()
        assert line, "the server closed its output"
        if line.lower().startswith(b"content-length:"):
            length = int(line.split(b":")[1])
        elif line in (b"\r\n", b"\n") and length is not None:
            return json.loads(stream.read(length))


@pytest.mark.parametrize("offered, chosen", [(["utf-8", "utf-16"], "utf-8"), (["utf-16"], "utf-16"),
                                             (["utf-32"], "utf-32")])
def test_neovim_07_offset_encoding(offered, chosen):
    """Neovim 0.7 offers `capabilities.offsetEncoding` and reads the answer
    from `offsetEncoding` in the result."""
    server = subprocess.Popen(SERVER, cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              stderr=subprocess.DEVNULL)
    try:
        server.stdin.write(_frame({"jsonrpc": "2.0", "id": 1, "method": "initialize", "params": {
            "processId": None, "rootUri": FIXTURES.as_uri(),
            "capabilities": {"offsetEncoding": offered}}}))
        server.stdin.flush()
        reply = _read(server.stdout)
        assert reply["result"]["offsetEncoding"] == chosen
        # and it is used: a diagnostic after `é` on the line.
        server.stdin.write(_frame({"jsonrpc": "2.0", "method": "initialized", "params": {}}))
        uri = (FIXTURES / "enc_nvim07.rmr").as_uri()
        server.stdin.write(_frame({"jsonrpc": "2.0", "method": "textDocument/didOpen", "params": {
            "textDocument": {"uri": uri, "languageId": "rmr", "version": 1,
                             "text": "/* é */ p(R) -o q(R)\n"}}}))
        server.stdin.flush()
        while True:
            msg = _read(server.stdout)
            if msg.get("method") == "textDocument/publishDiagnostics":
                break
        (d,) = msg["params"]["diagnostics"]
        assert d["code"] == "E004"
        assert d["range"]["start"] == {"line": 0, "character": units("/* é */ p(R) -o q(R)", chosen)}
    finally:
        server.kill()
        server.wait()
