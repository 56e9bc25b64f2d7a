"""The typed program: frozen pydantic models, every one carrying the span it came from.

All quantities are SI (m, s, kg, N s/m) or pixels. A model built in code rather than parsed
gets :data:`~reactive_dsl.language.span.NO_SPAN`.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from reactive_dsl.language import defaults
from reactive_dsl.language.span import NO_SPAN, Span

_Finite = Annotated[float, Field(allow_inf_nan=False)]
_Positive = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
_NonNegative = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]


class _Node(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    span: Span = NO_SPAN


# Targets -----------------------------------------------------------------------------------


class ObjectTarget(_Node):
    """A scene object by name; ``object`` is the scene's designated target (kept literally)."""

    kind: Literal["object"] = "object"
    name: str

    @property
    def is_designated(self) -> bool:
        """True for the keyword ``object`` (the scene decides which object that is)."""
        return self.name == "object"


class PointTarget(_Node):
    """A fixed point ``[x, y, z]`` in the world frame, metres."""

    kind: Literal["point"] = "point"
    xyz: tuple[_Finite, _Finite, _Finite]


Target = Annotated[ObjectTarget | PointTarget, Field(discriminator="kind")]


# Modifiers ---------------------------------------------------------------------------------


class KeepVisible(_Node):
    """Keep the target's projection inside the image, ``margin_px`` from the border (eq. 33)."""

    kind: Literal["keep_visible"] = "keep_visible"
    margin_px: _NonNegative = defaults.KEEP_VISIBLE_MARGIN_PX


class Wall(_Node):
    """A virtual wall: the half-space ``p[axis] op value_m`` for each frame in ``bodies``.

    The constraint's signed margin is ``sign * (p[axis] - value_m)`` (positive = allowed side);
    its rows are eq. (22)/(24) with ``p`` the frame's world position (metres).
    """

    kind: Literal["wall"] = "wall"
    axis: Literal["x", "y", "z"]
    op: Literal[">=", "<="]
    value_m: _Finite
    bodies: tuple[str, ...] = Field(default=defaults.WALL_BODIES, min_length=1)

    @property
    def sign(self) -> int:
        """+1 for ``>=`` (stay above), -1 for ``<=`` (stay below)."""
        return 1 if self.op == ">=" else -1

    @property
    def axis_index(self) -> int:
        """0, 1, 2 for x, y, z."""
        return "xyz".index(self.axis)

    def margin(self, coordinate_m: float) -> float:
        """Signed distance (m) of a coordinate to the wall; negative means the wall is crossed."""
        return self.sign * (coordinate_m - self.value_m)


class Compliant(_Node):
    """Admittance to external forces (eqs. 13–14) with ``M = mass_kg I``, ``D = damping I``."""

    kind: Literal["compliant"] = "compliant"
    mass_kg: _Positive = defaults.COMPLIANT_MASS_KG
    # The field name spells the unit N s/m as the layer contract fixes it.
    damping_Ns_per_m: _Positive = defaults.COMPLIANT_DAMPING_NS_PER_M  # noqa: N815


class Robust(_Node):
    """Robust constraint bounds (section 5, eqs. 20–29) for these error bounds.

    Attributes:
        feature_px: Image-feature measurement error bound, px.
        feature_px_s: Image-feature velocity error bound, px/s.
        wall_m: Position error bound of wall-constrained frames, m.
        wall_m_s: Velocity error bound of wall-constrained frames, m/s.
    """

    kind: Literal["robust"] = "robust"
    feature_px: _NonNegative = defaults.ROBUST_FEATURE_PX
    feature_px_s: _NonNegative = defaults.ROBUST_FEATURE_PX_S
    wall_m: _NonNegative = defaults.ROBUST_WALL_M
    wall_m_s: _NonNegative = defaults.ROBUST_WALL_M_S


class Speed(_Node):
    """Bound on the TCP's Cartesian speed along the trajectory (eqs. 6, 8g), m/s."""

    kind: Literal["speed"] = "speed"
    max_m_s: _Positive


