"""Every request gets exactly one response carrying its id, whatever the id
looks like; an id that is neither a number nor a string is answered with id
null (JSON-RPC 2.0 §5). The fuzzer's finding (tests/fuzz/crashes/lsp/): a
notification method sent with an id (`didOpen` with a long emoji id,
`didChange` with id -1) was handled as the notification and never answered."""

from __future__ import annotations

import asyncio
import json

import pytest

from tests.fuzz import CRASHES
from tests.fuzz.fuzz_lsp import INIT, URI, _split_prefix, frame

POS = {"line": 0, "character": 0}
HOVER = {"textDocument": {"uri": URI}, "position": POS}
OPEN = {"textDocument": {"uri": URI, "languageId": "rmr", "version": 1, "text": "p(R) -o q(R).\n"}}


def exchange(*messages) -> list[dict]:
    """The messages the server writes after `initialize` for these messages."""
    from rmr.lsp.server import build_server, serve
    out = bytearray()

    class Writer:
        def write(self, b: bytes):
            out.extend(b)

        def close(self):
            pass

    server = build_server(debounce=0)
    server.protocol.set_writer(Writer())

    async def run():
        reader = asyncio.StreamReader()
        reader.feed_data(INIT + b"".join(m if isinstance(m, bytes) else frame(m) for m in messages))
        reader.feed_eof()
        await serve(server, reader)
        for _ in range(5):
            await asyncio.sleep(0)
    asyncio.run(run())
    return [json.loads(b) for b in _split_prefix(bytes(out))][1:]      # [0] answers initialize


def responses(msgs, msg_id) -> list[dict]:
    return [m for m in msgs if "method" not in m and m.get("id") == msg_id
            and type(m.get("id")) is type(msg_id)]


@pytest.mark.parametrize("msg_id", [-1, 2**31, 2**64, "🤖" * 100, "a\u0000b\r\n", "", "0"])
def test_a_request_with_any_number_or_string_id_is_answered_with_that_id(msg_id):
    msgs = exchange({"jsonrpc": "2.0", "method": "textDocument/didOpen", "params": OPEN},
                    {"jsonrpc": "2.0", "id": msg_id, "method": "textDocument/hover", "params": HOVER})
    (reply,) = responses(msgs, msg_id)
    assert "result" in reply and "type p(robot)." in json.dumps(reply["result"])


@pytest.mark.parametrize("method,params", [
    ("textDocument/didOpen", OPEN),
    ("textDocument/didChange", {"textDocument": {"uri": URI, "version": 2}, "contentChanges": [{"text": "p(R)."}]}),
    ("textDocument/didClose", {"textDocument": {"uri": URI}}),
    ("initialized", {}),
    ("$/setTrace", {"value": "off"}),
    ("$/cancelRequest", {"id": 1}),
    ("workspace/didChangeConfiguration", {"settings": {}}),
])
@pytest.mark.parametrize("msg_id", [-1, 7, "🤖🤖"])
def test_a_notification_sent_with_an_id_gets_method_not_found(method, params, msg_id):
    msgs = exchange({"jsonrpc": "2.0", "id": msg_id, "method": method, "params": params},
                    {"jsonrpc": "2.0", "id": "after", "method": "workspace/symbol", "params": {"query": ""}})
    (reply,) = responses(msgs, msg_id)
    assert reply["error"]["code"] == -32601 and "notification" in reply["error"]["message"]
    assert len(responses(msgs, "after")) == 1          # and the server goes on answering


def test_a_notification_sent_with_an_id_is_not_carried_out():
    msgs = exchange({"jsonrpc": "2.0", "id": 3, "method": "textDocument/didOpen", "params": OPEN},
                    {"jsonrpc": "2.0", "id": 4, "method": "textDocument/hover", "params": HOVER})
    assert responses(msgs, 3)[0]["error"]["code"] == -32601
    assert "error" in responses(msgs, 4)[0]             # the document was never opened


@pytest.mark.parametrize("msg_id", [1.5, True, False, [1], {"a": 1}])
def test_an_id_that_is_neither_number_nor_string_is_answered_with_id_null(msg_id):
    msgs = exchange({"jsonrpc": "2.0", "id": msg_id, "method": "textDocument/hover", "params": HOVER})
    errors = [m for m in msgs if "method" not in m and m.get("id") is None]
    assert len(errors) == 1 and errors[0]["error"]["code"] == -32600


def test_an_id_null_notification_is_still_carried_out():
    """id null is not a request id (JSON-RPC reserves it for unanswerable
    errors): the notification is handled, nothing is answered for it."""
    msgs = exchange({"jsonrpc": "2.0", "id": None, "method": "textDocument/didOpen", "params": OPEN},
                    {"jsonrpc": "2.0", "id": 4, "method": "textDocument/hover", "params": HOVER})
    assert "type p(robot)." in json.dumps(responses(msgs, 4)[0]["result"])
    assert not [m for m in msgs if "method" not in m and m.get("id") is None]


@pytest.mark.parametrize("path", sorted((CRASHES / "lsp").glob("*.bin")), ids=lambda p: p.name)
def test_the_fuzzers_reproducers_are_answered(path):
    from tests.fuzz import fuzz_lsp
    fuzz_lsp.one(path.read_bytes())         # raises Finding("silence") on the old server
    msgs = exchange(path.read_bytes())
    sent = json.loads(_split_prefix(path.read_bytes())[0])
    assert responses(msgs, sent["id"])[0]["error"]["code"] == -32601
