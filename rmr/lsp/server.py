"""The pygls server: documents in, features out. A thin layer: each handler
finds the document's analysis and calls the matching function of
`features` or `fixes`; nothing here knows RMR."""

from __future__ import annotations

import asyncio
import logging
import os
import time

from lsprotocol import types as T
from pygls.exceptions import JsonRpcInvalidParams
from pygls.lsp.server import LanguageServer
from pygls.uris import to_fs_path

from rmr import __version__
from rmr.lsp import features as F
from rmr.lsp.analysis import Analysis, analyze
from rmr.lsp.fixes import code_actions
from rmr.parser.parse import parse

log = logging.getLogger(__name__)
DEBOUNCE_SECONDS = 0.15
MAX_WORKSPACE_FILES = 500


class RmrServer(LanguageServer):
    def __init__(self, debounce: float = DEBOUNCE_SECONDS):
        super().__init__("rmr-lsp", __version__,
                         text_document_sync_kind=T.TextDocumentSyncKind.Incremental)
        self.debounce = debounce
        self.analyses: dict[str, tuple[int | None, str, Analysis]] = {}
        self.pending: dict[str, asyncio.TimerHandle] = {}
        self.workspace_files: dict[str, tuple[float, object]] = {}

    # -- documents
    def path_of(self, uri: str) -> str:
        return to_fs_path(uri) or uri if uri.startswith("file:") else uri

    def open_texts(self) -> dict[str, str]:
        out = {}
        for uri, doc in self.workspace.text_documents.items():
            out[os.path.realpath(self.path_of(uri))] = doc.source
        return out

    def analysis(self, uri: str) -> Analysis:
        doc = self.workspace.get_text_document(uri)
        text = doc.source
        cached = self.analyses.get(uri)
        if cached is not None and cached[0] == doc.version and cached[1] == text:
            return cached[2]
        texts = self.open_texts()
        path = self.path_of(uri)

        def read_file(p: str) -> str | None:
            return texts.get(os.path.realpath(p))

        an = analyze(text, path, uri, read_file=read_file)
        self.analyses[uri] = (doc.version, text, an)
        return an

    def publish(self, uri: str) -> None:
        self.pending.pop(uri, None)
        if uri not in self.workspace.text_documents:
            return
        started = time.perf_counter()
        an = self.analysis(uri)
        self.text_document_publish_diagnostics(T.PublishDiagnosticsParams(
            uri=uri, version=self.workspace.get_text_document(uri).version,
            diagnostics=F.diagnostics(an)))
        log.debug("diagnostics for %s in %.1f ms", uri, (time.perf_counter() - started) * 1e3)

    def schedule(self, uri: str) -> None:
        """Publish diagnostics once the document has been quiet for `debounce`."""
        handle = self.pending.pop(uri, None)
        if handle is not None:
            handle.cancel()
        loop = asyncio.get_running_loop()
        self.pending[uri] = loop.call_later(self.debounce, self._publish_safely, uri)

    def _publish_safely(self, uri: str) -> None:
        try:
            self.publish(uri)
        except Exception:               # noqa: BLE001 - keep serving
            log.exception("publishing diagnostics for %s failed", uri)

    def dependents(self, uri: str) -> list[str]:
        """Open documents whose program includes the document `uri`."""
        real = os.path.realpath(self.path_of(uri))
        out = []
        for other, (_, _, an) in self.analyses.items():
            if other != uri and other in self.workspace.text_documents and any(
                    os.path.realpath(m.path) == real for m in an.modules()):
                out.append(other)
        return out

    def workspace_programs(self):
        root = self.workspace.root_path
        if not root or not os.path.isdir(root):
            return []
        open_paths = {os.path.realpath(self.path_of(u)) for u in self.workspace.text_documents}
        out, count = [], 0
        for dirpath, dirnames, filenames in os.walk(root):
            dirnames[:] = [d for d in dirnames if not d.startswith(".") and d != "node_modules"]
            for name in filenames:
                if not name.endswith(".rmr"):
                    continue
                count += 1
                if count > MAX_WORKSPACE_FILES:
                    return out
                path = os.path.join(dirpath, name)
                if os.path.realpath(path) in open_paths:
                    continue
                try:
                    mtime = os.path.getmtime(path)
                    cached = self.workspace_files.get(path)
                    if cached is None or cached[0] != mtime:
                        with open(path, encoding="utf-8") as f:
                            cached = (mtime, parse(f.read(), path)[0])
                        self.workspace_files[path] = cached
                    out.append(cached[1])
                except (OSError, UnicodeDecodeError):
                    continue
        return out


