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
