"""From the parse tree to the typed program: units to SI and the semantic checks.

Every problem becomes a :class:`Diagnostic`; building goes on after an error so one run
reports as many independent mistakes as it can.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from lark import Token, Tree

from reactive_dsl.language import model as m
from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.grammar import MODIFIERS
from reactive_dsl.language.span import Span
from reactive_dsl.language.syntax import closest, token_span
from reactive_dsl.language.units import Dimension, resolve, suggest, units_of

D = Dimension


@dataclass(frozen=True)
class Param:
    """One parameter of a modifier: model field, dimension, range, and its doc word."""

    field: str
    dimension: Dimension
    word: str
    positive: bool = True


#: Parameters of each modifier, in the order bare numbers fill them.
PARAMS: dict[str, tuple[Param, ...]] = {
    "keep_visible": (Param("margin_px", D.PIXEL, "margin", positive=False),),
    "compliant": (
        Param("mass_kg", D.MASS, "mass"),
        Param("damping_Ns_per_m", D.DAMPING, "damping"),
    ),
    "robust": (
        Param("feature_px", D.PIXEL, "feature error", positive=False),
        Param("feature_px_s", D.PIXEL_RATE, "feature velocity error", positive=False),
        Param("wall_m", D.LENGTH, "wall position error", positive=False),
        Param("wall_m_s", D.SPEED, "wall velocity error", positive=False),
    ),
    "speed": (Param("max_m_s", D.SPEED, "speed bound"),),
    "accel": (Param("max_m_s2", D.ACCEL, "acceleration bound"),),
    "timeout": (Param("seconds", D.TIME, "timeout"),),
    "tolerance": (Param("meters", D.LENGTH, "tolerance"),),
}


@dataclass(frozen=True)
class Quantity:
    """A number as written: value in SI (None if unusable), dimension if a unit was given."""

    value: float | None
    dimension: Dimension | None
    unit: str | None
    text: str
    span: Span


def span_of(node: Tree | Token) -> Span:
    """The span of a tree (from propagated positions) or a token."""
    if isinstance(node, Token):
        return token_span(node)
    meta = node.meta
    return Span(
        line=meta.line,
        column=meta.column,
        end_line=meta.end_line,
        end_column=meta.end_column,
        start=meta.start_pos,
        end=meta.end_pos,
    )


@dataclass(frozen=True)
class Meaningful:
    """The range of a parameter outside which a program means nothing (``E203``), in SI.

    Not the robot's capability (lint checks that against the robot), but where the number
    stops describing any task: a 1e-320 kg admittance mass, a 1e300 m tolerance.
    """

    lo: float
    hi: float
    unit: str
    why: str


#: Meaningful ranges by model field (SI). Zero where ``Param.positive`` is False is allowed.
MEANINGFUL: dict[str, Meaningful] = {
    "margin_px": Meaningful(0.0, 1000.0, "px", "a margin larger than any camera image"),
    "mass_kg": Meaningful(1e-3, 1e3, "kg", "an admittance mass the 4 ms loop can integrate"),
    "damping_Ns_per_m": Meaningful(1e-2, 1e5, "N*s/m", "an admittance damping that yields"),
    "feature_px": Meaningful(0.0, 1000.0, "px", "a feature error within an image"),
    "feature_px_s": Meaningful(0.0, 1e4, "px/s", "a feature velocity error a camera sees"),
    "wall_m": Meaningful(0.0, 1.0, "m", "a wall position error within an arm's workspace"),
    "wall_m_s": Meaningful(0.0, 10.0, "m/s", "a wall velocity error an arm can feel"),
    "max_m_s": Meaningful(1e-4, 1e4, "m/s", "a speed at which a task ends within hours"),
    "max_m_s2": Meaningful(1e-3, 1e5, "m/s^2", "an acceleration a trajectory can use"),
    "seconds": Meaningful(1e-2, 1e6, "s", "a timeout of at least one control cycle"),
    "meters": Meaningful(1e-6, 1.0, "m", "a tolerance between a micrometre and the arm's size"),
}
#: Largest wall position or point coordinate that means a place near a robot, m.
MAX_COORDINATE_M = 100.0


def _a(dim: Dimension) -> str:
    """The dimension's name with its article: "a length", "an acceleration"."""
    return ("an " if dim.value[0] in "aeiou" else "a ") + dim.value