class Accel(_Node):
    """Bound on the TCP's Cartesian acceleration along the trajectory (eqs. 6, 8h), m/s²."""

    kind: Literal["accel"] = "accel"
    max_m_s2: _Positive


class Timeout(_Node):
    """Time after which the task stops with outcome ``timeout``, s."""

    kind: Literal["timeout"] = "timeout"
    seconds: _Positive


class Tolerance(_Node):
    """TCP-to-target distance at which the target counts as reached, m."""

    kind: Literal["tolerance"] = "tolerance"
    meters: _Positive


Modifier = Annotated[
    KeepVisible | Wall | Compliant | Robust | Speed | Accel | Timeout | Tolerance,
    Field(discriminator="kind"),
]

#: Modifier keyword -> model class.
MODIFIER_TYPES: dict[str, type[BaseModel]] = {
    "keep_visible": KeepVisible,
    "wall": Wall,
    "compliant": Compliant,
    "robust": Robust,
    "speed": Speed,
    "accel": Accel,
    "timeout": Timeout,
    "tolerance": Tolerance,
}


# Instruction and program -------------------------------------------------------------------


class Instruction(_Node):
    """``<action> <target> <modifier>*`` with modifiers in source order."""

    action: Literal["reach", "grasp", "track"]
    target: Target
    modifiers: tuple[Modifier, ...] = ()

    def _one(self, cls: type[Any]) -> Any:
        return next((m for m in self.modifiers if isinstance(m, cls)), None)

    @property
    def walls(self) -> tuple[Wall, ...]:
        """Every wall, in source order."""
        return tuple(m for m in self.modifiers if isinstance(m, Wall))

    @property
    def keep_visible(self) -> KeepVisible | None:
        """The `keep_visible` modifier, or None."""
        return self._one(KeepVisible)

    @property
    def compliant(self) -> Compliant | None:
        """The `compliant` modifier, or None."""
        return self._one(Compliant)

    @property
    def robust(self) -> Robust | None:
        """The `robust` modifier, or None."""
        return self._one(Robust)

    @property
    def speed(self) -> Speed | None:
        """The `speed` modifier, or None."""
        return self._one(Speed)

    @property
    def accel(self) -> Accel | None:
        """The `accel` modifier, or None."""
        return self._one(Accel)

    @property
    def timeout(self) -> Timeout | None:
        """The `timeout` modifier, or None."""
        return self._one(Timeout)

    @property
    def tolerance(self) -> Tolerance | None:
        """The `tolerance` modifier, or None."""
        return self._one(Tolerance)

    @property
    def max_speed_m_s(self) -> float:
        """The speed bound in force (the modifier's, else the default), m/s."""
        return self.speed.max_m_s if self.speed else defaults.SPEED_MAX_M_S

    @property
    def max_accel_m_s2(self) -> float:
        """The acceleration bound in force, m/s²."""
        return self.accel.max_m_s2 if self.accel else defaults.ACCEL_MAX_M_S2

    @property
    def timeout_s(self) -> float:
        """The timeout in force, s."""
        return self.timeout.seconds if self.timeout else defaults.TIMEOUT_S

    @property
    def tolerance_m(self) -> float:
        """The reach tolerance in force, m."""
        return self.tolerance.meters if self.tolerance else defaults.TOLERANCE_M


class Program(BaseModel):
    """A checked program: its one instruction and the text it was parsed from."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    instruction: Instruction
    source: str = ""
    path: str | None = None

    @property
    def span(self) -> Span:
        """The instruction's span."""
        return self.instruction.span

    def content(self) -> dict[str, Any]:
        """What the program means, without spans, source text or path (for comparisons)."""
        return _strip_spans(self.instruction.model_dump())


def _strip_spans(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _strip_spans(v) for k, v in value.items() if k != "span"}
    if isinstance(value, list | tuple):
        return [_strip_spans(v) for v in value]
    return value
