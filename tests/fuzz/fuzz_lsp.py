"""Fuzzer: JSON-RPC message streams against the language server (issue #11).

One input is the bytes a client writes after `initialize`: framed messages
(`Content-Length` headers), well-formed or not. The server runs in process
(the real `serve` loop on an in-memory stream, debounce 0), so an input
costs milliseconds, not a process start. A finding is:
- a traceback or an ERROR in the server's log (a handler or the checker failed);
- a request whose frame was intact that got no response (silence);
- a final probe request that gets no response (the server stopped answering);
- more than 5 s of CPU for one input (hang; CPU, so that the verdict does
  not depend on the machine's load), or an input that raises the peak RSS
  by over 1 GB.

The interface is tests/fuzz's (NAME, seeds, one, mutate; see the framework).
"""

from __future__ import annotations

import asyncio
import json
import logging
import os
import random
import re
import resource
import signal
import threading

from tests.fuzz import Finding

NAME = "lsp"
TIME_LIMIT_S = 5.0
RSS_LIMIT_KB = 1024 * 1024
URI = "file:///fuzz/workspace/doc.rmr"
ROOT_URI = "file:///fuzz/workspace"


def frame(msg) -> bytes:
    body = json.dumps(msg).encode()
    return b"Content-Length: %d\r\n\r\n" % len(body) + body


def _req(i, method, params):
    return {"jsonrpc": "2.0", "id": i, "method": method, "params": params}


def _note(method, params):
    return {"jsonrpc": "2.0", "method": method, "params": params}


INIT = frame(_req(0, "initialize", {"processId": None, "rootUri": ROOT_URI, "capabilities": {
    "general": {"positionEncodings": ["utf-8", "utf-16"]}}})) + frame(_note("initialized", {}))
TEXT = ('// é ☕ 🤖\ntype action beep(robot).\n/* café */ ready(R), N = 1 -o beep(R), count(R, N).\n'
        'ready(r1).\n?count(r1, 1).\nassert(ready(R), count(R, _), 5, beep(R)).\n')


def _pos(line, ch):
    return {"line": line, "character": ch}


def _doc(extra=None):
    return {"textDocument": {"uri": URI}, **(extra or {})}


def seeds() -> list[bytes]:
    p = _pos(2, 20)
    rng = {"start": _pos(2, 0), "end": _pos(2, 5)}
    session = [
        _note("textDocument/didOpen", {"textDocument": {"uri": URI, "languageId": "rmr", "version": 1,
                                                        "text": TEXT}}),
        _note("textDocument/didChange", {"textDocument": {"uri": URI, "version": 2}, "contentChanges": [
            {"range": {"start": _pos(2, 11), "end": _pos(2, 11)}, "text": "idle(R), "}]}),
        _req(1, "textDocument/hover", _doc({"position": p})),
        _req(2, "textDocument/definition", _doc({"position": p})),
        _req(3, "textDocument/references", _doc({"position": p, "context": {"includeDeclaration": True}})),
        _req(4, "textDocument/completion", _doc({"position": p})),
        _req(5, "textDocument/prepareRename", _doc({"position": p})),
        _req(6, "textDocument/rename", _doc({"position": p, "newName": "honk"})),
        _req(7, "textDocument/semanticTokens/full", _doc()),
        _req(8, "textDocument/semanticTokens/full/delta", _doc({"previousResultId": "1"})),
        _req(9, "textDocument/semanticTokens/range", _doc({"range": rng})),
        _req(10, "textDocument/formatting", _doc({"options": {"tabSize": 4, "insertSpaces": True}})),
        _req(11, "textDocument/codeAction", _doc({"range": rng, "context": {"diagnostics": []}})),
        _req(12, "textDocument/documentSymbol", _doc()),
        _req(13, "textDocument/foldingRange", _doc()),
        _req(14, "textDocument/documentHighlight", _doc({"position": p})),
        _req(15, "workspace/symbol", {"query": "be"}),
    ]
    malformed = [_req(20, "textDocument/hover", None), _req(21, "textDocument/hover", []),
                 _req(22, "textDocument/hover", _doc({"position": _pos(-1, 2**40)})),
                 _req(23, "textDocument/rename", {"textDocument": {"uri": "file:///etc/passwd"},
                                                  "position": _pos(0, 0), "newName": "x"}),
                 _req(24, "textDocument/formatting", {"textDocument": {"uri": 5}})]
    out = [b"".join(frame(m) for m in session), b"".join(frame(m) for m in session[:1] + malformed),
           frame(session[0]) + b"Content-Length: 9\r\n\r\n{not json" + frame(session[2]),
           b"".join(frame(m) for m in session[:2]) + frame(_req(30, "shutdown", None))
           + frame(session[3]) + frame(_note("exit", None))]
    full = dict(session[1])
    full["params"] = {"textDocument": {"uri": URI, "version": 3}, "contentChanges": [{"text": "p(" * 50}]}
    out.append(b"".join(frame(m) for m in [session[0], full] + session[2:8]))
    return out


