"""L302: opposite walls on one axis leave a frame a free slab too thin to move in."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from reactive_dsl.language.diagnostics import Diagnostic
from reactive_dsl.language.model import Program
from reactive_dsl.lint.rule import Rule

#: Thinnest free slab (m) a frame of an arm link can sensibly move in.
MIN_FREE_SLAB_M = 0.05


def _check(program: Program, robot: Any) -> Iterator[Diagnostic]:
    walls = program.instruction.walls
    for i, later in enumerate(walls):
        # One finding per wall that narrows a slab: the narrowest slab it closes.
        narrowest: tuple[float, Any, str] | None = None
        for earlier in walls[:i]:
            if later.axis != earlier.axis or later.op == earlier.op:
                continue
            low, high = (earlier, later) if earlier.op == ">=" else (later, earlier)
            width = high.value_m - low.value_m
            if not 0 < width < MIN_FREE_SLAB_M or (narrowest and width >= narrowest[0]):
                continue
            shared = [b for b in later.bodies if b in earlier.bodies]
            if shared:
                narrowest = (width, earlier, shared[0])
        if narrowest is not None:
            width, earlier, frame = narrowest
            yield RULE.finding(
                f"walls leave `{frame}` a free slab only {width * 1000:g} mm thick "
                f"along {later.axis}",
                later.span,
                f"the other wall is at {earlier.span.line}:{earlier.span.column}; "
                f"leave at least {MIN_FREE_SLAB_M * 100:g} cm",
            )


RULE = Rule(
    code="L302",
    needs_robot=False,
    check=_check,
    bad_examples=("reach orange wall z >= 0.30 wall z <= 0.32",),
    good_examples=("reach orange wall z >= 0.1 wall z <= 0.6",),
)
