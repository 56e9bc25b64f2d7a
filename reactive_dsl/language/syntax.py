"""Translating Lark's exceptions into diagnostics; Lark's own messages are never shown.

Each message says what was found and lists what the grammar accepts at that point; a
misspelt action, modifier or keyword gets a difflib "did you mean".
"""

from __future__ import annotations

import difflib
import unicodedata

from lark import Token
from lark.exceptions import UnexpectedCharacters, UnexpectedInput, UnexpectedToken

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.grammar import ACTIONS, KEYWORDS, MODIFIERS, parser
from reactive_dsl.language.span import Span

_ACTION_TERMS = {a.upper() for a in ACTIONS}
_MODIFIER_TERMS = {m.upper() for m in MODIFIERS}
_TARGET_TERMS = {"NAME", "OBJECT", "LSQB"}

#: Words people write for an action, mapped to the action that does it.
_ACTION_SYNONYMS = {
    "move": "reach",
    "go": "reach",
    "goto": "reach",
    "approach": "reach",
    "pick": "grasp",
    "grab": "grasp",
    "take": "grasp",
    "follow": "track",
}

_PUNCT = {
    "GE": "`>=`",
    "LE": "`<=`",
    "LSQB": "`[`",
    "RSQB": "`]`",
    "COMMA": "`,`",
    "STAR": "`*`",
    "SLASH": "`/`",
    "POWER": "a power such as `^2`",
    "NUMBER": "a number",
    "$END": "end of program",
}

_ORDER = [w.upper() for w in KEYWORDS] + list(_PUNCT) + ["NAME"]


def token_span(tok: Token) -> Span:
    """The span of a Lark token."""
    return Span(
        line=tok.line or 1,
        column=tok.column or 1,
        end_line=tok.end_line or tok.line or 1,
        end_column=tok.end_column or tok.column or 1,
        start=tok.start_pos or 0,
        end=tok.end_pos or 0,
    )


def closest(word: str, candidates: tuple[str, ...] | list[str]) -> str | None:
    """The candidate closest to ``word`` (case-insensitive first, then difflib), or None."""
    for c in candidates:
        if c.lower() == word.lower():
            return c
    if len(word) > 2 * max(map(len, candidates)):
        return None  # far longer than any candidate: no near miss, and difflib would be slow
    match = difflib.get_close_matches(word.lower(), list(candidates), n=1, cutoff=0.6)
    return match[0] if match else None


def _name_role(prev: Token | None) -> str:
    if prev is None:
        return "a name"
    if prev.type in {"NUMBER", "STAR", "SLASH"}:
        return "a unit"
    if prev.type == "WALL":
        return "an axis (`x`, `y`, `z`)"
    # After a comma a name can only continue a `for` list (point coordinates are numbers).
    if prev.type in ("FOR", "COMMA"):
        return "a frame name"
    if prev.type in _ACTION_TERMS:
        return "an object name"
    return "a name"


def describe_expected(expected: set[str], prev: Token | None = None) -> str:
    """Human words for a set of terminal names, modifiers grouped, in a stable order."""
    words: list[str] = []
    names = set(expected)
    if names >= _MODIFIER_TERMS:
        words.append("a modifier (" + ", ".join(f"`{m}`" for m in MODIFIERS) + ")")
        names -= _MODIFIER_TERMS
    for term in _ORDER:
        if term not in names:
            continue
        if term == "NAME":
            words.append(_name_role(prev))
        elif term in _PUNCT:
            words.append(_PUNCT[term])
        else:
            words.append(f"`{term.lower()}`")
    return ", ".join(words) if words else "nothing more"


def describe_token(tok: Token) -> str:
    """How a found token is named in a message."""
    if tok.type == "NUMBER":
        return f"number `{tok.value}`"
    if tok.type == "NAME":
        return f"`{tok.value}`"
    if tok.type == "$END":
        return "end of program"
    return f"`{tok.value}`"


def tokens_before(text: str, pos: int) -> list[Token]:
    """The tokens that end at or before ``pos`` (empty when the text there does not lex)."""
    try:
        return [t for t in parser().lex(text[:pos]) if (t.end_pos or 0) <= pos]
    except UnexpectedInput:
        return []


