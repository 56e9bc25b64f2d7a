"""The lint rule type: one rule per module under ``lint/rules``, registered in ``registry``."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from reactive_dsl.language.codes import lookup
from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import Program
from reactive_dsl.language.span import Span

#: ``check(program, robot) -> findings``; ``robot`` is None for robot-independent rules.
CheckFn = Callable[[Program, Any], Iterable[Diagnostic]]


@dataclass(frozen=True)
class Rule:
    """A static check of a program.

    Attributes:
        code: Registry code (``L3xx``) of every finding the rule makes.
        name: Kebab-case name, as in the registry.
        needs_robot: The rule reads the robot model; skipped when ``lint`` gets no robot.
        check: The function producing the findings.
        bad_examples: Programs on which the rule must report (tested).
        good_examples: Programs on which it must stay silent (tested).
    """

    code: str
    needs_robot: bool
    check: CheckFn
    bad_examples: tuple[str, ...] = field(default=())
    good_examples: tuple[str, ...] = field(default=())

    @property
    def name(self) -> str:
        """The code's registered name."""
        return lookup(self.code).name

    def finding(self, message: str, span: Span, hint: str | None = None) -> Diagnostic:
        """A diagnostic with this rule's code and default severity."""
        return Diagnostic.make(self.code, message, span, hint)
