"""The feature functions without a client: positions, and the command."""

from __future__ import annotations

import subprocess
import sys

from lsprotocol import types as T

from rmr.lsp import features as F
from rmr.lsp.analysis import analyze
from rmr.lsp.positions import LineIndex
from rmr.parser.parse import parse
from tests.lsp.conftest import ROOT


def test_positions_count_utf16_units_and_spans_count_code_points():
    text = "// 🤖é\n/* 🤖 */ p(R).\n"
    idx = LineIndex(text)
    program, _ = parse(text)
    atom = program.statements[0].atom
    assert atom.name_span.col == 9                      # code points, from 1
    assert idx.range(atom.name_span) == T.Range(T.Position(1, 9), T.Position(1, 10))
    off = text.index("p(R)")
    assert idx.position(off) == T.Position(1, 9)
    assert idx.offset(T.Position(1, 9)) == off
    assert idx.offset(T.Position(0, 5)) == text.index("é")
    assert idx.offset(T.Position(9, 0)) == len(text)        # clamped
    assert idx.offset(T.Position(0, 99)) == text.index("\n")


def test_features_work_without_a_file_and_on_empty_text():
    an = analyze("", "untitled:1", "untitled:1")
    assert F.document_symbols(an) == []
    assert F.semantic_tokens(an).data == []
    assert F.hover(an, T.Position(0, 0)) is None
    assert F.definition(an, T.Position(3, 3)) == []
    items = F.completion(an, T.Position(0, 0)).items
    assert "type" in {i.label for i in items}