def accepts(text: str, pos: int) -> set[str]:
    """Terminal names the grammar accepts after ``text[:pos]`` (empty if that is already wrong)."""
    try:
        ip = parser().parse_interactive(text[:pos])
        ip.exhaust_lexer()
        return set(ip.accepts())
    except UnexpectedInput:
        return set()


def _char_name(ch: str) -> str:
    if ch.isprintable() and ch.isascii():
        return f"`{ch}`"
    name = unicodedata.name(ch, "")
    return f"U+{ord(ch):04X}" + (f" ({name})" if name else "")


def translate(text: str, exc: UnexpectedInput) -> Diagnostic:
    """The diagnostic for a Lark syntax error on ``text``."""
    if isinstance(exc, UnexpectedCharacters):
        return _unexpected_character(text, exc)
    if isinstance(exc, UnexpectedToken):
        return _unexpected_token(text, exc)
    pos = getattr(exc, "pos_in_stream", 0) or 0
    return Diagnostic.make("E101", "the text does not match the grammar", Span.at_offset(text, pos))


def _unexpected_character(text: str, exc: UnexpectedCharacters) -> Diagnostic:
    pos = exc.pos_in_stream
    ch = text[pos] if pos < len(text) else ""
    accepted = accepts(text, pos)
    tokens = tokens_before(text, pos)
    prev = tokens[-1] if tokens else None
    expected = describe_expected(accepted, prev) if accepted else None
    message = f"unexpected character {_char_name(ch)}"
    if expected:
        message += f"; expected {expected}"
    hint = None
    if ch in "<>=!" and accepted & {"GE", "LE"}:
        hint = "a wall is a closed half-space: write `>=` or `<=`, e.g. `wall y >= 0.2`"
    elif ch in "<>=" and "LE" not in accepted and "NUMBER" in accepted:
        hint = "bounds are written `speed <= 0.3 m/s` or simply `speed 0.3 m/s`"
    elif ch in "²³":
        hint = "write powers with `^`, e.g. `m/s^2`"
    elif ch == "µ":
        hint = "write micro-units out, e.g. `0.001 mm`"
    elif ch in "({":
        hint = "modifier parameters follow the keyword directly, e.g. `compliant 2 kg`"
    elif ch in "\"'":
        hint = "the language has no strings; an object is named by a bare word, e.g. `orange`"
    elif not ch.isascii() and ch.isspace():
        hint = "replace it with an ordinary space"
    return Diagnostic.make("E100", message, Span.at_offset(text, pos, pos + len(ch)), hint)


