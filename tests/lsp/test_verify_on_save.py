"""On save the server runs `rmrc verify`'s quick bounded check and shows a
violated assertion on the assertion, with the counterexample's length."""

from __future__ import annotations

import asyncio
import shutil
from pathlib import Path

import pytest
from lsprotocol import types as T

from tests.lsp.conftest import FIXTURES, Doc

VERIFY_PROGRAMS = Path(__file__).resolve().parents[1] / "verify" / "programs"


@pytest.fixture
def saved_program():
    """delivery_order.rmr (its assertion fails under one delivery order),
    copied into the workspace the client opens."""
    target = FIXTURES / "_verify_on_save.rmr"
    shutil.copy(VERIFY_PROGRAMS / "delivery_order.rmr", target)
    yield target
    target.unlink()


async def _wait_for(client, uri, code, seconds=60):
    for _ in range(seconds * 20):
        diags = client.diagnostics.get(uri) or []
        if any(d.code == code for d in diags):
            return diags
        await asyncio.sleep(0.05)
    raise AssertionError(f"no {code} for {uri}: {client.diagnostics.get(uri)}")


@pytest.mark.asyncio
async def test_a_violated_assertion_is_shown_on_save(client, saved_program):
    doc = Doc(client, saved_program)
    before = await doc.open()
    assert not any(d.code == "E503" for d in before)        # the model check runs on save only
    client.text_document_did_save(T.DidSaveTextDocumentParams(
        T.TextDocumentIdentifier(doc.uri)))
    diags = await _wait_for(client, doc.uri, "E503")
    e503 = next(d for d in diags if d.code == "E503")
    line = doc.text.splitlines()[e503.range.start.line]
    assert line.startswith("assert(opened(B), closed(B), 5, late(B))")
    assert "counterexample: 7 steps" in e503.message
