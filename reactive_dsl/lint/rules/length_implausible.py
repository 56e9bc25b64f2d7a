"""L318: a bare number where a length is expected, too large to mean metres (a unit slip?).

A bare number in a wall or a point is metres (docs/language.md): ``wall y >= 20`` is a wall
20 m away, which silently leaves the arm on the wrong side of it or nowhere near its goal.
The finding names the literal and suggests the unit that puts it inside an arm's workspace
(``20 cm?``), as a did-you-mean that ``rtask check --fix``-style tools can apply.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from typing import Any

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import Program
from reactive_dsl.language.span import Span
from reactive_dsl.lint.rule import Rule

#: Largest bare length (m) taken at its word: no arm the language targets reaches 3 m from
#: its base (the bundled arm: under 1 m; large industrial arms: about 3 m).
MAX_PLAUSIBLE_M = 3.0
#: Where a suggested unit must put the value, m: a plausible wall or point of an arm.
WORKSPACE_M = (0.01, 1.5)
#: Units tried for the suggestion, in order, and their size in metres.
UNITS = (("cm", 0.01), ("mm", 0.001))

_NUMBER = r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
#: A number with no unit after it (a unit is a name, possibly after spaces).
_BARE = re.compile(rf"({_NUMBER})(?!\s*[A-Za-z_0-9.])")
_WALL_VALUE = re.compile(rf"(?:>=|<=)\s*({_NUMBER})(?!\s*[A-Za-z_0-9.])")


def _suggest(value: float) -> str | None:
    for unit, size in UNITS:
        if WORKSPACE_M[0] <= abs(value) * size <= WORKSPACE_M[1]:
            return unit
    return None


def _finding(source: str, start: int, end: int, what: str) -> Diagnostic | None:
    text = source[start:end]
    value = float(text)
    if abs(value) <= MAX_PLAUSIBLE_M:
        return None
    unit = _suggest(value)
    span = Span.at_offset(source, start, end)
    message = f"{what} `{text}` is {value:g} m (a bare length is in metres): beyond any arm"
    if unit is None:
        return RULE.finding(message, span, "write the unit, e.g. `0.2 m` or `20 cm`")
    return RULE.finding(message, span, f"did you mean `{text} {unit}`?")


def _bare_lengths(program: Program) -> Iterator[tuple[int, int, str]]:
    """``(start, end, what)`` of every bare number in a wall's value or a point target."""
    src = program.source
    ins = program.instruction
    target = ins.target
    if getattr(target, "xyz", None) is not None and target.span.end > target.span.start:
        s = target.span
        for i, m in enumerate(_BARE.finditer(src, s.start, s.end)):
            yield m.start(1), m.end(1), f"coordinate {'xyz'[min(i, 2)]}"
    for wall in ins.walls:
        s = wall.span
        m = _WALL_VALUE.search(src, s.start, s.end)
        if m is not None:
            yield m.start(1), m.end(1), f"wall {wall.axis} value"


def _check(program: Program, facts: Any) -> Iterator[Diagnostic]:
    if not program.source:
        return
    for start, end, what in _bare_lengths(program):
        found = _finding(program.source, start, end, what)
        if found is not None:
            yield found


RULE = Rule(
    code="L318",
    needs_robot=False,
    check=_check,
    bad_examples=(
        "reach orange wall y >= 20",
        "reach [50, 0.3, 0.45]",
        "reach orange wall z <= 80",
    ),
    good_examples=(
        "reach orange wall y >= 20 cm",
        "reach orange wall y >= 0.2",
        "reach [50 cm, 300 mm, 0.45]",
        "reach [0.5, -0.1, 0.4] wall x <= 2.5",
    ),
)
