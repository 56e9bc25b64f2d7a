"""Loading the grammar (``grammar/task.lark``, shipped in the wheel) once per process."""

from __future__ import annotations

from functools import lru_cache

from lark import Lark

from reactive_dsl.resources import grammar_path

#: Action keywords, in the order the docs list them.
ACTIONS = ("reach", "grasp", "track")
#: Modifier keywords, in the order the docs list them.
MODIFIERS = (
    "keep_visible",
    "wall",
    "compliant",
    "robust",
    "speed",
    "accel",
    "timeout",
    "tolerance",
)
#: Every reserved word of the language.
KEYWORDS = (*ACTIONS, "object", *MODIFIERS, "for")


@lru_cache(maxsize=1)
def parser() -> Lark:
    """The LALR parser with the basic lexer (keywords are always reserved), built once."""
    return Lark(
        grammar_path().read_text(encoding="utf-8"),
        parser="lalr",
        lexer="basic",
        propagate_positions=True,
        maybe_placeholders=False,
    )
