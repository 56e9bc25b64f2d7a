"""L316: the target is a scene object without a sphere geom."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import Program
from reactive_dsl.lint.rule import Rule


def _check(program: Program, facts: Any) -> Iterator[Diagnostic]:
    target = program.instruction.target
    if getattr(target, "kind", None) != "object" or facts.objects is None:
        return
    name = facts.designated_object if target.name == "object" else target.name
    obj = facts.objects.get(name or "")
    if obj is None or obj.radius is not None:
        return  # unknown objects are L313's
    spheres = sorted(n for n, o in facts.objects.items() if o.radius is not None)
    hint = f"target a sphere ({', '.join(f'`{n}`' for n in spheres)})" if spheres else None
    yield RULE.finding(
        f"`{name}` has no sphere geom: the perception and the grasp locate an object by its "
        "sphere (centre and radius)",
        target.span,
        hint or "give the object a sphere geom in the scene file",
    )


RULE = Rule(
    code="L316",
    needs_robot=True,
    check=_check,
    bad_examples=(),  # the bundled scene's only object is a sphere; tested with another scene
    good_examples=("reach orange", "grasp object"),
)
