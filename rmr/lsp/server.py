"""The pygls server: documents in, features out. A thin layer: each handler
finds the document's analysis and calls the matching function of
`features` or `fixes`; nothing here knows RMR.

What the server owns itself rather than leaving to pygls:
- the open documents (incremental edits applied to an `IncrementalAnalysis`,
  with the positions in the encoding negotiated at `initialize`);
- the JSON-RPC envelope: every malformed request gets its error response
  (-32700 unreadable JSON, -32600 not a request or an id that is neither a
  number nor a string (answered with id null), -32601 an unknown method or a
  notification sent with an id, -32602 bad params), and a
  refused request (-32803) is logged without a traceback;
- confinement: it serves only documents the client opened and files inside
  the workspace folders, and includes resolve inside the project root and
  the stdlib;
- over TCP, the token check of the first message.
"""

from __future__ import annotations

import asyncio
import hmac
import json
import logging
import os
import re
import sys
import time
from dataclasses import dataclass, field

from lsprotocol import types as T
from pygls.exceptions import JsonRpcException, JsonRpcInvalidParams
from pygls.lsp.server import LanguageServer
from pygls.protocol import LanguageServerProtocol, lsp_method
from pygls.protocol.json_rpc import (JsonRPCNotification, JsonRPCRequestMessage,
                                     JsonRPCResponseMessage, ResponseErrorMessage)
from pygls.uris import from_fs_path, to_fs_path

from rmr import __version__
from rmr.diagnostics import Diagnostic
from rmr.lsp import features as F
from rmr.lsp.analysis import Analysis, analyze
from rmr.lsp.fixes import code_actions
from rmr.lsp.incremental import IncrementalAnalysis, LiveAnalysis
from rmr.lsp.positions import UINTEGER_MAX, UTF16, LineIndex, choose_encoding
from rmr.parser.ast import Span
from rmr.parser.parse import MAX_FILE_BYTES, decode_source, parse
from rmr.typecheck import stdlib_dir
from rmr.typecheck.incremental import check_program_state

log = logging.getLogger(__name__)
DEBOUNCE_SECONDS = 0.15
MAX_WORKSPACE_FILES = 500
TOKEN_ENV = "RMR_LSP_TOKEN"


class Refused(JsonRpcException):
    """A well-formed request the server will not carry out (LSP RequestFailed)."""
    CODE = -32803


class BadParams(JsonRpcInvalidParams):
    """Params that name no document we may serve, or positions out of range."""


def _inside(path: str, root: str) -> bool:
    path, root = os.path.realpath(path), os.path.realpath(root)
    return path == root or path.startswith(root.rstrip(os.sep) + os.sep)


# ------------------------------------------------------------------ documents

@dataclass(eq=False)
class OpenDoc:
    uri: str
    path: str
    version: int | None
    inc: IncrementalAnalysis
    view: tuple | None = None               # (snapshot, Analysis) for the features
    tokens: dict = field(default_factory=dict)   # result id -> data
    next_result: int = 0
    too_big: bool = False


