"""Round trip: formatting never changes what a program means, keeps its comments, and is stable.

Programs are generated from the language's own vocabulary (actions, targets, every modifier
with any valid combination of parameters, every unit spelling, many number spellings) and laid
out with random whitespace, line breaks and comments between any two tokens.
"""

from __future__ import annotations

import re

from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from reactive_dsl.language import check, format_program, parse
from reactive_dsl.language.grammar import KEYWORDS
from reactive_dsl.language.units import Dimension, resolve

D = Dimension

#: Every spelling of every unit, by dimension (canonical and accepted aliases).
SPELLINGS: dict[Dimension, tuple[str, ...]] = {
    D.LENGTH: ("m", "cm", "mm"),
    D.TIME: ("s", "ms", "min", "sec"),
    D.PIXEL: ("px",),
    D.PIXEL_RATE: ("px/s", "px / s"),
    D.SPEED: ("m/s", "cm/s", "mm/s", "m / s"),
    D.ACCEL: ("m/s^2", "cm/s^2", "mm/s^2", "m/s2", "cm/s2", "mm/s2", "m / s ^2"),
    D.MASS: ("kg", "g"),
    D.DAMPING: ("N*s/m", "Ns/m", "kg/s", "N * s / m"),
}

#: Parameters of each modifier in the order bare numbers fill them: (dimension, allows zero).
PARAMS: dict[str, tuple[tuple[Dimension, bool], ...]] = {
    "keep_visible": ((D.PIXEL, True),),
    "compliant": ((D.MASS, False), (D.DAMPING, False)),
    "robust": ((D.PIXEL, True), (D.PIXEL_RATE, True), (D.LENGTH, True), (D.SPEED, True)),
    "speed": ((D.SPEED, False),),
    "accel": ((D.ACCEL, False),),
    "timeout": ((D.TIME, False),),
    "tolerance": ((D.LENGTH, False),),
}
REQUIRED = {"speed", "accel", "timeout", "tolerance"}

#: A token and whether the separator before it may be empty (`5mm`, `y>=0.2`, `[1,2,3]`).
Token = tuple[str, bool]

_PUNCT = {"[", "]", ",", ">=", "<="}


def test_unit_table_matches_the_language() -> None:
    for dim, spellings in SPELLINGS.items():
        for spelling in spellings:
            unit = resolve(spelling.replace(" ", ""))
            assert unit is not None and unit.dimension is dim, spelling


# numbers -------------------------------------------------------------------------------------

#: Mostly sizes a program means (E203 refuses, e.g., a 1e-320 kg mass), now and then any.
magnitudes = st.one_of(
    st.floats(min_value=0.05, max_value=20.0),
    st.floats(min_value=0.05, max_value=20.0),
    st.floats(min_value=1e-200, max_value=1e200, allow_nan=False, allow_infinity=False),
)


@st.composite
def positive_number(draw: st.DrawFn) -> str:
    """A number > 0 in one of the spellings the grammar accepts."""
    form = draw(st.sampled_from(["int", "repr", "exp", "EXP", "g", "dot", "trail", "plus"]))
    if form == "int":
        return str(draw(st.one_of(st.integers(1, 20), st.integers(1, 10**9))))
    if form == "dot":
        return "." + draw(st.from_regex(r"[0-9]{0,4}[1-9]", fullmatch=True))
    if form == "trail":
        return f"{draw(st.one_of(st.integers(1, 20), st.integers(1, 10**6)))}."
    value = draw(magnitudes)
    text = {
        "repr": repr(value),
        "exp": f"{value:e}",
        "EXP": f"{value:.3E}",
        "g": f"{value:g}",
        "plus": "+" + repr(value),
    }[form]
    return text


@st.composite
def number(draw: st.DrawFn, zero: bool = False, negative: bool = False) -> str:
    """A positive number, or (when allowed) zero or a negative one."""
    choices = ["positive"] + (["zero"] if zero else []) + (["negative"] if negative else [])
    kind = draw(st.sampled_from(choices))
    if kind == "zero":
        return draw(st.sampled_from(["0", "0.0", "0e0", ".0", "+0", "-0"]))
    text = draw(positive_number())
    return "-" + text.lstrip("+") if kind == "negative" else text


def quantity(dim: Dimension, zero: bool, negative: bool = False) -> st.SearchStrategy:
    """``[number, unit?]`` tokens: bare, or with any spelling of a unit of ``dim``."""

    @st.composite
    def build(draw: st.DrawFn) -> list[Token]:
        toks: list[Token] = [(draw(number(zero=zero, negative=negative)), False)]
        if draw(st.booleans()):
            toks.append((draw(st.sampled_from(SPELLINGS[dim])), True))
        return toks

    return build()


# names, targets, modifiers -----------------------------------------------------------------

names = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,11}", fullmatch=True).filter(
    lambda n: n not in KEYWORDS
)


@st.composite
def target(draw: st.DrawFn, allow_point: bool) -> list[Token]:
    kind = draw(st.sampled_from(["name", "object", "point"] if allow_point else ["name", "object"]))
    if kind == "name":
        return [(draw(names), False)]
    if kind == "object":
        return [("object", False)]
    toks: list[Token] = [("[", True)]
    for i in range(3):
        if i:
            toks.append((",", True))
        toks += draw(quantity(D.LENGTH, zero=True, negative=True))
    if draw(st.booleans()):
        toks.append((",", True))
    return [*toks, ("]", True)]