# ------------------------------------------------------------------ mutation

WEIRD = [None, [], {}, "", "x", -1, 0, 2**31, 2**31 - 1, 2**64, 1.5, True, "\u0000", "🤖" * 100,
         "file:///etc/passwd", "file:///fuzz/workspace/../../etc/shadow", [1, [2, [3]]], {"a": None}]
METHODS = ["textDocument/hover", "textDocument/rename", "textDocument/didChange", "textDocument/didOpen",
           "textDocument/semanticTokens/full/delta", "textDocument/completion", "initialize",
           "shutdown", "workspace/symbol", "$/cancelRequest", "no/such/method"]


def _split(data: bytes) -> list[bytes] | None:
    """The bodies of a well-framed stream, or None."""
    out, i = [], 0
    while i < len(data):
        m = re.match(rb"Content-Length: (\d+)\r\n\r\n", data[i:])
        if not m:
            return None
        start = i + m.end()
        if start + int(m.group(1)) > len(data):
            return None
        out.append(data[start:start + int(m.group(1))])
        i = start + int(m.group(1))
    return out


def _mutate_json(v, rng: random.Random, depth=0):
    if depth > 6 or rng.random() < 0.15:
        return rng.choice(WEIRD) if rng.random() < 0.7 else v
    if isinstance(v, dict) and v:
        v = dict(v)
        k = rng.choice(list(v))
        r = rng.random()
        if r < 0.2:
            del v[k]
        elif r < 0.3:
            v[rng.choice(["line", "character", "id", "method", "uri", "text", "range"])] = rng.choice(WEIRD)
        else:
            v[k] = _mutate_json(v[k], rng, depth + 1)
        return v
    if isinstance(v, list) and v:
        v = list(v)
        i = rng.randrange(len(v))
        if rng.random() < 0.2:
            v.insert(i, v[i])
        else:
            v[i] = _mutate_json(v[i], rng, depth + 1)
        return v
    if isinstance(v, str):
        return rng.choice([v + rng.choice(["(", ".", "/*", "\"", "é", "\r", "\n" * 3]), v[::-1], v * 3,
                           rng.choice(METHODS)])
    if isinstance(v, int) and not isinstance(v, bool):
        return rng.choice([v + 1, v - 1, -v, v * 1000, 2**31])
    return rng.choice(WEIRD)


def mutate(data: bytes, rng: random.Random) -> bytes:
    bodies = _split(data)
    if not bodies or rng.random() < 0.2:            # byte level: framing and encoding damage
        b = bytearray(data)
        for _ in range(rng.randint(1, 4)):
            op = rng.random()
            at = rng.randrange(len(b) + 1)
            if op < 0.4 and b:
                b[min(at, len(b) - 1)] = rng.randrange(256)
            elif op < 0.7:
                b[at:at] = rng.choice([b"\r\n", b"Content-Length: 99999\r\n\r\n", b"\xff\xfe", b"{", b"]"])
            else:
                del b[at:at + rng.randint(1, 20)]
        return bytes(b)
    out = []
    for body in bodies:
        try:
            msg = json.loads(body)
        except ValueError:
            out.append(body)
            continue
        r = rng.random()
        if r < 0.5:
            msg = _mutate_json(msg, rng)
        elif r < 0.6:
            out.append(json.dumps(msg).encode())     # duplicated
        elif r < 0.65:
            continue                                  # dropped
        out.append(json.dumps(msg).encode())
    if rng.random() < 0.3:
        rng.shuffle(out)
    return b"".join(b"Content-Length: %d\r\n\r\n" % len(x) + x for x in out)


