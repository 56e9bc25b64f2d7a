"""The task language: grammar, typed programs, diagnostics, canonical formatting.

    >>> from reactive_dsl.language import parse
    >>> parse("grasp orange keep_visible wall y>=0.2 compliant").instruction.walls[0].value_m
    0.2

This layer imports nothing above ``errors``/``resources`` and never evaluates program text.
"""

from reactive_dsl.language import defaults
from reactive_dsl.language.codes import CODES, Code
from reactive_dsl.language.diagnostics import Diagnostic, has_errors
from reactive_dsl.language.formatter import format_program
from reactive_dsl.language.model import (
    Accel,
    Compliant,
    Instruction,
    KeepVisible,
    Modifier,
    ObjectTarget,
    PointTarget,
    Program,
    Robust,
    Speed,
    Target,
    Timeout,
    Tolerance,
    Wall,
)
from reactive_dsl.language.parser import MAX_SOURCE_CHARS, MAX_TOKENS, check, parse
from reactive_dsl.language.span import NO_SPAN, Span

__all__ = [
    "CODES",
    "MAX_SOURCE_CHARS",
    "MAX_TOKENS",
    "NO_SPAN",
    "Accel",
    "Code",
    "Compliant",
    "Diagnostic",
    "Instruction",
    "KeepVisible",
    "Modifier",
    "ObjectTarget",
    "PointTarget",
    "Program",
    "Robust",
    "Span",
    "Speed",
    "Target",
    "Timeout",
    "Tolerance",
    "Wall",
    "check",
    "defaults",
    "format_program",
    "has_errors",
    "parse",
]