@st.composite
def parameters(draw: st.DrawFn, keyword: str) -> list[Token]:
    """A valid parameter list: simulates the by-unit-else-in-order rule to avoid E211."""
    spec = PARAMS[keyword]
    filled: set[int] = set()
    toks: list[Token] = []
    for _ in range(draw(st.integers(1 if keyword in REQUIRED else 0, len(spec) + 1))):
        bare = draw(st.booleans())
        if bare:
            slot = next((i for i in range(len(spec)) if i not in filled), None)
        else:
            slot = draw(st.integers(0, len(spec) - 1))
            slot = None if slot in filled else slot
        if slot is None:
            continue
        filled.add(slot)
        dim, zero = spec[slot]
        toks.append((draw(number(zero=zero)), False))
        if not bare:
            toks.append((draw(st.sampled_from(SPELLINGS[dim])), True))
    if keyword in REQUIRED and not toks:
        toks = [(draw(positive_number()), False)]
    return toks


@st.composite
def wall(draw: st.DrawFn) -> list[Token]:
    toks: list[Token] = [("wall", False), (draw(st.sampled_from("xyz")), False)]
    toks.append((draw(st.sampled_from([">=", "<="])), True))
    toks += draw(quantity(D.LENGTH, zero=True, negative=True))
    if draw(st.booleans()):
        frames = draw(st.lists(names, min_size=1, max_size=4, unique=True))
        toks.append(("for", False))
        for i, frame in enumerate(frames):
            if i:
                toks.append((",", True))
            toks.append((frame, False))
    return toks


@st.composite
def modifier(draw: st.DrawFn, keyword: str) -> list[Token]:
    if keyword == "wall":
        return draw(wall())
    toks: list[Token] = [(keyword, False)]
    if keyword in ("speed", "accel") and draw(st.booleans()):
        toks.append(("<=", True))
    return toks + draw(parameters(keyword))


@st.composite
def instruction(draw: st.DrawFn) -> list[Token]:
    action = draw(st.sampled_from(["reach", "grasp", "track"]))
    singles = draw(st.lists(st.sampled_from(sorted(PARAMS)), unique=True, max_size=len(PARAMS)))
    n_walls = draw(st.integers(0, 3))
    keywords = draw(st.permutations([*singles, *["wall"] * n_walls]))
    allow_point = action != "grasp" and "keep_visible" not in keywords
    toks: list[Token] = [(action, False), *draw(target(allow_point))]
    for keyword in keywords:
        toks += draw(modifier(keyword))
    return toks


# layout ------------------------------------------------------------------------------------

comment_text = st.text(
    st.characters(blacklist_characters="\n", blacklist_categories=("Cs",)), max_size=20
)


@st.composite
def separator(draw: st.DrawFn, may_be_empty: bool) -> str:
    kind = draw(st.sampled_from(["space", "space", "layout", "comment", "empty"]))
    if kind == "empty" and may_be_empty:
        return ""
    if kind == "comment":
        pad = draw(st.sampled_from(["", " ", "  ", "\t"]))
        return f"{pad}#{draw(comment_text)}\n" + draw(st.sampled_from(["", "    ", "\t"]))
    if kind == "layout":
        return draw(st.text(st.sampled_from(" \t\n\r\f"), min_size=1, max_size=6))
    return " "


@st.composite
def program_text(draw: st.DrawFn) -> str:
    toks = draw(instruction())
    parts = [draw(st.sampled_from(["", "\n", "# header\n", "#!\n\n# two\n\n", "  "]))]
    for i, (text, glue) in enumerate(toks):
        if i:
            prev = toks[i - 1][0]
            parts.append(draw(separator(glue or prev in _PUNCT)))
        parts.append(text)
    parts.append(draw(st.sampled_from(["", "\n", " # trailing\n", "\n\n# end", "\t"])))
    return "".join(parts)


def comments(text: str) -> list[str]:
    return [c.rstrip() for c in re.findall(r"#[^\n]*", text)]


@settings(
    max_examples=200,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(program_text())
@example("grasp orange keep_visible wall y>=0.2 compliant")
@example("reach [50cm,-100 mm,.4,]# c\nwall z>=-0 for tcp,elbow robust 0 2 px/s 1e-3")
@example("track object speed 1.5E+2mm/s compliant 30 N * s / m 2 timeout 1 min")
@example("reach object accel#\n1#0\ncompliant")  # two comments in one item keep their order
def test_format_preserves_meaning_and_is_idempotent(text: str) -> None:
    program, diagnostics = check(text)
    # The generator avoids every error but opposite walls that leave no room (E206) and
    # values outside the range where a program means something (E203).
    meaningless = ("to mean something", "m from the origin")
    assert all(
        d.code == "E206" or (d.code == "E203" and any(w in d.message for w in meaningless))
        for d in diagnostics
    ), (text, diagnostics)
    assume(program is not None)
    assert program is not None

    formatted = format_program(program)
    again = parse(formatted)
    assert again.content() == program.content(), formatted
    assert format_program(again) == formatted
    assert formatted.endswith("\n") and not formatted.endswith("\n\n")
    assert comments(formatted) == comments(text)