def build_server(debounce: float = DEBOUNCE_SECONDS) -> RmrServer:
    server = RmrServer(debounce)

    def position_request(fn):
        def handler(ls: RmrServer, params):
            return fn(ls.analysis(params.text_document.uri), params.position)
        return handler

    @server.feature(T.TEXT_DOCUMENT_DID_OPEN)
    def did_open(ls: RmrServer, params: T.DidOpenTextDocumentParams):
        ls.publish(params.text_document.uri)
        for other in ls.dependents(params.text_document.uri):
            ls.schedule(other)

    @server.feature(T.TEXT_DOCUMENT_DID_CHANGE)
    async def did_change(ls: RmrServer, params: T.DidChangeTextDocumentParams):
        uri = params.text_document.uri
        ls.schedule(uri)
        for other in ls.dependents(uri):
            ls.analyses.pop(other, None)        # its text is the same, its program is not
            ls.schedule(other)

    @server.feature(T.WORKSPACE_DID_CHANGE_WATCHED_FILES)
    def watched_files_changed(ls: RmrServer, params: T.DidChangeWatchedFilesParams):
        # An included file changed on disk: every open program may depend on it.
        ls.analyses.clear()
        for uri in list(ls.workspace.text_documents):
            ls.schedule(uri)

    @server.feature(T.TEXT_DOCUMENT_DID_SAVE)
    def did_save(ls: RmrServer, params: T.DidSaveTextDocumentParams):
        ls.publish(params.text_document.uri)

    @server.feature(T.TEXT_DOCUMENT_DID_CLOSE)
    def did_close(ls: RmrServer, params: T.DidCloseTextDocumentParams):
        uri = params.text_document.uri
        handle = ls.pending.pop(uri, None)
        if handle is not None:
            handle.cancel()
        ls.analyses.pop(uri, None)
        ls.text_document_publish_diagnostics(T.PublishDiagnosticsParams(uri=uri, diagnostics=[]))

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
        try:
            return F.rename(ls.analysis(params.text_document.uri), params.position, params.new_name)
        except F.FeatureError as e:
            raise JsonRpcInvalidParams(str(e)) from None

    @server.feature(T.TEXT_DOCUMENT_COMPLETION,
                    T.CompletionOptions(trigger_characters=["(", ",", "!", "?", " ", "|"]))
    def completion(ls: RmrServer, params: T.CompletionParams):
        return F.completion(ls.analysis(params.text_document.uri), params.position)

    @server.feature(T.TEXT_DOCUMENT_DOCUMENT_SYMBOL)
    def document_symbols(ls: RmrServer, params: T.DocumentSymbolParams):
        return F.document_symbols(ls.analysis(params.text_document.uri))

    @server.feature(T.WORKSPACE_SYMBOL)
    def workspace_symbols(ls: RmrServer, params: T.WorkspaceSymbolParams):
        analyses = [ls.analysis(u) for u in list(ls.workspace.text_documents)]
        return F.workspace_symbols(analyses, params.query, ls.workspace_programs())

    @server.feature(T.TEXT_DOCUMENT_SEMANTIC_TOKENS_FULL, F.LEGEND)
    def semantic_tokens(ls: RmrServer, params: T.SemanticTokensParams):
        return F.semantic_tokens(ls.analysis(params.text_document.uri))

    @server.feature(T.TEXT_DOCUMENT_FOLDING_RANGE)
    def folding(ls: RmrServer, params: T.FoldingRangeParams):
        return F.folding_ranges(ls.analysis(params.text_document.uri))

    @server.feature(T.TEXT_DOCUMENT_FORMATTING)
    def formatting(ls: RmrServer, params: T.DocumentFormattingParams):
        edits = F.formatting(ls.analysis(params.text_document.uri))
        if edits is None:
            ls.window_show_message(T.ShowMessageParams(
                T.MessageType.Warning, "rmr: not formatted: the file has syntax errors"))
            return []
        return edits

    @server.feature(T.TEXT_DOCUMENT_CODE_ACTION,
                    T.CodeActionOptions(code_action_kinds=[T.CodeActionKind.QuickFix]))
    def actions(ls: RmrServer, params: T.CodeActionParams):
        return code_actions(ls.analysis(params.text_document.uri), params.range,
                            list(params.context.diagnostics))

    return server
