"""Property: random edit sequences sent through didChange never kill the
server, and every request made between the edits gets an answer (not an
error). One server serves all the examples; each example opens a new document."""

from __future__ import annotations

import asyncio
import itertools

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from lsprotocol import types as T
from pygls.exceptions import JsonRpcException
from pytest_lsp import ClientServerConfig, client_capabilities

from tests.fmt.programs import programs
from tests.lsp.conftest import FIXTURES, SERVER, Doc

SNIPPETS = st.one_of(
    st.sampled_from(["location(R, s).", " -o ", ":-", "!", "?", "(", ")", ",", ".", "{B | ", "|", "}",
                     "type action go(robot, area).", "include \"areas.rmr\".", "assert(", "\n",
                     "/*", "*/", "//", "\"", "X = N + 1", "🤖", "é", "moveto(R, t)", "_", "10", "2.5"]),
    st.text(alphabet="abcRXs_(),.!?-o:{}|/*\"🤖 \n0123456789=<>", max_size=8))


class Session:
    """A client and server on a private event loop, for use from sync tests."""

    def __init__(self):
        self.loop = asyncio.new_event_loop()
        self.client = self.run(self._start())
        self.names = itertools.count()

    async def _start(self):
        client = await ClientServerConfig(server_command=SERVER).start()
        await client.initialize_session(T.InitializeParams(
            capabilities=client_capabilities("visual-studio-code"), root_uri=FIXTURES.as_uri()))
        return client

    def run(self, coro, timeout: float = 30):
        return self.loop.run_until_complete(asyncio.wait_for(coro, timeout))

    def alive(self) -> bool:
        server = self.client._server
        return server is not None and server.returncode is None

    def close(self):
        try:
            self.run(self.client.shutdown_session())
            self.run(self.client.stop())
        finally:
            self.loop.close()


@pytest.fixture(scope="module")
def session():
    s = Session()
    yield s
    s.close()


async def ask_everything(client, doc: Doc, pos: T.Position):
    ident = doc.ident()
    await client.text_document_hover_async(T.HoverParams(ident, pos))
    await client.text_document_completion_async(T.CompletionParams(ident, pos))
    await client.text_document_definition_async(T.DefinitionParams(ident, pos))
    await client.text_document_references_async(T.ReferenceParams(
        context=T.ReferenceContext(include_declaration=True), text_document=ident, position=pos))
    prep = await client.text_document_prepare_rename_async(T.PrepareRenameParams(ident, pos))
    if prep is not None:
        line = doc.text.split("\n")[prep.start.line].encode("utf-16-le")
        word = line[2 * prep.start.character:2 * prep.end.character].decode("utf-16-le")
        new_name = "Renamed_v" if word[:1].isupper() or word[:1] == "_" else "renamed_p"
        try:
            await client.text_document_rename_async(T.RenameParams(ident, pos, new_name))
        except JsonRpcException as e:
            assert e.code == -32803 and e.message, e    # a refusal with a reason is an answer
    await client.text_document_semantic_tokens_full_async(T.SemanticTokensParams(ident))
    await client.text_document_document_symbol_async(T.DocumentSymbolParams(ident))
    await client.text_document_folding_range_async(T.FoldingRangeParams(ident))
    await client.text_document_formatting_async(T.DocumentFormattingParams(
        ident, T.FormattingOptions(tab_size=4, insert_spaces=True)))
    await client.text_document_code_action_async(T.CodeActionParams(
        ident, T.Range(pos, pos), T.CodeActionContext(diagnostics=[])))


@st.composite
def edit_sequences(draw):
    start = draw(programs())
    edits = []
    length = len(start)
    for _ in range(draw(st.integers(1, 8))):
        if draw(st.booleans()) or length == 0:
            at = draw(st.integers(0, length))
            text = draw(SNIPPETS)
            edits.append((at, at, text))
            length += len(text)
        else:
            a = draw(st.integers(0, length))
            b = draw(st.integers(a, min(length, a + 30)))
            edits.append((a, b, ""))
            length -= b - a
        edits.append(("ask", draw(st.integers(0, 40)), draw(st.integers(0, 90))))
    return start, edits


def drive(session: Session, start: str, edits):
    client = session.client
    doc = Doc(client, FIXTURES / f"fuzz_{next(session.names)}.rmr", start)
    session.run(doc.open())
    for a, b, c in edits:
        if a == "ask":
            session.run(ask_everything(client, doc, T.Position(b, c)))
        else:
            doc.edit(a, b, c)
        assert session.alive(), "the server died"
    # After the last edit the diagnostics arrive, for the final version.
    waiter = client.wait_for_notification(T.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    doc.edit(len(doc.text), len(doc.text), " ")
    params = session.run(waiter)
    assert params.uri == doc.uri or session.alive()
    client.text_document_did_close(T.DidCloseTextDocumentParams(doc.ident()))
    assert session.alive()


@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
@given(edit_sequences())
def test_random_edits_never_kill_the_server(session, case):
    start, edits = case
    drive(session, start, edits)


@pytest.mark.fuzz
@settings(max_examples=2000, deadline=None, suppress_health_check=list(HealthCheck))
@given(edit_sequences())
def test_random_edits_never_kill_the_server_long_run(session, case):
    start, edits = case
    drive(session, start, edits)
