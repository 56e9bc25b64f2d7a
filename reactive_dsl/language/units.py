"""Units of the task language and their conversion to SI (pixels for image quantities).

A quantity is a number with an optional unit; a bare number takes the default unit of the
parameter it sets (see :mod:`reactive_dsl.language.defaults`). Conversion multiplies by an
exact rational ``num / den`` so that, e.g., ``5 mm`` is the float nearest to 0.005.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from enum import Enum


class Dimension(Enum):
    """Physical dimension of a quantity; ``value`` is the word used in messages."""

    LENGTH = "length"
    TIME = "time"
    ANGLE = "angle"
    PIXEL = "image distance"
    PIXEL_RATE = "image speed"
    SPEED = "speed"
    ACCEL = "acceleration"
    MASS = "mass"
    DAMPING = "damping"


@dataclass(frozen=True)
class Unit:
    """A unit: its canonical spelling, dimension, and exact factor ``num / den`` to SI."""

    symbol: str
    dimension: Dimension
    num: float = 1.0
    den: float = 1.0

    def to_si(self, value: float) -> float:
        """``value`` in this unit, expressed in the SI unit of its dimension."""
        if self.den == 1.0:
            return value * self.num
        return value * self.num / self.den


_UNITS = (
    Unit("m", Dimension.LENGTH),
    Unit("cm", Dimension.LENGTH, den=100.0),
    Unit("mm", Dimension.LENGTH, den=1000.0),
    Unit("s", Dimension.TIME),
    Unit("ms", Dimension.TIME, den=1000.0),
    Unit("min", Dimension.TIME, num=60.0),
    Unit("deg", Dimension.ANGLE, num=3.141592653589793, den=180.0),
    Unit("rad", Dimension.ANGLE),
    Unit("px", Dimension.PIXEL),
    Unit("px/s", Dimension.PIXEL_RATE),
    Unit("m/s", Dimension.SPEED),
    Unit("cm/s", Dimension.SPEED, den=100.0),
    Unit("mm/s", Dimension.SPEED, den=1000.0),
    Unit("m/s^2", Dimension.ACCEL),
    Unit("cm/s^2", Dimension.ACCEL, den=100.0),
    Unit("mm/s^2", Dimension.ACCEL, den=1000.0),
    Unit("kg", Dimension.MASS),
    Unit("g", Dimension.MASS, den=1000.0),
    Unit("N*s/m", Dimension.DAMPING),
)

#: Accepted spellings that mean the same unit as a canonical one.
_ALIASES = {
    "m/s2": "m/s^2",
    "cm/s2": "cm/s^2",
    "mm/s2": "mm/s^2",
    "Ns/m": "N*s/m",
    "kg/s": "N*s/m",
    "sec": "s",
}

UNITS: dict[str, Unit] = {u.symbol: u for u in _UNITS}

#: The SI (or pixel) unit each dimension is expressed in inside the package.
SI_SYMBOL: dict[Dimension, str] = {
    Dimension.LENGTH: "m",
    Dimension.TIME: "s",
    Dimension.ANGLE: "rad",
    Dimension.PIXEL: "px",
    Dimension.PIXEL_RATE: "px/s",
    Dimension.SPEED: "m/s",
    Dimension.ACCEL: "m/s^2",
    Dimension.MASS: "kg",
    Dimension.DAMPING: "N*s/m",
}


def resolve(spelling: str) -> Unit | None:
    """The unit written as ``spelling`` (canonical or alias), or None if unknown."""
    return UNITS.get(_ALIASES.get(spelling, spelling))


def units_of(dimension: Dimension) -> list[str]:
    """Canonical symbols of every unit of ``dimension``, SI first."""
    return [u.symbol for u in _UNITS if u.dimension is dimension]


def suggest(spelling: str) -> str | None:
    """The known unit closest to an unknown ``spelling`` (difflib), or None."""
    candidates = list(UNITS) + list(_ALIASES)
    by_fold = {c.lower(): c for c in candidates}
    if spelling.lower() in by_fold:
        return _ALIASES.get(by_fold[spelling.lower()], by_fold[spelling.lower()])
    if len(spelling) > 2 * max(map(len, candidates)):
        return None  # far longer than any unit: no near miss, and difflib would be slow
    match = difflib.get_close_matches(spelling, candidates, n=1, cutoff=0.6)
    return _ALIASES.get(match[0], match[0]) if match else None