def _dim_units(dim: Dimension) -> str:
    return ", ".join(f"`{u}`" for u in units_of(dim))


class Builder:
    """Builds a :class:`~reactive_dsl.language.model.Instruction` from the parse tree."""

    def __init__(self, text: str) -> None:
        self.text = text
        self.diagnostics: list[Diagnostic] = []

    def error(self, code: str, message: str, span: Span, hint: str | None = None) -> None:
        """Record one diagnostic."""
        self.diagnostics.append(Diagnostic.make(code, message, span, hint))

    # -- quantities ---------------------------------------------------------------------

    def quantity(self, tree: Tree) -> Quantity:
        """Convert ``NUMBER unit?`` to SI, reporting unknown units and overflow."""
        number: Token = tree.children[0]
        span = span_of(tree)
        text = self.text[span.start : span.end]
        value = float(number.value)
        if not math.isfinite(value):
            self.error(
                "E204",
                f"the number `{_short(number.value)}` is too large to represent",
                token_span(number),
                "use a value of sensible size, or a larger unit",
            )
            return Quantity(None, None, None, text, span)
        if len(tree.children) == 1:
            return Quantity(value, None, None, text, span)
        unit_tree: Tree = tree.children[1]
        spelling = "".join(str(t) for t in unit_tree.scan_values(lambda _: True))
        unit = resolve(spelling)
        if unit is None:
            self._unknown_unit(spelling, span_of(unit_tree))
            return Quantity(None, None, spelling, text, span)
        si = unit.to_si(value)
        if not math.isfinite(si):
            self.error("E204", f"`{_short(text)}` is too large to represent", span)
            return Quantity(None, None, None, text, span)
        return Quantity(si, unit.dimension, unit.symbol, text, span)

    def _unknown_unit(self, spelling: str, span: Span) -> None:
        guess = suggest(spelling)
        if guess is None and spelling.isidentifier():
            keyword = closest(spelling, list(MODIFIERS))
            if keyword is not None:
                self.error(
                    "E104", f"unknown modifier `{spelling}`", span, f"did you mean `{keyword}`?"
                )
                return
        hint = (
            f"did you mean `{guess}`?" if guess else "units are m cm mm s ms px px/s m/s m/s^2 kg"
        )
        self.error("E201", f"unknown unit `{_short(spelling)}`", span, hint)

    def params(self, keyword: str, quantities: list[Quantity]) -> dict[str, float]:
        """Assign quantities to a modifier's parameters: by unit, else in order (bare)."""
        spec = PARAMS[keyword]
        values: dict[str, float] = {}
        filled: set[str] = set()
        for q in quantities:
            if q.dimension is not None:
                slot = next((p for p in spec if p.dimension is q.dimension), None)
                if slot is None:
                    takes = " and ".join(
                        f"{_a(p.dimension)} ({_dim_units(p.dimension)})" for p in spec
                    )
                    self.error(
                        "E202",
                        f"`{q.text}` is {_a(q.dimension)}; `{keyword}` takes {takes}",
                        q.span,
                        f"write it in {_dim_units(spec[0].dimension)}" if len(spec) == 1 else None,
                    )
                    continue
                if slot.field in filled:
                    self.error(
                        "E211",
                        f"`{keyword}` got its {slot.word} twice",
                        q.span,
                        "give each parameter once",
                    )
                    continue
            else:
                slot = next((p for p in spec if p.field not in filled), None)
                if slot is None:
                    self.error(
                        "E211",
                        f"`{keyword}` takes at most {len(spec)} parameter"
                        f"{'s' if len(spec) > 1 else ''}; `{q.text}` is one too many",
                        q.span,
                        "remove it, or write its unit if it sets another parameter",
                    )
                    continue
            filled.add(slot.field)
            if q.value is None:
                continue
            if (slot.positive and q.value <= 0) or q.value < 0:
                need = "positive" if slot.positive else "zero or positive"
                what = f"`{keyword}`" if len(spec) == 1 else f"the {slot.word} of `{keyword}`"
                self.error(
                    "E203",
                    f"{what} must be {need}, got `{q.text}`",
                    q.span,
                    None,
                )
                continue
            sense = MEANINGFUL.get(slot.field)
            if sense is not None and not sense.lo <= q.value <= sense.hi:
                what = f"`{keyword}`" if len(spec) == 1 else f"the {slot.word} of `{keyword}`"
                self.error(
                    "E203",
                    f"{what} must be between {sense.lo:g} and {sense.hi:g} {sense.unit} to mean "
                    f"something, got `{q.text}`",
                    q.span,
                    f"{sense.why}; check the number and its unit",
                )
                continue
            values[slot.field] = q.value
        return values

    def coordinate(self, q: Quantity, what: str) -> bool:
        """E203 for a wall position or point coordinate farther than any robot reaches."""
        if q.value is not None and abs(q.value) > MAX_COORDINATE_M:
            self.error(
                "E203",
                f"{what} `{q.text}` is {abs(q.value):.3g} m from the origin; at most "
                f"{MAX_COORDINATE_M:g} m means a place near a robot",
                q.span,
                "positions are in metres in the world frame; check the number and its unit",
            )
            return False
        return True

    # -- the instruction ------------------------------------------------------------------

    def instruction(self, tree: Tree) -> m.Instruction | None:
        """Build the instruction, or None when an error makes it unusable."""
        action_tree, target_tree, *modifier_trees = tree.children
        action = str(action_tree.children[0])
        target = self.target(target_tree)
        modifiers: list[Any] = []
        for mt in modifier_trees:
            built = self.modifier(mt)
            if built is not None:
                modifiers.append(built)
        self.check_repeats(modifiers)
        self.check_walls([w for w in modifiers if isinstance(w, m.Wall)])
        if isinstance(target, m.PointTarget):
            for mod in modifiers:
                if isinstance(mod, m.KeepVisible):
                    self.error(
                        "E207",
                        "`keep_visible` needs a scene object to see; the target is a point",
                        mod.span,
                        "name a scene object as target (e.g. `object`), or drop `keep_visible`",
                    )
            if action == "grasp":
                self.error(
                    "E208",
                    "`grasp` needs a scene object to close the gripper on; the target is a point",
                    target.span,
                    "name an object (e.g. `grasp orange`), or `reach` the point",
                )
        if target is None or self.diagnostics:
            return None
        return m.Instruction(
            action=action, target=target, modifiers=tuple(modifiers), span=span_of(tree)
        )

    def target(self, tree: Tree) -> m.ObjectTarget | m.PointTarget | None:
        """The target: object name, ``object``, or a point literal in metres."""
        span = span_of(tree)
        if tree.data == "object_target":
            return m.ObjectTarget(name=str(tree.children[0]), span=span)
        if tree.data == "designated_target":
            return m.ObjectTarget(name="object", span=span)
        coords = [c for c in tree.children if isinstance(c, Tree)]
        if len(coords) != 3:
            self.error(
                "E109",
                f"a point literal needs 3 coordinates, got {len(coords)}",
                span,
                "write `[x, y, z]` in metres (or with units, e.g. `[50 cm, -10 cm, 40 cm]`)",
            )
            for c in coords:
                self.quantity(c)
            return None
        xyz: list[float] = []
        for c in coords:
            q = self.quantity(c)
            if q.value is None:
                continue
            if q.dimension not in (None, D.LENGTH):
                self.error(
                    "E202",
                    f"`{q.text}` is {_a(q.dimension)}; a point coordinate is a length",
                    q.span,
                    f"write it in {_dim_units(D.LENGTH)}",
                )
                continue
            if not self.coordinate(q, "the coordinate"):
                continue
            xyz.append(q.value)
        if len(xyz) != 3:
            return None
        return m.PointTarget(xyz=(xyz[0], xyz[1], xyz[2]), span=span)

    def modifier(self, tree: Tree) -> Any:
        """One modifier model, or None after an error."""
        keyword = tree.data
        span = span_of(tree)
        if keyword == "wall":
            return self.wall(tree, span)
        quantities = [self.quantity(c) for c in tree.children if isinstance(c, Tree)]
        before = len(self.diagnostics)
        values = self.params(keyword, quantities)
        if len(self.diagnostics) > before:
            return None
        if keyword in ("speed", "accel", "timeout", "tolerance") and not values:
            return None
        return m.MODIFIER_TYPES[keyword](span=span, **values)

    def wall(self, tree: Tree, span: Span) -> m.Wall | None:
        """``wall <axis> (>=|<=) <length> [for <frame>, ...]``."""
        _, axis_tok, op_tree, qty_tree, *rest = tree.children
        before = len(self.diagnostics)
        axis = str(axis_tok)
        if axis not in ("x", "y", "z"):
            guess = axis.lower() if axis.lower() in ("x", "y", "z") else None
            self.error(
                "E210",
                f"unknown axis `{_short(axis)}`; a wall is normal to `x`, `y` or `z`",
                token_span(axis_tok),
                f"did you mean `{guess}`?" if guess else "axes are world axes: `x`, `y`, `z`",
            )
        op = str(op_tree.children[0])
        q = self.quantity(qty_tree)
        if q.dimension not in (None, D.LENGTH) and q.value is not None:
            self.error(
                "E202",
                f"`{q.text}` is {_a(q.dimension)}; a wall's position is a length",
                q.span,
                f"write it in {_dim_units(D.LENGTH)}",
            )
        if q.dimension in (None, D.LENGTH):
            self.coordinate(q, "the wall position")
        bodies: tuple[str, ...] | None = None
        if rest:
            names = [t for t in rest[0].children if isinstance(t, Token) and t.type == "NAME"]
            seen: set[str] = set()
            for t in names:
                if str(t) in seen:
                    self.error(
                        "E209",
                        f"frame `{t}` is listed twice in this `for` list",
                        token_span(t),
                        "name each frame once",
                    )
                seen.add(str(t))
            bodies = tuple(str(t) for t in names)
        if len(self.diagnostics) > before or q.value is None:
            return None
        extra = {"bodies": bodies} if bodies is not None else {}
        return m.Wall(axis=axis, op=op, value_m=q.value, span=span, **extra)

    def check_repeats(self, modifiers: list[Any]) -> None:
        """Every modifier but `wall` may appear once (E205)."""
        first: dict[str, Any] = {}
        for mod in modifiers:
            if isinstance(mod, m.Wall):
                continue
            if mod.kind in first:
                prior = first[mod.kind].span
                self.error(
                    "E205",
                    f"`{mod.kind}` is given twice; only one makes sense",
                    mod.span,
                    f"keep one of them (the first is at {prior.line}:{prior.column})",
                )
            else:
                first[mod.kind] = mod

    def check_walls(self, walls: list[m.Wall]) -> None:
        """Two walls on one axis that leave a shared frame no free space (E206)."""
        for i, later in enumerate(walls):
            for earlier in walls[:i]:
                if later.axis != earlier.axis or later.op == earlier.op:
                    continue
                low, high = (earlier, later) if earlier.op == ">=" else (later, earlier)
                if low.value_m < high.value_m:
                    continue
                shared = [b for b in later.bodies if b in earlier.bodies]
                if shared:
                    self.error(
                        "E206",
                        f"walls leave `{shared[0]}` no free space: {low.axis} >= "
                        f"{low.value_m:g} m and {high.axis} <= {high.value_m:g} m",
                        later.span,
                        f"the other wall is at {earlier.span.line}:{earlier.span.column}; "
                        "check the comparison direction and the values",
                    )
                    return


def _short(text: str, limit: int = 40) -> str:
    return text if len(text) <= limit else text[: limit - 1] + "…"