def test_lsp_command_help_and_usage_errors():
    r = subprocess.run([sys.executable, "-m", "rmr.cli.rmr", "lsp", "--help"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0 and "--tcp" in r.stdout
    r = subprocess.run([sys.executable, "-m", "rmr.cli.rmr", "lsp", "--tcp", "notaport"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and "Traceback" not in r.stderr


def _frame(msg: dict) -> bytes:
    import json
    body = json.dumps(msg).encode()
    return b"Content-Length: %d\r\n\r\n" % len(body) + body


def _read_reply(conn) -> dict | None:
    """One framed message from the socket, or None when it closes first."""
    import json
    data = b""
    while b"\r\n\r\n" not in data:
        got = conn.recv(65536)
        if not got:
            return None
        data += got
    head, rest = data.split(b"\r\n\r\n", 1)
    length = int(head.split(b"\r\n")[0].split(b":")[1])
    while len(rest) < length:
        got = conn.recv(65536)
        if not got:
            return None
        rest += got
    return json.loads(rest[:length])


def test_lsp_over_tcp_needs_the_token_and_binds_to_loopback():
    import os
    import socket
    import time
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    r = subprocess.run([sys.executable, "-m", "rmr.cli.rmr", "lsp", "--tcp", str(port)],
                       capture_output=True, text=True, cwd=ROOT,
                       env={k: v for k, v in os.environ.items() if k != "RMR_LSP_TOKEN"})
    assert r.returncode == 2 and "token" in r.stderr and "Traceback" not in r.stderr
    token = "s3cret-token-for-the-test"
    server = subprocess.Popen([sys.executable, "-m", "rmr.cli.rmr", "lsp", "--tcp", str(port)],
                              cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              env={**os.environ, "RMR_LSP_TOKEN": token})
    init = {"jsonrpc": "2.0", "id": 1, "method": "initialize",
            "params": {"processId": None, "rootUri": None, "capabilities": {}}}
    try:
        for _ in range(100):
            try:
                conn = socket.create_connection(("127.0.0.1", port), timeout=10)
                break
            except OSError:
                time.sleep(0.1)
        else:
            raise AssertionError("the server did not listen")
        # Listening on loopback only: the port is not open on another address of the host.
        other = socket.gethostbyname(socket.gethostname())
        if not other.startswith("127."):
            with socket.socket() as s, __import__("pytest").raises(OSError):
                s.settimeout(2)
                s.connect((other, port))
        # Without the token: an error, then the connection is closed.
        with conn:
            conn.sendall(_frame(init))
            reply = _read_reply(conn)
            assert reply["error"]["code"] == -32600 and "token" in reply["error"]["message"]
            assert _read_reply(conn) is None
        # With a wrong token, likewise; with the right one, a session.
        with socket.create_connection(("127.0.0.1", port), timeout=10) as conn:
            bad = {**init, "params": {**init["params"], "initializationOptions": {"token": "nope"}}}
            conn.sendall(_frame(bad))
            assert "error" in _read_reply(conn)
        with socket.create_connection(("127.0.0.1", port), timeout=10) as conn:
            good = {**init, "params": {**init["params"], "initializationOptions": {"token": token}}}
            conn.sendall(_frame(good))
            reply = _read_reply(conn)
        caps = reply["result"]["capabilities"]
        assert caps["hoverProvider"] and caps["renameProvider"] and caps["completionProvider"]
        assert caps["semanticTokensProvider"]["legend"]["tokenTypes"] == F.TOKEN_TYPES
        assert caps["semanticTokensProvider"]["full"] == {"delta": True}
        assert caps["semanticTokensProvider"]["range"] is True
        assert reply["result"]["serverInfo"]["name"] == "rmr-lsp"
    finally:
        server.kill()
        server.wait()


PROGRAMS = sorted((ROOT / "tests" / "programs").rglob("*.rmr"))


def test_every_feature_on_every_feature_folder_program():
    """The front end's own test programs (many with errors of every code):
    each feature answers at every token of each, without raising."""
    from rmr.lsp.fixes import code_actions
    from rmr.parser.parse import lex
    assert PROGRAMS
    for path in PROGRAMS:
        text = path.read_text(encoding="utf-8", errors="replace")
        an = analyze(text, str(path), path.as_uri())
        assert len(F.diagnostics(an)) == len(an.diagnostics)
        F.document_symbols(an)
        F.semantic_tokens(an)
        F.folding_ranges(an)
        F.formatting(an)
        for d in F.diagnostics(an):
            code_actions(an, d.range, [d])
        for tok in lex(text).tokens:
            pos = an.index.position(tok.start_pos)
            F.hover(an, pos)
            F.definition(an, pos)
            F.references(an, pos)
            F.completion(an, pos)
            try:
                renamable = F.prepare_rename(an, pos) is not None
            except F.FeatureError:          # e.g. declared in the stdlib: refused with a reason
                renamable = False
            if renamable:
                try:
                    F.rename(an, pos, "Renamed" if tok.value[:1].isupper() or tok.value[:1] == "_"
                             else "renamed")
                except F.FeatureError:
                    pass


def apply_edits(text: str, edits: list[T.TextEdit]) -> str:
    idx = LineIndex(text)
    for e in sorted(edits, key=lambda e: (e.range.start.line, e.range.start.character), reverse=True):
        text = text[:idx.offset(e.range.start)] + e.new_text + text[idx.offset(e.range.end):]
        idx = LineIndex(text)
    return text


def test_a_quick_fix_removes_the_diagnostic_it_fixes():
    from rmr.lsp.fixes import code_actions
    fixed = 0
    for path in PROGRAMS:
        text = path.read_text(encoding="utf-8", errors="replace")
        an = analyze(text, str(path), path.as_uri())
        for d in F.diagnostics(an):
            for action in code_actions(an, d.range, [d]):
                after = apply_edits(text, action.edit.changes[an.uri])
                again = analyze(after, str(path), path.as_uri())
                before_n = sum(1 for x in an.diagnostics if x.code == d.code)
                after_n = sum(1 for x in again.diagnostics if x.code == d.code)
                assert after_n < before_n, (path.name, d.code, action.title, after)
                fixed += 1
    assert fixed >= 5


def test_quick_fix_for_a_missing_dot_at_the_end_of_the_file():
    from rmr.lsp.fixes import code_actions
    for text in ["p(r1).\np(R) -o q(R)", "p(r1).\np(R) -o q(R)\n\n// the end\n", "/* é 🤖 */ p(r1)"]:
        an = analyze(text, "/tmp/eof.rmr", "file:///tmp/eof.rmr", encoding="utf-8")
        (d,) = [d for d in F.diagnostics(an) if d.code == "E004"]
        (action,) = code_actions(an, d.range, [d])
        assert action.title == "Insert `.` at the end of the statement" and action.is_preferred
        idx = LineIndex(text, "utf-8")
        (edit,) = action.edit.changes[an.uri]
        at = idx.offset(edit.range.start)
        fixed = text[:at] + edit.new_text + text[at:]
        assert not [x for x in analyze(fixed, "/tmp/eof.rmr", "file:///tmp/eof.rmr").diagnostics
                    if x.code in ("E004", "E007")], fixed
    # Not offered where a `.` would not end the statement.
    an = analyze("p(r1", "/tmp/eof.rmr", "file:///tmp/eof.rmr")
    (d,) = [d for d in F.diagnostics(an) if d.code == "E004"]
    assert code_actions(an, d.range, [d]) == []