class RmrProtocol(LanguageServerProtocol):
    """pygls' protocol with the envelope checks, the token check and the
    encoding negotiation (also Neovim 0.7's `offsetEncoding`)."""

    def __init__(self, server, converter):
        super().__init__(server, converter)
        self.offered_offset_encoding = None
        self.token: str | None = None        # required in initializationOptions (TCP)
        self.authenticated = True

    # -- the envelope
    def structure_message(self, data):
        return data                          # structured at the top level, in handle_message

    def handle_message(self, raw):
        if not isinstance(raw, dict):
            self._reply_error(None, -32600, "a JSON-RPC message must be an object")
            return
        has_id = "id" in raw
        msg_id = raw.get("id")
        if has_id and (isinstance(msg_id, bool) or not isinstance(msg_id, (int, str, type(None)))):
            self._reply_error(None, -32600, "`id` must be a number or a string")
            return
        method = raw.get("method")
        if raw.get("jsonrpc") != "2.0" or ("method" in raw and not isinstance(method, str)) or (
                "method" not in raw and not has_id):
            if has_id and "method" in raw:
                self._reply_error(msg_id, -32600, "not a JSON-RPC 2.0 request")
            else:
                log.warning("ignoring a message that is not JSON-RPC 2.0")
            return
        if self._shutdown and method != "exit":
            if has_id and "method" in raw:
                self._reply_error(msg_id, -32600, "the server is shutting down")
            return
        if not self.authenticated:
            if method != T.INITIALIZE or not self._token_ok(raw):
                if has_id:
                    self._reply_error(msg_id, -32600, "unauthorized: send the server's token "
                                      "as initializationOptions.token in `initialize`")
                log.warning("closing a connection that did not give the token")
                self._close_connection()
                return
            self.authenticated = True
        if method == T.INITIALIZE:
            self._init_id = msg_id
            params = raw.get("params")
            caps = params.get("capabilities") if isinstance(params, dict) else None
            self.offered_offset_encoding = caps.get("offsetEncoding") if isinstance(caps, dict) else None
        if msg_id is not None and isinstance(method, str) and _is_notification(self.get_message_type(method)):
            # pygls would structure it as the notification and drop the id:
            # the client waits for an answer that never comes
            self._reply_error(msg_id, -32601, f"`{method}` is a notification, not a request: "
                              "send it without an `id`")
            return
        try:
            message = self._structure(raw)
        except Exception as e:              # noqa: BLE001 - reported to the client
            if has_id and "method" in raw:
                self._reply_error(msg_id, -32602, f"invalid params for `{method}`: "
                                  f"{_reason(e)}")
            else:
                log.warning("ignoring a malformed %s: %s", method or "response", _reason(e))
            return
        if has_id and "method" in raw and not _positions_ok(raw.get("params")):
            self._reply_error(msg_id, -32602, "a position's line or character is outside 0..2^31-1")
            return
        super().handle_message(message)

    def _structure(self, data: dict):
        """pygls' `structure_message`, without its traceback in the log."""
        conv = self._converter
        if "id" in data:
            if "error" in data:
                return conv.structure(data, ResponseErrorMessage)
            if "method" in data:
                return conv.structure(data, self.get_message_type(data["method"]) or JsonRPCRequestMessage)
            return conv.structure(data, self._result_types.pop(data["id"], None) or JsonRPCResponseMessage)
        return conv.structure(data, self.get_message_type(data.get("method", "")) or JsonRPCNotification)

    def _token_ok(self, raw) -> bool:
        params = raw.get("params")
        opts = params.get("initializationOptions") if isinstance(params, dict) else None
        given = opts.get("token") if isinstance(opts, dict) else None
        return isinstance(given, str) and self.token is not None and hmac.compare_digest(
            given.encode(), self.token.encode())

    def _close_connection(self):
        writer = self.writer
        close = getattr(writer, "close", None)
        if close is not None:
            close()
        self.writer = None

    def _reply_error(self, msg_id, code: int, message: str):
        log.info("answering %s with error %d: %s", msg_id, code, message)
        self._send_data({"jsonrpc": "2.0", "id": msg_id, "error": {"code": code, "message": message}})

    def _send_handler_result(self, future, *, msg_id):
        """Refusals and bad params go back as errors, without a traceback."""
        if not future.cancelled():
            exc = future.exception()
            if isinstance(exc, (Refused, BadParams)):
                self._request_futures.pop(msg_id, None)
                log.info("request %s refused: %s", msg_id, exc.message)
                self._send_response(msg_id, error=exc.to_response_error())
                return
        super()._send_handler_result(future, msg_id=msg_id)

    # -- encoding
    @lsp_method(T.INITIALIZE)
    def lsp_initialize(self, params: T.InitializeParams):
        result = yield from super().lsp_initialize(params)
        general = params.capabilities.general
        offered = general.position_encodings if general is not None else None
        server: RmrServer = self._server
        if offered:
            server.encoding = choose_encoding(offered)
            result.capabilities.position_encoding = server.encoding
            extra = {}
        elif isinstance(self.offered_offset_encoding, list) and self.offered_offset_encoding:
            server.encoding = choose_encoding(self.offered_offset_encoding)
            result.capabilities.position_encoding = None
            extra = {"offsetEncoding": server.encoding}
        else:
            server.encoding = UTF16
            result.capabilities.position_encoding = UTF16
            extra = {}
        self._init_extra = extra
        opts = params.initialization_options
        if isinstance(opts, dict) and opts.get("verifyOnSave") is False:
            server.verify_on_save = False       # no model check on save
        return result

    def _send_response(self, msg_id, result=None, error=None):
        extra = getattr(self, "_init_extra", None)
        if error is None and extra and msg_id == getattr(self, "_init_id", object()):
            self._init_extra = None
            body = {"jsonrpc": "2.0", "id": msg_id, "result": self._converter.unstructure(result)}
            body["result"].update(extra)
            self._send_data(body)
            return
        super()._send_response(msg_id, result, error)


