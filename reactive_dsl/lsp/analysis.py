"""What the language server computes, on program text and character offsets, without the protocol.

Every function here takes the document text and 0-based character offsets (code points, as
:class:`~reactive_dsl.language.span.Span` counts them) and returns plain data; the server
(:mod:`reactive_dsl.lsp.server`) converts to and from protocol positions. Diagnostics are
exactly what ``rtask check`` and ``rtask lint`` report (same codes, spans, hints), so an editor
and the command line never disagree.
"""

from __future__ import annotations

import contextlib
import re
from dataclasses import dataclass
from typing import Any

from lark import Token
from lark.exceptions import UnexpectedInput

from reactive_dsl.language import Diagnostic, check, format_program
from reactive_dsl.language.builder import PARAMS
from reactive_dsl.language.grammar import ACTIONS, MODIFIERS, parser
from reactive_dsl.language.reference import ACTIONS_DOC, modifier_doc
from reactive_dsl.language.syntax import accepts, tokens_before
from reactive_dsl.language.units import SI_SYMBOL, UNITS, Dimension, resolve
from reactive_dsl.lint import lint

_WORD_BEFORE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*$")
_DID_YOU_MEAN = re.compile(r"did you mean `([^`]+)`\?")
_UNIT_TOKENS = {"NAME", "SLASH", "STAR", "POWER"}
_MODIFIER_TERMS = {m.upper(): m for m in MODIFIERS}
_ACTION_TERMS = {a.upper() for a in ACTIONS}


def diagnose(text: str, name: str | None = None, facts: Any = None) -> list[Diagnostic]:
    """``rtask check`` diagnostics and, for a program that checks, ``rtask lint`` findings.

    Args:
        text: The document's text.
        name: The document's name (kept on the program).
        facts: Robot and scene facts for the robot-aware rules, or None for only the rules
            that need no robot.
    """
    program, diagnostics = check(text, name)
    if program is None:
        return diagnostics
    return diagnostics + lint(program, facts)


def formatted(text: str) -> str | None:
    """The canonical form (``rtask fmt``) of a program that checks, else None."""
    program, _ = check(text)
    return None if program is None else format_program(program)


# -- quick fixes ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Fix:
    """Replace ``text[start:end]`` by ``new_text``; ``title`` is what the editor shows."""

    title: str
    start: int
    end: int
    new_text: str


def quick_fix(text: str, d: Diagnostic) -> Fix | None:
    """The edit a "did you mean" hint suggests, or None when the hint suggests none.

    The replaced text is the diagnostic's span when that is one word; when the span covers more
    (a lint finding spans its whole modifier), it is the word the message quotes inside it.
    """
    match = _DID_YOU_MEAN.search(d.hint or "")
    if match is None:
        return None
    new = match.group(1)
    start, end = d.span.start, d.span.end
    spanned = text[start:end]
    if not spanned or any(c.isspace() for c in spanned):
        for quoted in re.findall(r"`([^`]+)`", d.message):
            hit = re.search(rf"(?<![A-Za-z0-9_]){re.escape(quoted)}(?![A-Za-z0-9_])", spanned)
            if hit is not None:
                start, end = start + hit.start(), start + hit.end()
                break
        else:
            return None
    if text[start:end] == new:
        return None
    return Fix(f"Replace `{text[start:end]}` with `{new}`", start, end, new)


# -- completion ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Completion:
    """One completion: ``label`` replaces ``text[start:end]``; ``kind`` is what it names.

    ``kind`` is one of ``action``, ``modifier``, ``keyword``, ``unit``, ``object``, ``frame``,
    ``axis``, ``operator``, ``punctuation``.
    """

    label: str
    kind: str
    start: int
    end: int
    detail: str = ""
    documentation: str = ""


def _in_comment(text: str, offset: int) -> bool:
    line = text[text.rfind("\n", 0, offset) + 1 : offset]
    return "#" in line