# ------------------------------------------------------------------ one input

class _Hang(BaseException):
    pass


class _Log(logging.Handler):
    def __init__(self):
        super().__init__(logging.ERROR)
        self.records: list[logging.LogRecord] = []

    def emit(self, record):
        self.records.append(record)


def _requests_in(data: bytes) -> tuple[list, bool]:
    """Ids of the intact requests in a stream (up to the first broken frame),
    and whether it shuts the server down."""
    ids, ends = [], False
    for body in _split_prefix(data):
        try:
            msg = json.loads(body)
        except (ValueError, UnicodeDecodeError, RecursionError):
            continue
        if isinstance(msg, dict) and msg.get("method") == "exit":
            ends = True
            break
        if (isinstance(msg, dict) and "method" in msg and "id" in msg
                and isinstance(msg["id"], (int, str)) and not isinstance(msg["id"], bool)
                and msg.get("jsonrpc") == "2.0" and msg.get("method") != "$/cancelRequest"):
            ids.append(msg["id"])
    return ids, ends


def _split_prefix(data: bytes) -> list[bytes]:
    """The bodies of the well-framed messages at the start of a stream."""
    out, i = [], 0
    while i < len(data):
        m = re.match(rb"Content-Length: (\d+)\r\n(?:[A-Za-z-]+: [^\r\n]*\r\n)*\r\n", data[i:])
        if not m or i + m.end() + int(m.group(1)) > len(data):
            break
        start = i + m.end()
        out.append(data[start:start + int(m.group(1))])
        i = start + int(m.group(1))
    return out


def _resident_kb() -> int:
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024
    except (OSError, IndexError, ValueError):
        return 0


def one(data: bytes) -> None:
    from rmr.lsp.server import build_server, serve
    probe = frame(_req("probe", "workspace/symbol", {"query": ""}))
    wanted, ends = _requests_in(data)
    out = bytearray()
    rss_before_kb = _resident_kb()
    peak_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss

    class Writer:
        def write(self, b: bytes):
            out.extend(b)

        def close(self):
            pass

    server = build_server(debounce=0)
    server.protocol.set_writer(Writer())
    handler = _Log()
    root = logging.getLogger()
    root.addHandler(handler)
    timer = threading.current_thread() is threading.main_thread()

    def alarm(*_):
        raise _Hang()
    old = signal.signal(signal.SIGPROF, alarm) if timer else None
    if timer:
        signal.setitimer(signal.ITIMER_PROF, TIME_LIMIT_S)
    try:
        async def run():
            reader = asyncio.StreamReader()
            reader.feed_data(INIT + data + probe)
            reader.feed_eof()
            await serve(server, reader)
            for _ in range(5):            # let the responses' callbacks run
                await asyncio.sleep(0)
        try:
            asyncio.run(run())
        except SystemExit:
            ends = True
    except _Hang:
        raise Finding("hang", f"the server took over {TIME_LIMIT_S} s of CPU on this input") from None
    finally:
        if timer:
            signal.setitimer(signal.ITIMER_PROF, 0)
            signal.signal(signal.SIGPROF, old)
        root.removeHandler(handler)
    for r in handler.records:
        if r.exc_info or r.levelno >= logging.ERROR:
            raise Finding("log", f"server logged {r.levelname}: {r.getMessage()[:300]}"
                          + (" (with a traceback)" if r.exc_info else ""))
    answered = set()
    for body in _split_prefix(bytes(out)):
        msg = json.loads(body)
        if "id" in msg and "method" not in msg:
            answered.add(json.dumps(msg["id"]))
    missing = [i for i in wanted if json.dumps(i) not in answered]
    if missing:
        raise Finding("silence", f"no response to the requests with ids {missing[:5]}")
    if not ends and _split(data) is not None and json.dumps("probe") not in answered:
        raise Finding("silence", "the server stopped answering (the final probe got no response)")
    # the limit is on what this input added: ru_maxrss is the process's
    # high-water mark (a test run that loaded everything may already be over
    # 1 GB), so only a peak raised during this call, above where it started,
    # counts
    peak_after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    if peak_after > peak_before and peak_after - rss_before_kb > RSS_LIMIT_KB:
        raise Finding("rss", f"this input raised the peak RSS by "
                      f"{(peak_after - rss_before_kb) // 1024} MB (over 1 GB)")