def _is_notification(message_type) -> bool:
    """An LSP message type with no `id` field: a notification."""
    fields = getattr(message_type, "__attrs_attrs__", None)
    return fields is not None and not any(f.name == "id" for f in fields)


def _reason(e: BaseException) -> str:
    subs = getattr(e, "exceptions", None)
    if subs:
        return "; ".join(_reason(s) for s in subs[:3])
    cause = e.__cause__
    return _reason(cause) if cause is not None else (str(e) or type(e).__name__)[:200]


def _positions_ok(params, depth: int = 0) -> bool:
    """Every `line`/`character` number in the params within LSP's uinteger."""
    if depth > 32:
        return True
    if isinstance(params, dict):
        for k, v in params.items():
            if k in ("line", "character") and isinstance(v, int) and not 0 <= v <= UINTEGER_MAX:
                return False
            if isinstance(v, (dict, list)) and not _positions_ok(v, depth + 1):
                return False
    elif isinstance(params, list):
        return all(_positions_ok(v, depth + 1) for v in params[:10_000])
    return True


class RmrServer(LanguageServer):
    def __init__(self, debounce: float = DEBOUNCE_SECONDS):
        super().__init__("rmr-lsp", __version__, protocol_cls=RmrProtocol,
                         text_document_sync_kind=T.TextDocumentSyncKind.Incremental)
        self.debounce = debounce
        self.encoding = UTF16
        self.docs: dict[str, OpenDoc] = {}
        self.pending: dict[str, asyncio.TimerHandle] = {}
        self.disk: dict[str, tuple[float, Analysis]] = {}
        self.workspace_files: dict[str, tuple[float, object]] = {}
        # uri -> (document version, diagnostics of `rmrc verify`'s quick check on save)
        self.model_diags: dict[str, tuple[int, list]] = {}
        self.verify_on_save = True

    # -- where we may read
    def roots(self) -> list[str]:
        out = []
        try:
            ws = self.workspace
        except RuntimeError:
            return out
        for f in ws.folders.values():
            p = to_fs_path(f.uri)
            if p:
                out.append(p)
        if ws.root_path:
            out.append(ws.root_path)
        return out

    def in_workspace(self, path: str) -> bool:
        return any(_inside(path, r) for r in self.roots())

    def editable(self, path: str) -> bool:
        """A file a rename or fix may change: an open document or a file of
        the workspace, never the stdlib."""
        if _inside(path, stdlib_dir()):
            return False
        return self.in_workspace(path) or any(
            os.path.realpath(d.path) == os.path.realpath(path) for d in self.docs.values())

    def open_texts(self) -> dict[str, str]:
        return {os.path.realpath(d.path): d.inc.doc.text for d in self.docs.values()}

    def resolver(self, main_path: str):
        """Where an include may come from: the project (the workspace folders,
        or the main file's directory when there are none) and the stdlib."""
        roots = self.roots() or [os.path.dirname(main_path)]
        allowed = [*roots, stdlib_dir()]
        texts = self.open_texts()

        def resolve(name: str, base: str) -> str | None:
            for d in (base, stdlib_dir()):
                cand = os.path.join(d, name) if d else name
                if not any(_inside(cand, r) for r in allowed):
                    continue
                if os.path.realpath(cand) in texts or os.path.isfile(cand):
                    return cand
            return None

        def read_file(p: str) -> str | None:
            return texts.get(os.path.realpath(p))
        return resolve, read_file

    def check(self, path: str):
        resolve, read_file = self.resolver(path)

        def run(program, diags):
            try:
                return check_program_state(program, diags, read_file=read_file, resolve=resolve)
            except RecursionError:
                log.warning("%s nests too deeply for the checker; syntax only", path)
            except Exception:           # noqa: BLE001 - a checker bug; keep serving
                log.exception("the checker failed on %s; syntax only", path)
            return None
        return run

    # -- documents
    def path_of(self, uri: str) -> str:
        if uri.startswith("file:"):
            return to_fs_path(uri) or uri
        return uri

    def open_doc(self, item: T.TextDocumentItem) -> OpenDoc:
        path = self.path_of(item.uri)
        text = item.text
        doc = OpenDoc(item.uri, path, item.version, IncrementalAnalysis(path, ""))
        doc.too_big = len(text) > MAX_FILE_BYTES
        if not doc.too_big:
            doc.inc.set_text(text)
        self.docs[item.uri] = doc
        return doc

    def change_doc(self, params: T.DidChangeTextDocumentParams) -> OpenDoc | None:
        doc = self.docs.get(params.text_document.uri)
        if doc is None:
            log.warning("didChange for %s, which is not open", params.text_document.uri)
            return None
        inc = doc.inc
        for change in params.content_changes:
            if isinstance(change, T.TextDocumentContentChangePartial):
                index = inc.index(self.encoding)
                a, b = index.offset(change.range.start), index.offset(change.range.end)
                if b < a:
                    a, b = b, a
                if doc.too_big:
                    continue
                inc.edit(a, b, change.text)
            else:
                doc.too_big = len(change.text) > MAX_FILE_BYTES
                inc.set_text("" if doc.too_big else change.text)
        doc.version = params.text_document.version
        return doc          # doc.view is replaced when a feature asks (dropping it costs)

    def document(self, uri: str) -> "OpenDoc | Analysis":
        """The open document `uri`, or the analysis of a workspace file read
        from disk; anything else is refused (never read)."""
        if not isinstance(uri, str):
            raise BadParams("the document URI must be a string")
        doc = self.docs.get(uri)
        if doc is not None:
            return doc
        path = self.path_of(uri) if uri.startswith("file:") else None
        if path is None or not self.in_workspace(path) or not os.path.isfile(path):
            raise BadParams(f"{uri} is not open in the editor and not a file of the workspace")
        mtime = os.path.getmtime(path)
        cached = self.disk.get(uri)
        if cached is None or cached[0] != mtime:
            with open(path, "rb") as f:
                data = f.read(MAX_FILE_BYTES + 1)
            text, _ = decode_source(data, path)
            resolve, read_file = self.resolver(path)
            an = analyze(text or "", path, uri, read_file=read_file, encoding=self.encoding,
                         resolve=resolve)
            an.editable = self.editable
            cached = self.disk[uri] = (mtime, an)
        return cached[1]

    def analysis(self, uri: str) -> Analysis:
        doc = self.document(uri)
        if isinstance(doc, Analysis):
            return doc
        snap = doc.inc.analyse(self.check(doc.path))
        if doc.view is not None and doc.view[0] is snap:
            return doc.view[1]
        an = LiveAnalysis(doc.inc, doc.uri, self.encoding, self.editable)
        doc.view = (snap, an)
        return an

    # -- diagnostics
    def publish(self, uri: str) -> None:
        self.pending.pop(uri, None)
        doc = self.docs.get(uri)
        if doc is None:
            return
        started = time.perf_counter()
        if doc.too_big:
            diags = json.dumps([F.diagnostic_dict(LineIndex("", self.encoding), Diagnostic(
                "E006", f"file is larger than the limit of {MAX_FILE_BYTES} bytes; not analysed",
                Span(doc.path, 1, 1, 1, 1)), doc.path, uri, self._related)])
        else:
            doc.inc.analyse(self.check(doc.path))
            diags = doc.inc.diagnostics_json(self.encoding, uri, self._related)
            model = self.model_diags.get(uri)
            if model is not None and model[0] == doc.version and model[1]:
                index = LineIndex(doc.inc.doc.text, self.encoding)    # real (file) positions
                extra = [F.diagnostic_dict(index, d, doc.path, uri, self._related)
                         for d in model[1]]
                diags = json.dumps(json.loads(diags) + extra)
        self.send_json('{"jsonrpc": "2.0", "method": "textDocument/publishDiagnostics", '
                       f'"params": {{"uri": {json.dumps(uri)}, "version": {json.dumps(doc.version)}, '
                       f'"diagnostics": {diags}}}}}')
        log.debug("diagnostics for %s in %.1f ms", uri, (time.perf_counter() - started) * 1e3)

    def check_model(self, uri: str) -> None:
        """On save: `rmrc verify`'s quick bounded check (rmr.verify.quick_check:
        a few robots, a small state budget) off the event loop; a violated
        assertion, an unreachable goal, a livelock, fault or deadlock shows as
        a diagnostic on what it concerns, with the counterexample's length.
        Skipped while the document has errors; dropped if it changed since."""
        doc = self.docs.get(uri)
        if doc is None or doc.too_big or not self.verify_on_save:
            return
        snap = doc.inc.snapshot
        if snap is None or snap.checked is None or any(
                d.is_error for d in snap.checked.diagnostics):
            self.model_diags.pop(uri, None)
            return
        version, path = doc.version, doc.path

        def run():
            from rmr.verify import quick_check
            try:
                return quick_check(path)
            except Exception:           # noqa: BLE001 - an editor aid: never break the server
                log.exception("the quick model check of %s failed", path)
                return []

        async def check_and_publish():
            diags = await asyncio.get_running_loop().run_in_executor(None, run)
            current = self.docs.get(uri)
            if current is None or current.version != version:
                return
            self.model_diags[uri] = (version, diags)
            if diags:
                self._publish_safely(uri)
        asyncio.ensure_future(check_and_publish())

    def send_json(self, body: str) -> None:
        """A message already serialised (ASCII: json.dumps escapes the rest)."""
        writer = self.protocol.writer
        if writer is None:
            return
        data = body.encode("utf-8")
        res = writer.write(b"Content-Length: %d\r\n\r\n" % len(data) + data)
        if asyncio.iscoroutine(res):
            asyncio.ensure_future(res)

    def send_raw(self, method: str, params: dict) -> None:
        """A notification whose params are JSON already."""
        self.protocol._send_data({"jsonrpc": "2.0", "method": method, "params": params})

    def _related(self, file: str):
        """(uri, index) of another file a diagnostic's note points into."""
        for d in self.docs.values():
            if d.path == file:
                return d.uri, d.inc.index(self.encoding)
        if not (self.in_workspace(file) or _inside(file, stdlib_dir())):
            return None
        try:
            with open(file, encoding="utf-8") as f:
                return from_fs_path(os.path.abspath(file)) or file, LineIndex(f.read(), self.encoding)
        except (OSError, UnicodeDecodeError):
            return None

    def schedule(self, uri: str) -> None:
        """Publish diagnostics once the document has been quiet for `debounce`."""
        handle = self.pending.pop(uri, None)
        if handle is not None:
            handle.cancel()
        if self.debounce <= 0:
            self._publish_safely(uri)
            return
        loop = asyncio.get_running_loop()
        self.pending[uri] = loop.call_later(self.debounce, self._publish_safely, uri)

    def _publish_safely(self, uri: str) -> None:
        try:
            self.publish(uri)
        except Exception:               # noqa: BLE001 - keep serving
            log.exception("publishing diagnostics for %s failed", uri)

    def dependents(self, uri: str) -> list[str]:
        """Open documents whose program includes the document `uri`."""
        doc = self.docs.get(uri)
        real = os.path.realpath(doc.path if doc else self.path_of(uri))
        out = []
        for other, d in self.docs.items():
            snap = d.inc.snapshot
            if other != uri and snap is not None and snap.checked is not None and any(
                    os.path.realpath(m.path) == real for m in snap.checked.modules[:-1]):
                out.append(other)
        return out

    def workspace_programs(self):
        open_paths = {os.path.realpath(d.path) for d in self.docs.values()}
        out, count = [], 0
        for root in self.roots()[:1]:
            if not os.path.isdir(root):
                continue
            for dirpath, dirnames, filenames in os.walk(root):
                dirnames[:] = [d for d in dirnames if not d.startswith(".") and d != "node_modules"]
                for name in filenames:
                    if not name.endswith(".rmr"):
                        continue
                    count += 1
                    if count > MAX_WORKSPACE_FILES:
                        return out
                    path = os.path.join(dirpath, name)
                    if os.path.realpath(path) in open_paths or not self.in_workspace(path):
                        continue
                    try:
                        mtime = os.path.getmtime(path)
                        cached = self.workspace_files.get(path)
                        if cached is None or cached[0] != mtime:
                            with open(path, "rb") as f:
                                text, _ = decode_source(f.read(MAX_FILE_BYTES + 1), path)
                            cached = (mtime, parse(text or "", path)[0])
                            self.workspace_files[path] = cached
                        out.append(cached[1])
                    except OSError:
                        continue
        return out

    # -- semantic tokens
    def tokens_result(self, doc: OpenDoc, data: list[int]) -> str:
        doc.next_result += 1
        rid = str(doc.next_result)
        doc.tokens = {rid: data}                 # only the latest is kept
        return rid