def _current_modifier(tokens: list[Token]) -> str | None:
    for tok in reversed(tokens):
        if tok.type in _MODIFIER_TERMS:
            return _MODIFIER_TERMS[tok.type]
        if tok.type in _ACTION_TERMS:
            return None
    return None


def _unit_dimensions(modifier: str | None) -> list[Dimension]:
    if modifier is None or modifier == "wall":  # a point coordinate or a wall's position
        return [Dimension.LENGTH]
    return [p.dimension for p in PARAMS[modifier]]


def _unit_start(tokens: list[Token], word_start: int) -> int | None:
    """Where the unit being typed starts, when the cursor continues a quantity's unit."""
    j = len(tokens) - 1
    while j >= 0 and tokens[j].type in _UNIT_TOKENS:
        j -= 1
    if j < 0 or tokens[j].type != "NUMBER":
        return None
    after = tokens[j + 1 :]
    if not after:  # `0.3 |` or `0.3m|`: a unit may start here
        return word_start
    last = after[-1]
    if last.type in ("SLASH", "STAR") or (last.end_pos or 0) == word_start:
        return after[0].start_pos or 0
    return None


def complete(text: str, offset: int, facts: Any = None) -> list[Completion]:
    """What may be written at ``offset``: actions, modifiers, units, objects, frames, axes.

    Args:
        text: The document's text.
        offset: The cursor, a 0-based character offset.
        facts: Robot and scene facts (objects and frames to offer), or None.
    """
    offset = max(0, min(offset, len(text)))
    if _in_comment(text, offset):
        return []
    word = _WORD_BEFORE.search(text, 0, offset)
    word_start = word.start() if word else offset
    tokens = tokens_before(text, word_start)
    if (
        word_start > 0
        and not tokens
        and text[:word_start].strip(" \t\r\n")
        and not _only_comments(text[:word_start])
    ):
        return []  # the text before the cursor does not lex
    out: list[Completion] = []
    modifier = _current_modifier(tokens)

    unit_start = _unit_start(tokens, word_start)
    if unit_start is not None:
        typed = text[unit_start:offset].replace(" ", "")
        for dim in _unit_dimensions(modifier):
            for symbol, unit in UNITS.items():
                if unit.dimension is dim and symbol.startswith(typed):
                    base = SI_SYMBOL[dim]
                    si = f"{unit.to_si(1.0):g} {base}" if symbol != base else "SI"
                    out.append(
                        Completion(symbol, "unit", unit_start, offset, f"{dim.value} ({si})")
                    )
        if unit_start != word_start or (tokens and (tokens[-1].end_pos or 0) == word_start):
            return out  # inside a unit: nothing else fits

    accepted = accepts(text, word_start)
    prev = tokens[-1] if tokens else None

    def add(label: str, kind: str, detail: str = "", documentation: str = "") -> None:
        out.append(Completion(label, kind, word_start, offset, detail, documentation))

    if accepted and accepted <= _ACTION_TERMS | {"NAME"} and prev is None:
        for a in ACTIONS:
            add(a, "action", ACTIONS_DOC[a])
        return out
    if prev is not None and prev.type in _ACTION_TERMS:
        add("object", "keyword", "the scene's designated target object")
        if facts is not None and getattr(facts, "objects", None):
            for name, obj in facts.objects.items():
                add(name, "object", f"scene object at {_xyz(obj.position)}")
        add("[", "punctuation", "a point [x, y, z] in metres")
        return out
    if prev is not None and prev.type == "WALL":
        for axis in "xyz":
            add(axis, "axis", f"world axis {axis}: the wall is normal to it")
        return out
    if "NAME" in accepted and prev is not None and prev.type in ("FOR", "COMMA"):
        frames = sorted(getattr(facts, "start", None) or ("tcp", "elbow"))
        for f in frames:
            where = facts.start.get(f) if facts is not None else None
            add(
                f,
                "frame",
                f"robot frame, at {_xyz(where)} at the start pose"
                if where is not None
                else "robot frame",
            )
        return out
    for op, term in ((">=", "GE"), ("<=", "LE")):
        if term in accepted:
            add(
                op,
                "operator",
                "allowed side"
                if prev is not None and prev.type == "NAME"
                else "upper bound (optional)",
            )
    if "FOR" in accepted:
        add("for", "keyword", "the robot frames the wall binds (default: tcp, elbow)")
    if set(_MODIFIER_TERMS) <= accepted:
        present = {t.value for t in tokens if t.type in _MODIFIER_TERMS}
        for m in MODIFIERS:
            if m in present and m != "wall":
                continue  # E205: given once
            doc = modifier_doc(m)
            add(m, "modifier", doc.syntax, doc.markdown())
    return out


