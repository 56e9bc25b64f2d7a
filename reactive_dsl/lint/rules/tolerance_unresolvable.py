"""L307: a reach tolerance finer than the arm's repeatability or the camera can resolve."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import Program
from reactive_dsl.lint.rule import Rule

#: Finest tolerance (m) a camera-guided arm can be expected to confirm.
MIN_RESOLVABLE_M = 1e-4


def _check(program: Program, robot: Any) -> Iterator[Diagnostic]:
    tol = program.instruction.tolerance
    if tol is not None and tol.meters < MIN_RESOLVABLE_M:
        yield RULE.finding(
            f"a tolerance of {tol.meters * 1000:g} mm is finer than arm repeatability and "
            f"camera accuracy ({MIN_RESOLVABLE_M * 1000:g} mm); the task may never finish",
            tol.span,
            "a bare number is in metres; use e.g. `tolerance 5 mm`",
        )


RULE = Rule(
    code="L307",
    needs_robot=False,
    check=_check,
    bad_examples=("reach orange tolerance 0.05 mm",),
    good_examples=("reach orange tolerance 0.5 mm",),
)
