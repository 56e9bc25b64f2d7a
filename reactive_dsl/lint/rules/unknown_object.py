"""L313: the target names an object the scene does not have."""

from __future__ import annotations

import difflib
from collections.abc import Iterator
from typing import Any

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import Program
from reactive_dsl.lint.rule import Rule


def _check(program: Program, facts: Any) -> Iterator[Diagnostic]:
    target = program.instruction.target
    if getattr(target, "kind", None) != "object" or facts.objects is None:
        return  # not an object, or no scene to look it up in (a URDF robot)
    if facts.target_position(target.name) is not None:
        return
    names = sorted(facts.objects)
    close = difflib.get_close_matches(target.name, names, n=1)
    hint = f"did you mean `{close[0]}`?" if close else None
    shown = ", ".join(f"`{n}`" for n in names) or "none"
    what = "no designated object" if target.name == "object" else f"no object `{target.name}`"
    yield RULE.finding(f"the scene has {what} (objects: {shown})", target.span, hint)


RULE = Rule(
    code="L313",
    needs_robot=True,
    check=_check,
    bad_examples=("reach ornage",),
    good_examples=("reach orange", "reach object"),
)