def _only_comments(text: str) -> bool:
    return all(not line.strip() or line.lstrip().startswith("#") for line in text.split("\n"))


def _xyz(p: Any) -> str:
    return "(" + ", ".join(f"{float(v):.3f}" for v in p) + ") m"


# -- hover ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Hover:
    """Markdown about ``text[start:end]``."""

    markdown: str
    start: int
    end: int


def _tokens(text: str) -> list[Token]:
    """The tokens of ``text`` up to the first character no token starts with."""
    out: list[Token] = []
    with contextlib.suppress(UnexpectedInput):  # hover works on what comes before it
        out.extend(parser().lex(text))
    return out


def hover(text: str, offset: int, facts: Any = None) -> Hover | None:
    """Markdown for the word under ``offset``: a modifier's reference, an action, a unit,
    a scene object or a robot frame; None elsewhere."""
    toks = _tokens(text)
    at = next(
        (i for i, t in enumerate(toks) if (t.start_pos or 0) <= offset < (t.end_pos or 0)), None
    )
    if at is None:
        return None
    tok = toks[at]
    start, end = tok.start_pos or 0, tok.end_pos or 0
    if tok.type in _MODIFIER_TERMS:
        return Hover(modifier_doc(tok.value).markdown(), start, end)
    if tok.type in _ACTION_TERMS:
        return Hover(
            f"```\n{tok.value} <target> <modifier>*\n```\n\n{ACTIONS_DOC[tok.value]}", start, end
        )
    if tok.type == "OBJECT":
        return Hover("`object`: the scene's designated target object.", start, end)
    if tok.type in _UNIT_TOKENS:
        first, last = at, at
        while first > 0 and toks[first - 1].type in _UNIT_TOKENS:
            first -= 1
        while last + 1 < len(toks) and toks[last + 1].type in _UNIT_TOKENS:
            last += 1
        if first > 0 and toks[first - 1].type == "NUMBER":
            spelling = "".join(t.value for t in toks[first : last + 1])
            unit = resolve(spelling)
            if unit is not None:
                u_start, u_end = toks[first].start_pos or 0, toks[last].end_pos or 0
                base = SI_SYMBOL[unit.dimension]
                si = f" = {unit.to_si(1.0):g} {base}" if unit.symbol != base else " (SI)"
                return Hover(f"`{unit.symbol}`: {unit.dimension.value}{si}", u_start, u_end)
            return None
    if tok.type == "NAME" and facts is not None:
        if at > 0 and toks[at - 1].type in _ACTION_TERMS and getattr(facts, "objects", None):
            obj = facts.objects.get(tok.value)
            if obj is not None:
                return Hover(
                    f"`{tok.value}`: scene object at rest at {_xyz(obj.position)}", start, end
                )
        where = getattr(facts, "start", {}).get(tok.value)
        if where is not None and at > 0 and toks[at - 1].type in ("FOR", "COMMA"):
            return Hover(
                f"`{tok.value}`: robot frame, at {_xyz(where)} at the start pose", start, end
            )
    return None


__all__ = [
    "Completion",
    "Fix",
    "Hover",
    "complete",
    "diagnose",
    "formatted",
    "hover",
    "quick_fix",
]
