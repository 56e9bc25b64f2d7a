"""Locate data files that ship inside the wheel and also live at the top of a source checkout."""

from __future__ import annotations

from pathlib import Path

_PKG = Path(__file__).resolve().parent


def grammar_path() -> Path:
    """Path of ``task.lark``: inside the installed package, else the checkout's ``grammar/``."""
    for candidate in (_PKG / "grammar" / "task.lark", _PKG.parent / "grammar" / "task.lark"):
        if candidate.is_file():
            return candidate
    raise FileNotFoundError("task.lark is missing from the installation (grammar/task.lark)")


def examples_dir() -> Path:
    """The bundled example programs: the package's ``examples/``, else the checkout's
    ``programs/`` (the source they ship from)."""
    for candidate in (_PKG / "examples", _PKG.parent / "programs"):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError("the example programs are missing from the installation")


def example_programs() -> dict[str, Path]:
    """Every bundled example program by name (``case_study`` -> ``.../case_study.task``)."""
    return {p.stem: p for p in sorted(examples_dir().glob("*.task"))}
