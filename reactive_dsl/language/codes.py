"""The registry of diagnostic codes: stable identifiers users can search for.

Ranges: ``E1xx`` input and syntax (raised as :class:`~reactive_dsl.errors.ParseError`),
``E2xx`` types, units and values (:class:`~reactive_dsl.errors.TypeCheckError`), ``L3xx``
lint findings. A code, once published, keeps its meaning; retired codes are never reused.
Every code has an example program in ``programs/bad/`` and an entry in ``docs/language.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Severity = Literal["error", "warning"]


@dataclass(frozen=True)
class Code:
    """One diagnostic code.

    Attributes:
        code: The stable identifier, e.g. ``"E104"``.
        name: A short kebab-case name, e.g. ``"unknown-modifier"``.
        severity: Default severity of diagnostics with this code.
        summary: One line saying what is wrong.
    """

    code: str
    name: str
    severity: Severity
    summary: str


_ALL = (
    Code("E100", "unexpected-character", "error", "a character that no token can start with"),
    Code("E101", "unexpected-token", "error", "a token the grammar does not accept here"),
    Code("E102", "unexpected-end", "error", "the program ends in the middle of a construct"),
    Code("E103", "unknown-action", "error", "the instruction does not start with an action"),
    Code("E104", "unknown-modifier", "error", "a word where a modifier is expected"),
    Code("E105", "empty-program", "error", "the text holds no instruction"),
    Code("E106", "second-instruction", "error", "a program holds exactly one instruction"),
    Code("E107", "missing-target", "error", "the action is not followed by a target"),
    Code("E109", "point-arity", "error", "a point literal needs exactly three coordinates"),
    Code("E110", "input-too-large", "error", "the program text exceeds the size limit"),
    Code("E111", "not-utf8", "error", "the file is not valid UTF-8 text"),
    Code("E112", "unreadable-file", "error", "the file cannot be read"),
    Code("E201", "unknown-unit", "error", "a unit the language does not know"),
    Code("E202", "wrong-dimension", "error", "a quantity of the wrong dimension"),
    Code("E203", "value-out-of-range", "error", "a value outside its allowed range"),
    Code("E204", "number-not-finite", "error", "a number too large to represent"),
    Code("E205", "repeated-modifier", "error", "a modifier given twice where one makes sense"),
    Code("E206", "walls-leave-no-space", "error", "walls on one axis that leave no free space"),
    Code("E207", "keep-visible-point", "error", "`keep_visible` on a point literal"),
    Code("E208", "grasp-point", "error", "`grasp` of a point literal"),
    Code("E209", "duplicate-frame", "error", "a frame named twice in one `for` list"),
    Code("E210", "unknown-axis", "error", "a wall axis other than x, y, z"),
    Code("E211", "too-many-parameters", "error", "more parameters than the modifier takes"),
    Code("L301", "redundant-wall", "warning", "a wall implied by another wall"),
    Code("L302", "narrow-free-space", "warning", "walls leave a free slab too thin to move in"),
    Code("L303", "speed-implausible", "error", "a speed bound no arm reaches (a unit slip?)"),
    Code("L304", "accel-implausible", "error", "an acceleration bound no arm reaches"),
    Code("L305", "track-fixed-point", "warning", "`track` of a point that cannot move"),
    Code("L306", "robust-without-constraint", "warning", "`robust` with nothing to protect"),
    Code("L307", "tolerance-unresolvable", "warning", "a tolerance below what can be sensed"),
    Code("L308", "start-violates-wall", "error", "a frame starts on the wrong side of a wall"),
    Code("L309", "target-behind-wall", "error", "the target lies behind a wall on the TCP"),
    Code("L310", "target-out-of-reach", "error", "the target is beyond the arm's reach"),
    Code("L311", "target-below-table", "error", "the target is below the table top"),
    Code("L312", "bound-beyond-robot", "warning", "a speed/accel bound the joints cannot reach"),
    Code("L313", "unknown-object", "error", "the target names no object of the scene"),
    Code("L314", "no-camera", "error", "`keep_visible` on a robot without a camera"),
    Code("L315", "unknown-frame", "error", "a wall binds a frame the robot does not have"),
    Code("L316", "target-not-sphere", "error", "the target object has no sphere geom"),
    Code("L317", "wall-above-grasp", "error", "a TCP wall between an object and its pre-grasp"),
    Code("L318", "length-implausible", "error", "a bare length too large for metres (cm?)"),
)

#: Every code by identifier.
CODES: dict[str, Code] = {c.code: c for c in _ALL}


def lookup(code: str) -> Code:
    """The registry entry of ``code``; raises ``KeyError`` for an unregistered code."""
    return CODES[code]
