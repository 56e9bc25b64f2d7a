"""The canonical form of a program (``rtask fmt``).

Canonical means: one space between tokens, `>=`/`<=` spaced, every quantity with an explicit
unit (point coordinates are bare metres, as in `[0.5, -0.1, 0.4]`), parameters equal to their
default left out, modifiers in source order. Comments are kept: comments before the
instruction stay above it; a program with comments inside or after the instruction is laid
out one modifier per line with each comment next to the item it followed. The printed numbers
parse back to exactly the same floats, so ``parse(format_program(p)).content() == p.content()``.
"""

from __future__ import annotations

import re

from reactive_dsl.language import defaults
from reactive_dsl.language import model as m
from reactive_dsl.language.units import resolve

#: Longest single-line form; longer programs get one modifier per line.
LINE_LENGTH = 88
_INDENT = "    "
_COMMENT = re.compile(r"#[^\n]*")


def number(value: float) -> str:
    """Shortest text that parses back to ``value`` exactly (integers without ``.0``)."""
    if value == int(value) and abs(value) < 1e15:
        return str(int(value))
    return repr(value)


def _in_unit(value: float, fine: str, coarse: str, threshold: float = 0.1) -> str:
    """``value`` (SI) in the ``fine`` unit when small and exact, else in ``coarse`` (SI)."""
    if value != 0 and abs(value) < threshold:
        unit = resolve(fine)
        assert unit is not None
        text = number(value * unit.den / unit.num)
        if unit.to_si(float(text)) == value:
            return f"{text} {fine}"
    return f"{number(value)} {coarse}"


def length(value: float) -> str:
    """A length in m, or in mm when under 10 cm and exactly representable."""
    return _in_unit(value, "mm", "m")


def _modifier(mod: m.Modifier) -> str:
    if isinstance(mod, m.KeepVisible):
        if mod.margin_px == defaults.KEEP_VISIBLE_MARGIN_PX:
            return "keep_visible"
        return f"keep_visible {number(mod.margin_px)} px"
    if isinstance(mod, m.Wall):
        text = f"wall {mod.axis} {mod.op} {length(mod.value_m)}"
        if mod.bodies != defaults.WALL_BODIES:
            text += " for " + ", ".join(mod.bodies)
        return text
    if isinstance(mod, m.Compliant):
        parts = ["compliant"]
        if mod.mass_kg != defaults.COMPLIANT_MASS_KG:
            parts.append(f"{number(mod.mass_kg)} kg")
        if mod.damping_Ns_per_m != defaults.COMPLIANT_DAMPING_NS_PER_M:
            parts.append(f"{number(mod.damping_Ns_per_m)} N*s/m")
        return " ".join(parts)
    if isinstance(mod, m.Robust):
        parts = ["robust"]
        if mod.feature_px != defaults.ROBUST_FEATURE_PX:
            parts.append(f"{number(mod.feature_px)} px")
        if mod.feature_px_s != defaults.ROBUST_FEATURE_PX_S:
            parts.append(f"{number(mod.feature_px_s)} px/s")
        if mod.wall_m != defaults.ROBUST_WALL_M:
            parts.append(length(mod.wall_m))
        if mod.wall_m_s != defaults.ROBUST_WALL_M_S:
            parts.append(_in_unit(mod.wall_m_s, "mm/s", "m/s"))
        return " ".join(parts)
    if isinstance(mod, m.Speed):
        return f"speed <= {number(mod.max_m_s)} m/s"
    if isinstance(mod, m.Accel):
        return f"accel <= {number(mod.max_m_s2)} m/s^2"
    if isinstance(mod, m.Timeout):
        return f"timeout {number(mod.seconds)} s"
    return f"tolerance {length(mod.meters)}"


def _target(target: m.ObjectTarget | m.PointTarget) -> str:
    if isinstance(target, m.ObjectTarget):
        return target.name
    return "[" + ", ".join(number(v) for v in target.xyz) + "]"


def _comments(source: str) -> list[tuple[int, int, str]]:
    """``(start, end, text)`` of every comment; the language has no strings, so `#` starts one."""
    return [(c.start(), c.end(), c.group().rstrip()) for c in _COMMENT.finditer(source)]


def format_program(program: m.Program) -> str:
    """The canonical text of ``program``, ending in one newline.

    Args:
        program: A checked program; its ``source`` supplies the comments to keep.

    Returns:
        Program text that parses to the same content.
    """
    ins = program.instruction
    head = f"{ins.action} {_target(ins.target)}"
    mods = [_modifier(mod) for mod in ins.modifiers]
    comments = _comments(program.source)
    start = ins.span.start if program.source else 0
    leading = [c for c in comments if c[0] < start]
    inner = [c for c in comments if c[0] >= start]

    out: list[str] = []
    for i, (_, c_end, text) in enumerate(leading):
        out.append(text)
        nxt = leading[i + 1][0] if i + 1 < len(leading) else start
        if program.source.count("\n", c_end, nxt) >= 2:
            out.append("")

    single = " ".join([head, *mods])
    if not inner and len(single) <= LINE_LENGTH:
        out.append(single)
        return "\n".join(out) + "\n"

    # One item per line; a comment goes after the last item that starts before it.
    items = [head, *mods]
    starts = [ins.span.start] + [mod.span.start for mod in ins.modifiers]
    ends = [ins.target.span.end] + [mod.span.end for mod in ins.modifiers]
    lines_of = {i: [] for i in range(len(items))}
    trailing: dict[int, str] = {}
    for c_start, _, text in inner:
        owner = max(i for i in range(len(items)) if starts[i] <= c_start)
        same_line = "\n" not in program.source[ends[owner] : c_start]
        # Only the first comment of an item may trail it, or comments would change order.
        if same_line and owner not in trailing and not lines_of[owner] and c_start >= ends[owner]:
            trailing[owner] = text
        else:
            lines_of[owner].append(text)
    for i, item in enumerate(items):
        indent = "" if i == 0 else _INDENT
        out.append(indent + item + (f"  {trailing[i]}" if i in trailing else ""))
        for text in lines_of[i]:
            out.append(_INDENT + text)
    return "\n".join(out) + "\n"
