"""What each modifier means, for tools that explain a program (hover in an editor, `explain`).

Nothing here is a second copy of the documentation: the meaning is the modifier model's own
docstring (:mod:`reactive_dsl.language.model`), the parameters, their dimensions and bare
units come from the builder's parameter table and :mod:`~reactive_dsl.language.defaults`, and
the defaults are the model fields' defaults. The one thing only this module holds is the
equation of the method behind each modifier (numbers as in the paper), which
``docs/language.md`` quotes verbatim (a test keeps the two equal).
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass

from reactive_dsl.language import defaults
from reactive_dsl.language.builder import PARAMS
from reactive_dsl.language.grammar import MODIFIERS
from reactive_dsl.language.model import MODIFIER_TYPES
from reactive_dsl.language.units import Dimension, units_of

#: The equation of the method each modifier puts in force (Zanchettin & Rocco 2017).
EQUATIONS: dict[str, str] = {
    "keep_visible": "ξ̈_inf ≤ P u + Ṗ q̇ ≤ ξ̈_sup, bounds from (22) for margin ≤ ξ ≤ ξ_max − margin"
    " (eqs. 30–33)",
    "wall": "J_p u ≤ p̈_sup − J̇_p q̇, p̈_sup the largest acceleration keeping φ(p, ṗ) ≤ 0"
    " (eqs. 17–24)",
    "compliant": "Δẋ_{k+1} = Δẋ_k + Ts M⁻¹(μ_k − D Δẋ_k), x̃_ref = x_ref + Δx (eqs. 13–14)",
    "robust": "p̈_sup = max p̈ such that A π_k + B p̈ ⊕ A𝒟 ⊕ 𝒱 ⊆ 𝒮 (eq. 22)",
    "speed": "|ẋ_{k+1}| ≤ ẋ_max, in the trajectory generator and the QP (eqs. 6, 8g)",
    "accel": "|J̇ q̇ + J u| ≤ ẍ_max, in the trajectory generator and the QP (eqs. 6, 8h)",
}

#: Modifiers whose bound may be written after an optional `<=`.
_OPTIONAL_LE = ("speed", "accel")


@dataclass(frozen=True)
class ParamDoc:
    """One parameter of a modifier as a user writes it.

    Attributes:
        word: Its name in the docs (``"margin"``).
        dimension: The dimension a written unit must have, or None (the wall's axis, side and
            frame list are words, not quantities).
        units: Accepted canonical unit symbols, SI first (empty for words).
        bare_unit: The unit a bare number takes, or None.
        default: The value when it is left out, as text with its unit, or None if required.
        allowed: ``"> 0"``, ``"≥ 0"`` or ``"any"``.
    """

    word: str
    dimension: Dimension | None
    units: tuple[str, ...]
    bare_unit: str | None
    default: str | None
    allowed: str


@dataclass(frozen=True)
class ModifierDoc:
    """Everything an editor shows about one modifier keyword."""

    keyword: str
    syntax: str
    meaning: str
    params: tuple[ParamDoc, ...]
    equation: str | None

    def markdown(self) -> str:
        """The hover text: syntax, meaning, equation, a table of the parameters."""
        out = [f"```\n{self.syntax}\n```", self.meaning]
        if self.equation:
            out.append(f"Equation: `{self.equation}`")
        if self.params:
            rows = [
                "| parameter | unit | bare number | default | allowed |",
                "|---|---|---|---|---|",
            ]
            for p in self.params:
                units = ", ".join(f"`{u}`" for u in p.units) or "—"
                bare = f"`{p.bare_unit}`" if p.bare_unit else "—"
                rows.append(
                    f"| {p.word} | {units} | {bare} | {p.default or 'required'} | {p.allowed} |"
                )
            out.append("\n".join(rows))
        return "\n\n".join(out)


def _fmt(value: float, unit: str) -> str:
    return f"{value:g} {unit}"


def _meaning(keyword: str) -> str:
    doc = inspect.getdoc(MODIFIER_TYPES[keyword]) or ""
    return " ".join(doc.split("\n\n")[0].split()).replace("``", "`")


def _param_docs(keyword: str) -> tuple[ParamDoc, ...]:
    if keyword == "wall":
        length = Dimension.LENGTH
        return (
            ParamDoc("axis", None, ("x", "y", "z"), None, None, "x, y or z"),
            ParamDoc("side", None, (">=", "<="), None, None, "`>=` or `<=`"),
            ParamDoc(
                "position", length, tuple(units_of(length)), defaults.BARE_UNIT[length], None, "any"
            ),
            ParamDoc("for list", None, (), None, ", ".join(defaults.WALL_BODIES), "robot frames"),
        )
    fields = MODIFIER_TYPES[keyword].model_fields
    docs = []
    for p in PARAMS[keyword]:
        unit = defaults.BARE_UNIT[p.dimension]
        default = fields[p.field].default
        docs.append(
            ParamDoc(
                word=p.word,
                dimension=p.dimension,
                units=tuple(units_of(p.dimension)),
                bare_unit=unit,
                default=_fmt(default, unit) if isinstance(default, float) else _absent(keyword),
                allowed="> 0" if p.positive else "≥ 0",
            )
        )
    return tuple(docs)


def _absent(keyword: str) -> str | None:
    """The value in force when a required-parameter modifier is left out altogether."""
    value = {
        "speed": (defaults.SPEED_MAX_M_S, "m/s"),
        "accel": (defaults.ACCEL_MAX_M_S2, "m/s^2"),
        "timeout": (defaults.TIMEOUT_S, "s"),
        "tolerance": (defaults.TOLERANCE_M * 1000.0, "mm"),
    }.get(keyword)
    return None if value is None else f"{_fmt(*value)} without `{keyword}`"


def _syntax(keyword: str, params: tuple[ParamDoc, ...]) -> str:
    if keyword == "wall":
        return "wall <axis> (>= | <=) <position> [for <frame>, <frame>, ...]"
    le = " [<=]" if keyword in _OPTIONAL_LE else ""
    required = keyword in ("speed", "accel", "timeout", "tolerance")
    words = [f"<{p.word}>" if required else f"[{p.word}]" for p in params]
    return " ".join([keyword + le, *words])


def modifier_doc(keyword: str) -> ModifierDoc:
    """The reference of one modifier keyword; ``KeyError`` for a word that is not one."""
    if keyword not in MODIFIERS:
        raise KeyError(keyword)
    params = _param_docs(keyword)
    return ModifierDoc(
        keyword=keyword,
        syntax=_syntax(keyword, params),
        meaning=_meaning(keyword),
        params=params,
        equation=EQUATIONS.get(keyword),
    )


#: What each action does, for hover and completion details.
ACTIONS_DOC: dict[str, str] = {
    "reach": "Go to the target (for a scene object: the pre-grasp point above it).",
    "grasp": "Reach a pre-grasp pose above a scene object, approach, close the gripper, lift.",
    "track": "Follow a moving target until the timeout.",
}
