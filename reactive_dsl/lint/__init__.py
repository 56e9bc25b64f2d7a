"""Static analysis of checked programs (``rtask lint``).

``lint(program)`` runs the robot-independent rules; ``lint(program, robot)`` also runs the
rules flagged ``needs_robot`` (the robot is passed through untyped, so this package does not
import the robot layer).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import Program
from reactive_dsl.lint.registry import RULES
from reactive_dsl.lint.rule import Rule


def lint(program: Program, robot: Any = None, rules: Iterable[Rule] = RULES) -> list[Diagnostic]:
    """Findings of every applicable rule, sorted by position.

    Args:
        program: A program that passed ``check``.
        robot: The robot model for robot-aware rules, or None to skip them.
        rules: The rules to run (default: all registered).

    Returns:
        Diagnostics with ``L3xx`` codes, errors and warnings.
    """
    findings: list[Diagnostic] = []
    for rule in rules:
        if rule.needs_robot and robot is None:
            continue
        findings.extend(rule.check(program, robot))
    return sorted(findings, key=lambda d: (d.span.start, d.code))


__all__ = ["RULES", "Rule", "lint"]
