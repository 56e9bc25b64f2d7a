"""Character offsets (as spans count them) to and from protocol positions.

A :class:`~reactive_dsl.language.span.Span` counts code points and breaks lines only at
``\\n``; the protocol counts a line's characters in the negotiated encoding's code units
(UTF-16 unless the client offers UTF-8 or UTF-32).
"""

from __future__ import annotations

from lsprotocol import types as lsp

_UNIT_BYTES = {"utf-8": 1, "utf-16": 2, "utf-32": 4}


def _units(segment: str, encoding: str) -> int:
    if encoding == "utf-32":
        return len(segment)
    if encoding == "utf-8":
        return len(segment.encode("utf-8"))
    return len(segment.encode("utf-16-le")) // 2


def position(text: str, offset: int, encoding: str = "utf-16") -> lsp.Position:
    """The protocol position of a 0-based character offset into ``text``."""
    offset = max(0, min(offset, len(text)))
    line = text.count("\n", 0, offset)
    start = text.rfind("\n", 0, offset) + 1
    return lsp.Position(line=line, character=_units(text[start:offset], encoding))


def offset(text: str, pos: lsp.Position, encoding: str = "utf-16") -> int:
    """The 0-based character offset of a protocol position (clamped to its line)."""
    start = 0
    for _ in range(pos.line):
        nl = text.find("\n", start)
        if nl < 0:
            return len(text)
        start = nl + 1
    end = text.find("\n", start)
    end = len(text) if end < 0 else end
    units = 0
    for i in range(start, end):
        if units >= pos.character:
            return i
        units += _units(text[i], encoding)
    return end


def span_range(text: str, start: int, end: int, encoding: str = "utf-16") -> lsp.Range:
    """The protocol range of ``text[start:end]``."""
    return lsp.Range(start=position(text, start, encoding), end=position(text, end, encoding))


def encoding_name(kind: object) -> str:
    """``utf-8``/``utf-16``/``utf-32`` for a negotiated position encoding (UTF-16 if unknown)."""
    value = str(getattr(kind, "value", kind) or "utf-16").lower()
    return value if value in _UNIT_BYTES else "utf-16"