def _common_prefix(a: list[int], b: list[int]) -> int:
    """Length of the common prefix, comparing blocks at C speed first."""
    n = min(len(a), len(b))
    i, step = 0, 8192
    while step:
        while i + step <= n and a[i:i + step] == b[i:i + step]:
            i += step
        step //= 8
    while i < n and a[i] == b[i]:
        i += 1
    return i


def _diff(old: list[int], new: list[int]) -> list[T.SemanticTokensEdit]:
    """One edit turning `old` into `new` (common prefix and suffix kept)."""
    if old == new:
        return []
    i = _common_prefix(old, new)
    j = _common_prefix(old[:i - 1:-1] if i else old[::-1], new[:i - 1:-1] if i else new[::-1])
    j = min(j, len(old) - i, len(new) - i)
    return [T.SemanticTokensEdit(start=i, delete_count=len(old) - i - j, data=new[i:len(new) - j])]


def build_server(debounce: float = DEBOUNCE_SECONDS) -> RmrServer:
    server = RmrServer(debounce)

    def guarded(fn):
        """Run a feature; its FeatureError is a refusal with that reason."""
        def run(*args):
            try:
                return fn(*args)
            except F.FeatureError as e:
                raise Refused(f"rmr: {e}") from None
        return run

    def position_request(fn):
        def handler(ls: RmrServer, params):
            return guarded(fn)(ls.analysis(params.text_document.uri), params.position)
        return handler

    @server.feature(T.TEXT_DOCUMENT_DID_OPEN)
    def did_open(ls: RmrServer, params: T.DidOpenTextDocumentParams):
        ls.open_doc(params.text_document)
        ls.publish(params.text_document.uri)
        for other in ls.dependents(params.text_document.uri):
            ls.docs[other].inc.invalidate()
            ls.schedule(other)

    @server.feature(T.TEXT_DOCUMENT_DID_CHANGE)
    def did_change(ls: RmrServer, params: T.DidChangeTextDocumentParams):
        uri = params.text_document.uri
        if ls.change_doc(params) is None:
            return
        ls.schedule(uri)
        for other in ls.dependents(uri):
            ls.docs[other].inc.invalidate()       # its text is the same, its program is not
            ls.schedule(other)

    @server.feature(T.WORKSPACE_DID_CHANGE_WATCHED_FILES)
    def watched_files_changed(ls: RmrServer, params: T.DidChangeWatchedFilesParams):
        # An included file changed on disk: every open program may depend on it.
        ls.disk.clear()
        for uri, doc in ls.docs.items():
            doc.inc.invalidate()
            doc.view = None
            ls.schedule(uri)

    @server.feature(T.TEXT_DOCUMENT_DID_SAVE)
    def did_save(ls: RmrServer, params: T.DidSaveTextDocumentParams):
        uri = params.text_document.uri
        ls.publish(uri)
        ls.check_model(uri)

    @server.feature(T.TEXT_DOCUMENT_DID_CLOSE)
    def did_close(ls: RmrServer, params: T.DidCloseTextDocumentParams):
        uri = params.text_document.uri
        handle = ls.pending.pop(uri, None)
        if handle is not None:
            handle.cancel()
        ls.docs.pop(uri, None)
        ls.send_raw(T.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS, {"uri": uri, "diagnostics": []})

    server.feature(T.TEXT_DOCUMENT_HOVER)(position_request(F.hover))
    server.feature(T.TEXT_DOCUMENT_DEFINITION)(position_request(F.definition))
    server.feature(T.TEXT_DOCUMENT_DOCUMENT_HIGHLIGHT)(position_request(F.document_highlights))
    server.feature(T.TEXT_DOCUMENT_PREPARE_RENAME)(position_request(F.prepare_rename))

    @server.feature(T.TEXT_DOCUMENT_REFERENCES)
    def references(ls: RmrServer, params: T.ReferenceParams):
        return F.references(ls.analysis(params.text_document.uri), params.position,
                            params.context.include_declaration)

    @server.feature(T.TEXT_DOCUMENT_RENAME)
    def rename(ls: RmrServer, params: T.RenameParams):
        return guarded(F.rename)(ls.analysis(params.text_document.uri), params.position,
                                 params.new_name)

    @server.feature(T.TEXT_DOCUMENT_COMPLETION,
                    T.CompletionOptions(trigger_characters=["(", ",", "!", "?", " ", "|"]))
    def completion(ls: RmrServer, params: T.CompletionParams):
        return F.completion(ls.analysis(params.text_document.uri), params.position)

    @server.feature(T.TEXT_DOCUMENT_DOCUMENT_SYMBOL)
    def document_symbols(ls: RmrServer, params: T.DocumentSymbolParams):
        return F.document_symbols(ls.analysis(params.text_document.uri))

    @server.feature(T.WORKSPACE_SYMBOL)
    def workspace_symbols(ls: RmrServer, params: T.WorkspaceSymbolParams):
        analyses = [ls.analysis(u) for u in list(ls.docs)]
        return F.workspace_symbols(analyses, params.query, ls.workspace_programs())

    @server.feature(T.TEXT_DOCUMENT_SEMANTIC_TOKENS_FULL, F.LEGEND)
    def semantic_tokens(ls: RmrServer, params: T.SemanticTokensParams):
        doc = ls.document(params.text_document.uri)
        if isinstance(doc, Analysis):
            return F.semantic_tokens(doc)
        doc.inc.analyse(ls.check(doc.path))
        data = doc.inc.semantic_full(ls.encoding)
        return T.SemanticTokens(data=data, result_id=ls.tokens_result(doc, data))

    @server.feature(T.TEXT_DOCUMENT_SEMANTIC_TOKENS_FULL_DELTA, F.LEGEND)
    def semantic_tokens_delta(ls: RmrServer, params: T.SemanticTokensDeltaParams):
        doc = ls.document(params.text_document.uri)
        if isinstance(doc, Analysis):
            return F.semantic_tokens(doc)
        doc.inc.analyse(ls.check(doc.path))
        old = doc.tokens.get(params.previous_result_id)
        if old is None:
            data = doc.inc.semantic_full(ls.encoding)
            return T.SemanticTokens(data=data, result_id=ls.tokens_result(doc, data))
        # the server's last answer is the client's: one edit from the chunks that changed
        data, edit = doc.inc.semantic_delta(ls.encoding)
        rid = ls.tokens_result(doc, data)
        if edit is None:
            return T.SemanticTokensDelta(edits=_diff(old, data), result_id=rid)
        return T.SemanticTokensDelta(edits=[edit] if edit.delete_count or edit.data else [],
                                     result_id=rid)

    @server.feature(T.TEXT_DOCUMENT_SEMANTIC_TOKENS_RANGE, F.LEGEND)
    def semantic_tokens_range(ls: RmrServer, params: T.SemanticTokensRangeParams):
        doc = ls.document(params.text_document.uri)
        r = params.range
        if isinstance(doc, Analysis):
            return F.semantic_tokens(doc)
        doc.inc.analyse(ls.check(doc.path))
        return T.SemanticTokens(data=doc.inc.semantic_data(ls.encoding, (r.start.line, r.end.line + 1)))

    @server.feature(T.TEXT_DOCUMENT_FOLDING_RANGE)
    def folding(ls: RmrServer, params: T.FoldingRangeParams):
        return F.folding_ranges(ls.analysis(params.text_document.uri))

    @server.feature(T.TEXT_DOCUMENT_FORMATTING)
    def formatting(ls: RmrServer, params: T.DocumentFormattingParams):
        an = ls.analysis(params.text_document.uri)
        if not an.editable(an.path):
            raise Refused(f"rmr: {os.path.basename(an.path)} is part of the stdlib; "
                          "not formatting it")
        edits = F.formatting(an)
        if edits is None:
            ls.window_show_message(T.ShowMessageParams(
                T.MessageType.Warning, "rmr: not formatted: the file has syntax errors"))
            return []
        return edits

    @server.feature(T.TEXT_DOCUMENT_CODE_ACTION,
                    T.CodeActionOptions(code_action_kinds=[T.CodeActionKind.QuickFix]))
    def actions(ls: RmrServer, params: T.CodeActionParams):
        an = ls.analysis(params.text_document.uri)
        if not an.editable(an.path):
            return []
        return code_actions(an, params.range, list(params.context.diagnostics))

    return server


