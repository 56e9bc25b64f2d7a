"""Compile a typed program for a robot into a QP controller (built once per program)."""

from reactive_dsl.compile.compiler import (
    CompileOptions,
    RobustErrors,
    TaskController,
    compile_program,
)

__all__ = ["CompileOptions", "RobustErrors", "TaskController", "compile_program"]
