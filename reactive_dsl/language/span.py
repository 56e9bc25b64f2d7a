"""Source spans: where in the program text a construct came from."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class Span(BaseModel):
    """A region of the program text.

    Lines and columns are 1-based and count characters (not bytes); ``end_column`` is the
    column just past the last character, so a one-character token at column 5 has
    ``column=5, end_column=6``. ``start``/``end`` are the same region as 0-based character
    offsets into the source (``source[start:end]`` is the spanned text).
    """

    model_config = ConfigDict(frozen=True)

    line: int = Field(ge=1)
    column: int = Field(ge=1)
    end_line: int = Field(ge=1)
    end_column: int = Field(ge=1)
    start: int = Field(ge=0)
    end: int = Field(ge=0)

    @classmethod
    def at_offset(cls, text: str, start: int, end: int | None = None) -> Span:
        """Span of ``text[start:end]`` (zero width when ``end`` is None), positions computed."""
        start = max(0, min(start, len(text)))
        end = start if end is None else max(start, min(end, len(text)))
        line, column = position(text, start)
        end_line, end_column = position(text, end)
        return cls(
            line=line,
            column=column,
            end_line=end_line,
            end_column=end_column,
            start=start,
            end=end,
        )

    @classmethod
    def cover(cls, first: Span, last: Span) -> Span:
        """The smallest span from the start of ``first`` to the end of ``last``."""
        return cls(
            line=first.line,
            column=first.column,
            end_line=last.end_line,
            end_column=last.end_column,
            start=first.start,
            end=last.end,
        )


def position(text: str, offset: int) -> tuple[int, int]:
    """1-based ``(line, column)`` of a 0-based character offset into ``text``."""
    line = text.count("\n", 0, offset) + 1
    line_start = text.rfind("\n", 0, offset) + 1
    return line, offset - line_start + 1


#: The span of constructs built in code rather than parsed from text.
NO_SPAN = Span(line=1, column=1, end_line=1, end_column=1, start=0, end=0)