# ------------------------------------------------------------------ transports

_CONTENT_LENGTH = re.compile(rb"content-length:\s*(\d+)\s*$", re.IGNORECASE)
MAX_MESSAGE_BYTES = 64 * 1024 * 1024


async def serve(server: RmrServer, reader, stop: asyncio.Event | None = None) -> None:
    """Read LSP messages until the stream ends. Unreadable JSON is answered
    with -32700 (id null); a message too large for the limit ends the session."""
    protocol = server.protocol
    while stop is None or not stop.is_set():
        length = None
        while True:
            line = await reader.readline()
            if not line:
                return
            m = _CONTENT_LENGTH.match(line.strip())
            if m:
                length = int(m.group(1))
            elif not line.strip():
                if length is not None:
                    break
        if length > MAX_MESSAGE_BYTES:
            log.warning("a message of %d bytes is over the limit; closing", length)
            return
        try:
            body = await reader.readexactly(length)
        except asyncio.IncompleteReadError:
            return
        try:
            raw = json.loads(body.decode("utf-8"))
        except (UnicodeDecodeError, ValueError, RecursionError) as e:
            protocol._send_data({"jsonrpc": "2.0", "id": None,
                                 "error": {"code": -32700, "message": f"parse error: {e}"[:300]}})
            continue
        try:
            protocol.handle_message(raw)
        except Exception:               # noqa: BLE001 - keep serving
            log.exception("handling a message failed")
        if protocol.writer is None:      # closed (unauthorized)
            return
        await asyncio.sleep(0)


