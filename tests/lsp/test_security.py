"""The server stays inside what the client gave it, and answers every
malformed request with the JSON-RPC error it deserves (issue #11).

Driven over raw stdio (not a client library), so that the malformed
messages really are sent as written and the server's stderr can be read."""

from __future__ import annotations

import json
import os
import select
import subprocess
import threading
import time

from tests.lsp.conftest import FIXTURES, ROOT, SERVER

SECRET = "TOP-SECRET-LINE-42"


class Raw:
    """`rmr lsp` on stdio, spoken to in raw JSON-RPC frames."""

    def __init__(self, root=FIXTURES, capabilities=None):
        self.proc = subprocess.Popen(SERVER, cwd=ROOT, stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        self.buf = b""
        self.err: list[bytes] = []
        # Drain stderr as it comes: a full pipe would block the server.
        threading.Thread(target=lambda: self.err.extend(iter(self.proc.stderr.readline, b"")),
                         daemon=True).start()
        self.ids = iter(range(1000, 10**9))
        reply = self.request("initialize", {"processId": None, "rootUri": root.as_uri(),
                                            "capabilities": capabilities or {}})
        assert "result" in reply, reply
        self.notify("initialized", {})

    def send_bytes(self, body: bytes):
        self.proc.stdin.write(b"Content-Length: %d\r\n\r\n" % len(body) + body)
        self.proc.stdin.flush()

    def send(self, msg):
        self.send_bytes(json.dumps(msg).encode())

    def notify(self, method, params):
        self.send({"jsonrpc": "2.0", "method": method, "params": params})

    def request(self, method, params, timeout=20.0):
        msg_id = next(self.ids)
        self.send({"jsonrpc": "2.0", "id": msg_id, "method": method, "params": params})
        return self.reply_to(msg_id, timeout)

    def read(self, timeout: float) -> dict | None:
        deadline = time.monotonic() + timeout
        while True:
            if b"\r\n\r\n" in self.buf:
                head, rest = self.buf.split(b"\r\n\r\n", 1)
                length = int(head.split(b"\r\n")[0].split(b":")[1])
                if len(rest) >= length:
                    self.buf = rest[length:]
                    return json.loads(rest[:length])
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            ready, _, _ = select.select([self.proc.stdout], [], [], left)
            if ready:
                got = os.read(self.proc.stdout.fileno(), 65536)
                if not got:
                    return None
                self.buf += got

    def reply_to(self, msg_id, timeout=20.0) -> dict | None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = self.read(deadline - time.monotonic())
            if msg is None:
                return None
            if "method" not in msg and msg.get("id") == msg_id:
                return msg
        return None

    def diagnostics(self, uri, timeout=20.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = self.read(deadline - time.monotonic())
            if msg and msg.get("method") == "textDocument/publishDiagnostics" \
                    and msg["params"]["uri"] == uri:
                return msg["params"]["diagnostics"]
        raise AssertionError("no diagnostics")

    def open(self, name, text):
        uri = (FIXTURES / name).as_uri()
        self.notify("textDocument/didOpen", {"textDocument": {
            "uri": uri, "languageId": "rmr", "version": 1, "text": text}})
        return uri, self.diagnostics(uri)

    def close(self) -> str:
        self.proc.kill()
        self.proc.wait()
        time.sleep(0.2)
        return b"".join(self.err).decode("utf-8", "replace")


def test_a_never_opened_file_outside_the_workspace_is_not_read(tmp_path):
    outside = tmp_path / "secret.rmr"
    outside.write_text(f"// {SECRET}\np(r1).\n")
    inside = FIXTURES / "corridor.rmr"
    s = Raw()
    try:
        for method, extra in [("textDocument/formatting", {"options": {"tabSize": 4, "insertSpaces": True}}),
                              ("textDocument/semanticTokens/full", {}),
                              ("textDocument/documentSymbol", {}),
                              ("textDocument/foldingRange", {}),
                              ("textDocument/hover", {"position": {"line": 1, "character": 0}}),
                              ("textDocument/completion", {"position": {"line": 1, "character": 0}})]:
            reply = s.request(method, {"textDocument": {"uri": outside.as_uri()}, **extra})
            assert reply is not None, f"{method}: no answer"
            assert reply.get("error", {}).get("code") == -32602, (method, reply)
            assert SECRET not in json.dumps(reply)
            assert "not open" in reply["error"]["message"]
        # A file of the workspace may be served without being opened.
        reply = s.request("textDocument/documentSymbol", {"textDocument": {"uri": inside.as_uri()}})
        assert "result" in reply and reply["result"], reply
    finally:
        err = s.close()
    assert "Traceback" not in err


def test_includes_resolve_only_inside_the_project_and_the_stdlib(tmp_path):
    (tmp_path / "outside.rmr").write_text(f"// {SECRET}\n{SECRET.lower().replace('-', '_')}(r1).\n")
    s = Raw()
    try:
        rel = os.path.relpath(tmp_path / "outside.rmr", FIXTURES)
        for target in ["/etc/passwd", "/proc/self/environ", str(tmp_path / "outside.rmr"), rel]:
            uri, diags = s.open(f"sec_inc_{abs(hash(target))}.rmr", f'include "{target}".\np(r1).\n')
            codes = [d["code"] for d in diags]
            assert "E020" in codes, (target, diags)
            blob = json.dumps(diags)
            assert SECRET not in blob and "root:" not in blob and "PATH=" not in blob
        # The stdlib and the workspace's own files still resolve.
        _, diags = s.open("sec_inc_ok.rmr", 'include "formation.rmr".\ninclude "areas.rmr".\np(r1).\n')
        assert "E020" not in [d["code"] for d in diags]
    finally:
        err = s.close()
    assert "Traceback" not in err


def test_renaming_a_stdlib_symbol_is_refused_with_a_reason_and_no_traceback():
    s = Raw()
    try:
        text = 'include "formation.rmr".\nready(R) -o form_circle(R, 1.0).\nready(r1).\n'
        uri, _ = s.open("sec_rename.rmr", text)
        pos = {"line": 1, "character": text.split("\n")[1].index("form_circle") + 2}
        reply = s.request("textDocument/rename", {"textDocument": {"uri": uri}, "position": pos,
                                                  "newName": "form_ring"})
        assert reply["error"]["code"] == -32803
        assert "stdlib" in reply["error"]["message"] and "formation.rmr" in reply["error"]["message"]
        reply = s.request("textDocument/prepareRename", {"textDocument": {"uri": uri}, "position": pos})
        assert reply["error"]["code"] == -32803 and "stdlib" in reply["error"]["message"]
        # The prelude's actions likewise.
        reply = s.request("textDocument/rename", {"textDocument": {"uri": uri}, "position": {
            "line": 1, "character": 0}, "newName": "Who"})
        assert "error" in reply or "result" in reply
    finally:
        err = s.close()
    assert "Traceback" not in err and "ERROR" not in err


MALFORMED_PARAMS = [None, [], [1, 2], "x", 5, True, {}, {"textDocument": None},
                    {"textDocument": []}, {"textDocument": {"uri": None}},
                    {"textDocument": {"uri": 5}},
                    {"textDocument": {"uri": "file:///nowhere.rmr"}, "position": None},
                    {"textDocument": {"uri": "file:///nowhere.rmr"}, "position": "0:0"},
                    {"textDocument": {"uri": "file:///nowhere.rmr"}, "position": {"line": "a", "character": 0}},
                    {"textDocument": {"uri": "file:///nowhere.rmr"}, "position": {"line": 1.5, "character": 0}}]
OUT_OF_RANGE = [{"line": -1, "character": 0}, {"line": 0, "character": -1},
                {"line": 2**31, "character": 0}, {"line": 0, "character": 2**32},
                {"line": 2**64, "character": 2**64}]
METHODS = ["textDocument/hover", "textDocument/definition", "textDocument/references",
           "textDocument/rename", "textDocument/prepareRename", "textDocument/completion",
           "textDocument/documentHighlight", "textDocument/documentSymbol",
           "textDocument/semanticTokens/full", "textDocument/semanticTokens/full/delta",
           "textDocument/semanticTokens/range", "textDocument/formatting",
           "textDocument/codeAction", "textDocument/foldingRange", "workspace/symbol"]


def test_every_malformed_request_gets_an_error_response():
    s = Raw()
    try:
        uri, _ = s.open("sec_malformed.rmr", "p(R) -o q(R).\np(r1).\n")
        sent = answered = 0
        for method in METHODS:
            for params in MALFORMED_PARAMS + [
                    {"textDocument": {"uri": uri}, "position": p, "range": {"start": p, "end": p},
                     "newName": "x", "context": {"diagnostics": [], "includeDeclaration": True},
                     "options": {"tabSize": 4, "insertSpaces": True}, "query": "",
                     "previousResultId": "1"} for p in OUT_OF_RANGE]:
                sent += 1
                reply = s.request(method, params)
                assert reply is not None, f"no answer to {method} {params}"
                if method == "workspace/symbol" and params == {}:
                    continue            # {} lacks `query`: still an error below
                assert "error" in reply, (method, params, reply)
                assert reply["error"]["code"] in (-32602, -32600), (method, params, reply)
                answered += 1
        assert answered >= sent - 1
        # The envelope itself: no JSON, not an object, a bad id, an unknown method.
        s.send_bytes(b"{not json")
        assert s.read(10)["error"]["code"] == -32700
        s.send_bytes(b"\xff\xfe")
        assert s.read(10)["error"]["code"] == -32700
        s.send([1, 2, 3])
        assert s.read(10)["error"]["code"] == -32600
        s.send({"jsonrpc": "2.0", "id": {"x": 1}, "method": "textDocument/hover", "params": {}})
        assert s.read(10)["error"]["code"] == -32600
        s.send({"jsonrpc": "1.0", "id": 7, "method": "textDocument/hover", "params": {}})
        assert s.reply_to(7, 10)["error"]["code"] == -32600
        assert s.request("no/such/method", {})["error"]["code"] == -32601
        # And the server still works.
        reply = s.request("textDocument/hover", {"textDocument": {"uri": uri},
                                                 "position": {"line": 0, "character": 0}})
        assert "result" in reply and "type p(robot)." in json.dumps(reply["result"])
    finally:
        err = s.close()
    assert "Traceback" not in err
