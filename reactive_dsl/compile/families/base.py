"""The family interface: every DSL modifier (and every built-in limit) is one member."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from reactive_dsl.compile.context import CompileContext


@dataclass(eq=False)
class Family:
    """One constraint or objective family of the compiled QP.

    Attributes:
        name: what it bounds, in the paper's words (``"wall y>=0.2 [elbow]"``).
        span: the DSL span it came from, or None for the robot's own limits.
        source: the DSL text of that span ("" for built-ins).
        hard: hard rows are never relaxed when the QP is infeasible.
        equation: the paper's equation numbers it implements.
    """

    name: str
    span: Any
    source: str
    hard: bool
    equation: str

    def blocks(self, ctx: CompileContext) -> list:
        """Symbolic row blocks ``lb <= A u <= ub`` (``control.qp.RowBlock``)."""
        return []

    def parameters(self) -> dict[str, Any]:
        """Parameters in SI units, for ``rtask explain``."""
        return {}

    def frames(self) -> tuple[str, ...]:
        """Robot frames the family binds."""
        return ()
