"""One root exception and one subclass per stage (see STYLE: lark/sqlfluff habits).

Foreign errors are re-raised ``from`` the original with our context added. Errors that come
from a program carry the :class:`~reactive_dsl.language.diagnostics.Diagnostic` objects that
describe them, so the CLI renders text and JSON from the same data.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


class ReactiveDSLError(Exception):
    """Root of every error this package raises on purpose."""

    def __init__(self, message: str, diagnostics: Sequence[Any] = ()) -> None:
        super().__init__(message)
        self.message = message
        self.diagnostics = list(diagnostics)


class ProgramError(ReactiveDSLError):
    """The program text is not a valid program (bad input, exit code 2)."""


class ParseError(ProgramError):
    """Syntax error: the text does not match the grammar."""


class TypeCheckError(ProgramError):
    """The text parses but is ill-typed (wrong unit dimension, bad value, repeated modifier)."""


class LintError(ReactiveDSLError):
    """Static analysis against the robot and scene found errors."""


class RobotModelError(ReactiveDSLError):
    """A robot description cannot be loaded or lacks a named frame."""


class ScenarioError(ReactiveDSLError):
    """A disturbance scenario file is unreadable or invalid."""


class CompileError(ReactiveDSLError):
    """A program cannot be compiled into a controller for this robot."""


class SolverError(ReactiveDSLError):
    """A QP backend is unknown or failed in a way the fallback cannot absorb."""


class PerceptionError(ReactiveDSLError):
    """The camera or detector cannot provide measurements."""


class RenderError(PerceptionError):
    """Offscreen rendering is unavailable on this machine."""


class TaskRuntimeError(ReactiveDSLError):
    """The runtime loop failed (a bug or an unusable robot state, not a task outcome)."""