def _unexpected_token(text: str, exc: UnexpectedToken) -> Diagnostic:
    tok = exc.token
    expected = set(exc.expected or ())
    start = tok.start_pos or 0
    tokens = tokens_before(text, start) if tok.type != "$END" else tokens_before(text, len(text))
    prev = tokens[-1] if tokens else None
    before = tokens[-2] if len(tokens) > 1 else None

    if tok.type == "$END":
        if not tokens:
            return Diagnostic.make(
                "E105",
                "the program holds no instruction",
                Span.at_offset(text, 0),
                "write one instruction, e.g. `reach orange`",
            )
        end = prev.end_pos or 0
        return Diagnostic.make(
            "E102",
            f"the program ends too early; expected {describe_expected(expected, prev)}",
            Span.at_offset(text, end),
            _end_hint(prev),
        )

    # A misspelt keyword right after a number was taken as that number's unit.
    if prev is not None and prev.type == "NAME" and before is not None and before.type == "NUMBER":
        from reactive_dsl.language.units import resolve

        if resolve(prev.value) is None:
            guess = closest(prev.value, [*MODIFIERS, "for"])
            if guess is not None:
                code = "E104" if guess in MODIFIERS else "E101"
                kind = "modifier" if guess in MODIFIERS else "word"
                return Diagnostic.make(
                    code,
                    f"unknown {kind} `{prev.value}`",
                    token_span(prev),
                    f"did you mean `{guess}`?",
                )

    found = describe_token(tok)
    span = token_span(tok)
    if expected and expected <= _ACTION_TERMS:
        if tok.type == "NAME":
            guess = _ACTION_SYNONYMS.get(tok.value.lower()) or closest(tok.value, ACTIONS)
            hint = f"did you mean `{guess}`?" if guess else "actions are `reach`, `grasp`, `track`"
            return Diagnostic.make("E103", f"unknown action {found}", span, hint)
        return Diagnostic.make(
            "E103",
            f"a program starts with an action (`reach`, `grasp`, `track`), not {found}",
            span,
            "write the action first, e.g. `reach orange`",
        )
    # Only right after the action is a lone NAME a target; after `wall`, `for` or a comma it
    # is an axis or a frame, handled below.
    if prev is not None and prev.type in _ACTION_TERMS and expected and expected <= _TARGET_TERMS:
        hint = None
        if tok.type in _MODIFIER_TERMS | {"FOR"}:
            hint = f"`{tok.value}` is a keyword; write the target first, e.g. `reach orange ...`"
        elif tok.type in _ACTION_TERMS:
            hint = "a program holds one instruction: `<action> <target> <modifier>*`"
        return Diagnostic.make(
            "E107",
            f"expected a target (an object name, `object`, or a point `[x, y, z]`), found {found}",
            span,
            hint,
        )
    if tok.type in _ACTION_TERMS and expected & _MODIFIER_TERMS:
        return Diagnostic.make(
            "E106",
            f"a second action {found}: a program holds exactly one instruction",
            span,
            "split the task into separate programs, one instruction each",
        )
    if tok.type == "NAME" and expected & _MODIFIER_TERMS:
        candidates = [*MODIFIERS, "for"] if "FOR" in expected else list(MODIFIERS)
        guess = closest(tok.value, candidates)
        if guess == "for":
            return Diagnostic.make("E101", f"unknown word {found}", span, "did you mean `for`?")
        if guess is not None:
            hint = f"did you mean `{guess}`?"
        elif prev is not None and prev.type == "NAME" and "COMMA" not in expected:
            hint = (
                f"modifiers are {', '.join(f'`{m}`' for m in MODIFIERS)}; "
                "separate frames in a `for` list with commas"
            )
        else:
            hint = f"modifiers are {', '.join(f'`{m}`' for m in MODIFIERS)}"
        if "COMMA" in expected and prev is not None and prev.type == "NAME":
            hint = f"separate frames with commas: `for {prev.value}, {tok.value}`"
            if guess is not None:
                hint = f"did you mean `{guess}`? (frames are separated by commas)"
        return Diagnostic.make("E104", f"unknown modifier {found}", span, hint)
    hint = None
    if "NAME" in expected and prev is not None and prev.type == "COMMA" and tok.value in MODIFIERS:
        hint = f"remove the comma before `{tok.value}`: it ends the `for` list"
    elif "NAME" in expected and tok.value in KEYWORDS:
        hint = f"`{tok.value}` is a reserved word of the language and cannot be used as a name"
    return Diagnostic.make(
        "E101",
        f"unexpected {found}; expected {describe_expected(expected, prev)}",
        span,
        hint,
    )


def _end_hint(prev: Token) -> str | None:
    hints = {
        "WALL": "a wall needs an axis, a comparison and a length, e.g. `wall y >= 0.2`",
        "GE": "give the wall's position, e.g. `wall y >= 0.2`",
        "LE": "give the bound, e.g. `<= 0.3 m/s`",
        "FOR": "name the frames, e.g. `for tcp, elbow`",
        "COMMA": "a comma must be followed by another item",
        "SPEED": "give the bound, e.g. `speed <= 0.3 m/s`",
        "ACCEL": "give the bound, e.g. `accel <= 1.5 m/s^2`",
        "TIMEOUT": "give the time, e.g. `timeout 20 s`",
        "TOLERANCE": "give the distance, e.g. `tolerance 5 mm`",
        "LSQB": "a point is written `[x, y, z]` in metres",
    }
    if prev.type in _ACTION_TERMS:
        return f"give the target, e.g. `{prev.value} orange`"
    return hints.get(prev.type)
