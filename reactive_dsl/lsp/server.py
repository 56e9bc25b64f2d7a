"""The language server (``rtask lsp``): the protocol side of :mod:`reactive_dsl.lsp.analysis`.

Built on pygls 3 (``pygls.lsp.server.LanguageServer``; handlers take the protocol's params
from ``lsprotocol.types``). Features: diagnostics on open/change/save (``check`` + ``lint``),
completion, hover, quick fixes from "did you mean" hints, and whole-document formatting.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any
from urllib.parse import unquote, urlparse

from lsprotocol import types as lsp
from pygls.lsp.server import LanguageServer

from reactive_dsl import __version__
from reactive_dsl.errors import ReactiveDSLError
from reactive_dsl.language import Diagnostic
from reactive_dsl.lsp import analysis
from reactive_dsl.lsp.positions import encoding_name, offset, span_range
from reactive_dsl.lsp.robot import RobotConfig, configure, load_facts

#: The ``source`` of every diagnostic, as editors show it next to the code.
SOURCE = "rtask"

_KINDS = {
    "action": lsp.CompletionItemKind.Keyword,
    "modifier": lsp.CompletionItemKind.Keyword,
    "keyword": lsp.CompletionItemKind.Keyword,
    "unit": lsp.CompletionItemKind.Unit,
    "object": lsp.CompletionItemKind.Value,
    "frame": lsp.CompletionItemKind.Reference,
    "axis": lsp.CompletionItemKind.EnumMember,
    "operator": lsp.CompletionItemKind.Operator,
    "punctuation": lsp.CompletionItemKind.Text,
}


class TaskLanguageServer(LanguageServer):
    """A pygls server holding the robot the documents are linted against (loaded lazily)."""

    def __init__(self) -> None:
        super().__init__("rtask", __version__)
        self.robot = RobotConfig()
        self._facts: Any = None
        self._facts_error: str | None = None
        self._loaded = False

    def facts(self) -> Any:
        """Lint facts of the configured robot (None if it cannot be loaded; said once)."""
        if not self._loaded:
            self._loaded = True
            try:
                self._facts = load_facts(self.robot)
            except (ReactiveDSLError, OSError, ValueError) as e:
                self._facts_error = f"rtask: cannot load {self.robot.describe()}: {e}"
                self.window_show_message(
                    lsp.ShowMessageParams(type=lsp.MessageType.Error, message=self._facts_error)
                )
        return self._facts

    @property
    def encoding(self) -> str:
        return encoding_name(self.workspace.position_encoding)


server = TaskLanguageServer()


def _path_of(uri: str | None) -> Path | None:
    if not uri:
        return None
    parsed = urlparse(uri)
    return Path(unquote(parsed.path)) if parsed.scheme == "file" else None


def to_lsp(text: str, d: Diagnostic, encoding: str) -> lsp.Diagnostic:
    """A protocol diagnostic with the code, span and hint of ``d`` (hint on its own line)."""
    message = d.message if not d.hint else f"{d.message}\nhint: {d.hint}"
    return lsp.Diagnostic(
        range=span_range(text, d.span.start, d.span.end, encoding),
        severity=lsp.DiagnosticSeverity.Error if d.is_error else lsp.DiagnosticSeverity.Warning,
        code=d.code,
        source=SOURCE,
        message=message,
        data={"hint": d.hint},
    )


def _publish(ls: TaskLanguageServer, uri: str) -> None:
    doc = ls.workspace.get_text_document(uri)
    text = doc.source
    found = analysis.diagnose(text, doc.path or uri, ls.facts())
    ls.text_document_publish_diagnostics(
        lsp.PublishDiagnosticsParams(
            uri=uri, version=doc.version, diagnostics=[to_lsp(text, d, ls.encoding) for d in found]
        )
    )


@server.feature(lsp.INITIALIZE)
def _initialize(ls: TaskLanguageServer, params: lsp.InitializeParams) -> None:
    root = _path_of(params.root_uri)
    if root is None and params.workspace_folders:
        root = _path_of(params.workspace_folders[0].uri)
    ls.robot = configure(params.initialization_options, root)


@server.feature(lsp.TEXT_DOCUMENT_DID_OPEN)
def _did_open(ls: TaskLanguageServer, params: lsp.DidOpenTextDocumentParams) -> None:
    _publish(ls, params.text_document.uri)


@server.feature(lsp.TEXT_DOCUMENT_DID_CHANGE)
def _did_change(ls: TaskLanguageServer, params: lsp.DidChangeTextDocumentParams) -> None:
    _publish(ls, params.text_document.uri)


@server.feature(lsp.TEXT_DOCUMENT_DID_SAVE)
def _did_save(ls: TaskLanguageServer, params: lsp.DidSaveTextDocumentParams) -> None:
    _publish(ls, params.text_document.uri)


@server.feature(lsp.TEXT_DOCUMENT_DID_CLOSE)
def _did_close(ls: TaskLanguageServer, params: lsp.DidCloseTextDocumentParams) -> None:
    ls.text_document_publish_diagnostics(
        lsp.PublishDiagnosticsParams(uri=params.text_document.uri, diagnostics=[])
    )


@server.feature(
    lsp.TEXT_DOCUMENT_COMPLETION,
    lsp.CompletionOptions(trigger_characters=[" ", ",", "/", "["]),
)
def _completion(ls: TaskLanguageServer, params: lsp.CompletionParams) -> lsp.CompletionList:
    doc = ls.workspace.get_text_document(params.text_document.uri)
    text, enc = doc.source, ls.encoding
    at = offset(text, params.position, enc)
    items = []
    for i, c in enumerate(analysis.complete(text, at, ls.facts())):
        doc_md = lsp.MarkupContent(kind=lsp.MarkupKind.Markdown, value=c.documentation)
        items.append(
            lsp.CompletionItem(
                label=c.label,
                kind=_KINDS[c.kind],
                detail=c.detail or None,
                documentation=doc_md if c.documentation else None,
                sort_text=f"{i:03d}",
                text_edit=lsp.TextEdit(
                    range=span_range(text, c.start, c.end, enc), new_text=c.label
                ),
            )
        )
    return lsp.CompletionList(is_incomplete=False, items=items)


@server.feature(lsp.TEXT_DOCUMENT_HOVER)
def _hover(ls: TaskLanguageServer, params: lsp.HoverParams) -> lsp.Hover | None:
    doc = ls.workspace.get_text_document(params.text_document.uri)
    text, enc = doc.source, ls.encoding
    found = analysis.hover(text, offset(text, params.position, enc), ls.facts())
    if found is None:
        return None
    return lsp.Hover(
        contents=lsp.MarkupContent(kind=lsp.MarkupKind.Markdown, value=found.markdown),
        range=span_range(text, found.start, found.end, enc),
    )


@server.feature(
    lsp.TEXT_DOCUMENT_CODE_ACTION,
    lsp.CodeActionOptions(code_action_kinds=[lsp.CodeActionKind.QuickFix]),
)
def _code_action(ls: TaskLanguageServer, params: lsp.CodeActionParams) -> list[lsp.CodeAction]:
    uri = params.text_document.uri
    doc = ls.workspace.get_text_document(uri)
    text, enc = doc.source, ls.encoding
    lo, hi = offset(text, params.range.start, enc), offset(text, params.range.end, enc)
    actions = []
    # Recomputed from the text the server holds, so a fix never applies to a stale span.
    for d in analysis.diagnose(text, doc.path or uri, ls.facts()):
        if d.span.end < lo or d.span.start > hi:
            continue
        fix = analysis.quick_fix(text, d)
        if fix is None:
            continue
        edit = lsp.TextEdit(range=span_range(text, fix.start, fix.end, enc), new_text=fix.new_text)
        actions.append(
            lsp.CodeAction(
                title=fix.title,
                kind=lsp.CodeActionKind.QuickFix,
                diagnostics=[to_lsp(text, d, enc)],
                is_preferred=True,
                edit=lsp.WorkspaceEdit(changes={uri: [edit]}),
            )
        )
    return actions


@server.feature(lsp.TEXT_DOCUMENT_FORMATTING)
def _formatting(
    ls: TaskLanguageServer, params: lsp.DocumentFormattingParams
) -> list[lsp.TextEdit] | None:
    doc = ls.workspace.get_text_document(params.text_document.uri)
    text = doc.source
    new = analysis.formatted(text)
    if new is None:
        return None  # a program that does not check is left as written (as `rtask fmt` does)
    if new == text:
        return []
    return [lsp.TextEdit(range=span_range(text, 0, len(text), ls.encoding), new_text=new)]


def serve() -> None:
    """Serve the protocol on standard input and output until the client says exit.

    The protocol gets its own copy of the output descriptor and descriptor 1 then points at
    standard error, so a stray print (ours or a native library's) cannot corrupt a message.
    """
    out = os.fdopen(os.dup(sys.stdout.fileno()), "wb", buffering=0)
    sys.stdout.flush()
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    sys.stdout = sys.stderr
    server.start_io(sys.stdin.buffer, out)
