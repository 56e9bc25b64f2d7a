"""How every output writes a length: one formatter, so a value never reads ``-0.0 mm``.

A wall crossed by 3.8 µm printed with a fixed ``{:.1f} mm`` read ``-0.0 mm``: a crossing that
looks like none. :func:`length` picks the unit by magnitude (m, mm, µm, nm) and never rounds a
non-zero value to zero.
"""

from __future__ import annotations

import math

#: (lower bound of |value| in metres, unit, metres per unit), largest first.
_UNITS = ((1.0, "m", 1.0), (1e-3, "mm", 1e-3), (1e-6, "µm", 1e-6), (0.0, "nm", 1e-9))


def length(value_m: float | None, digits: int = 1, none: str = "-") -> str:
    """``value_m`` (metres) in the unit that suits its magnitude: ``-3.8 µm``, ``474.1 mm``,
    ``1.250 m`` (metres with ``digits + 2`` decimals); ``none`` for None, ``0 mm`` for 0.

    Args:
        value_m: A length, m (any sign), or None.
        digits: Decimals shown in mm, µm and nm.
        none: Text for a missing value.
    """
    if value_m is None:
        return none
    v = float(value_m)
    if not math.isfinite(v):
        return f"{v} m"
    if v == 0.0:
        return "0 mm"
    a = abs(v)
    for lower, unit, size in _UNITS:
        if a >= lower:
            decimals = digits + 2 if unit == "m" else digits
            scaled = v / size
            text = f"{scaled:.{decimals}f}"
            if float(text) == 0.0:  # only in nm: keep two significant digits
                text = f"{scaled:.2g}"
            return f"{text} {unit}"
    raise AssertionError("unreachable: the last unit has a lower bound of 0")


def constraint_name(name: str, frames: tuple[str, ...] | list[str] = ()) -> str:
    """A constraint's name with the frames it binds, unless the name already says them:
    ``task velocity [tcp]``, ``keep_visible [camera]``, ``wall y>=0.2 [tcp]``."""
    if not frames or name.endswith("]"):
        return name
    return f"{name} [{', '.join(frames)}]"