def start_io(server: RmrServer) -> None:
    from pygls.io_ import StdinAsyncReader, StdoutWriter
    from concurrent.futures import ThreadPoolExecutor

    async def main():
        try:                # a pipe (what editors give): read it on the event loop itself
            reader = asyncio.StreamReader(limit=MAX_MESSAGE_BYTES)
            await asyncio.get_running_loop().connect_read_pipe(
                lambda: asyncio.StreamReaderProtocol(reader), sys.stdin.buffer)
        except (ValueError, OSError):      # a file or a terminal: a reader thread
            reader = StdinAsyncReader(sys.stdin.buffer, ThreadPoolExecutor(max_workers=1))
        server.protocol.set_writer(StdoutWriter(sys.stdout.buffer))
        await serve(server, reader)
    try:
        asyncio.run(main())
    except KeyboardInterrupt:
        pass


def start_tcp(server: RmrServer, host: str, port: int, token: str) -> None:
    """Listen on host:port; each connection must give `token` in its
    `initialize` (initializationOptions.token) or it is closed."""
    busy = asyncio.Lock()

    async def connection(reader, writer):
        if busy.locked():
            writer.close()
            return
        async with busy:
            server.protocol.token = token
            server.protocol.authenticated = False
            server.protocol.set_writer(writer)
            try:
                await serve(server, reader)
            except (ConnectionError, asyncio.IncompleteReadError):
                pass
            finally:
                server.protocol.authenticated = False
                if server.protocol.writer is not None:
                    writer.close()

    async def main():
        srv = await asyncio.start_server(connection, host, port)
        log.info("listening on %s:%d", host, port)
        async with srv:
            await srv.serve_forever()
    try:
        asyncio.run(main())
    except KeyboardInterrupt:
        pass
