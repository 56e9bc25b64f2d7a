"""One diagnostic type for every stage, and its text rendering.

Text and JSON output come from the same :class:`Diagnostic` object (STYLE: sqlfluff habits).
"""

from __future__ import annotations

import re
from typing import Any

from pydantic import BaseModel, ConfigDict

from reactive_dsl.language.codes import Severity, lookup
from reactive_dsl.language.span import Span, position

#: Longest source excerpt shown under a diagnostic, in characters.
_EXCERPT = 100
#: A hint that names the replacement of the diagnostic's span (``rtask check --fix``).
_DID_YOU_MEAN = re.compile(r"did you mean `([^`]+)`\?")


class Diagnostic(BaseModel):
    """A finding about a program: a stable code, a severity, a message, where, and a hint.

    Attributes:
        code: Registry code (``reactive_dsl.language.codes``), e.g. ``"E104"``.
        severity: ``"error"`` or ``"warning"``.
        message: What is wrong, in one sentence, naming the offending text.
        span: Where in the source (1-based lines and columns).
        hint: How to fix it, or ``None``.
    """

    model_config = ConfigDict(frozen=True)

    code: str
    severity: Severity
    message: str
    span: Span
    hint: str | None = None

    @classmethod
    def make(cls, code: str, message: str, span: Span, hint: str | None = None) -> Diagnostic:
        """A diagnostic with the registry's default severity for ``code``."""
        return cls(code=code, severity=lookup(code).severity, message=message, span=span, hint=hint)

    @property
    def is_error(self) -> bool:
        """True for ``severity == "error"``."""
        return self.severity == "error"

    @property
    def suggestion(self) -> str | None:
        """The text that replaces the span when the hint is a did-you-mean, else None."""
        m = _DID_YOU_MEAN.match(self.hint or "")
        return m.group(1) if m else None

    def to_dict(self) -> dict[str, Any]:
        """The JSON form fixed by DESIGN.md (1-based ``line``/``column``)."""
        return {
            "severity": self.severity,
            "code": self.code,
            "message": self.message,
            "line": self.span.line,
            "column": self.span.column,
            "end_line": self.span.end_line,
            "end_column": self.span.end_column,
            "hint": self.hint,
        }

    def render(self, source: str, path: str | None = None) -> str:
        """Render as ``file:line:col: severity[CODE]: message``, source line, carets, hint.

        Args:
            source: The program text the span refers to.
            path: Name shown before the position; ``<input>`` when None.

        Returns:
            The multi-line text, without a trailing newline.
        """
        name = path if path is not None else "<input>"
        line, col = self.span.line, self.span.column
        out = [f"{name}:{line}:{col}: {self.severity}[{self.code}]: {self.message}"]
        text = _source_line(source, self.span)
        if text is not None:
            text = text.rstrip("\r").expandtabs(1)
            gutter = f"{line:>4} | "
            if self.span.end_line == line:
                width = max(1, self.span.end_column - col)
            else:
                width = max(1, len(text) - col + 1)
            offset = col - 1
            if len(text) > _EXCERPT:
                # Show a window around the span so a huge line stays readable.
                first = max(0, offset - _EXCERPT // 2)
                text = ("…" if first else "") + text[first : first + _EXCERPT]
                offset = offset - first + (1 if first else 0)
                width = min(width, _EXCERPT)
            out.append(gutter + text)
            out.append(" " * (len(gutter) - 2) + "| " + " " * offset + "^" * width)
        if self.hint:
            out.append(f"     = hint: {self.hint}")
        return "\n".join(out)


def _source_line(source: str, span: Span) -> str | None:
    """The text of the span's first line, found without splitting a possibly huge source."""
    if not source:
        return None
    if span.start <= len(source) and position(source, span.start) == (span.line, span.column):
        first = source.rfind("\n", 0, span.start) + 1
    else:  # a span built by hand: trust its line number
        lines = source.split("\n")
        return lines[span.line - 1] if 1 <= span.line <= len(lines) else None
    last = source.find("\n", first)
    return source[first : last if last >= 0 else len(source)]


def has_errors(diagnostics: list[Diagnostic]) -> bool:
    """True when any diagnostic has severity ``error``."""
    return any(d.is_error for d in diagnostics)
