"""Named slices of the QP's flat parameter vector.

The compiled QP is one CasADi Function of a flat parameter vector ``p`` (built once per
program). Families declare the symbols they need by name; the runtime writes numbers into
the matching slices of a preallocated numpy array each cycle.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca


@dataclass
class ParamLayout:
    """Accumulates named parameter blocks; ``finish()`` returns the stacked symbol."""

    _parts: list[ca.SX] = field(default_factory=list)
    slices: dict[str, slice] = field(default_factory=dict)
    shapes: dict[str, tuple[int, ...]] = field(default_factory=dict)
    size: int = 0
    _symbols: dict[str, ca.SX] = field(default_factory=dict)

    def add(self, name: str, *shape: int) -> ca.SX:
        """Declare a block; returns its SX symbol (column vector, or matrix for 2-D shapes).

        Matrices are stored row-major in ``p`` so a C-ordered numpy array can be copied in
        with one ``ravel()`` view.
        """
        if name in self.slices:
            return self._symbols[name]
        count = 1
        for s in shape:
            count *= s
        flat = ca.SX.sym(name, count)
        self._parts.append(flat)
        self.slices[name] = slice(self.size, self.size + count)
        self.shapes[name] = tuple(shape)
        self.size += count
        if len(shape) == 2:
            rows, cols = shape
            # reshape is column-major in CasADi: reshape to (cols, rows) and transpose.
            sym = ca.reshape(flat, cols, rows).T
        else:
            sym = flat
        self._symbols[name] = sym
        return sym

    def get(self, name: str) -> ca.SX:
        return self._symbols[name]

    def finish(self) -> ca.SX:
        return ca.vertcat(*self._parts) if self._parts else ca.SX(0, 1)
