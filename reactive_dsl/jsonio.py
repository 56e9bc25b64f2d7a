"""The one JSON writer of the package: strict JSON (no NaN, no Infinity), everywhere.

``json.dumps`` writes ``NaN`` and ``Infinity`` by default, which no strict parser reads
(DESIGN.md: all JSON the product writes is strict). :func:`dumps` turns every non-finite
float (Python or numpy) into ``null`` and numpy scalars and arrays into plain JSON, then
serialises with ``allow_nan=False`` so nothing non-finite can slip through.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np


def strict(value: Any) -> Any:
    """``value`` with non-finite floats as None and numpy values as plain Python values."""
    if isinstance(value, bool) or value is None or isinstance(value, str | int):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, np.generic):
        return strict(value.item())
    if isinstance(value, np.ndarray):
        return strict(value.tolist())
    if isinstance(value, dict):
        return {str(k): strict(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [strict(v) for v in value]
    if hasattr(value, "model_dump"):  # a pydantic model
        return strict(value.model_dump())
    return value


def dumps(value: Any, **kwargs: Any) -> str:
    """Strict JSON text of ``value`` (non-finite numbers become ``null``)."""
    return json.dumps(strict(value), allow_nan=False, **kwargs)


def write_json(path: str | os.PathLike[str], value: Any, **kwargs: Any) -> None:
    """Write ``value`` as strict JSON (indented, newline-terminated) to ``path``.

    Written to a temporary file beside it and renamed, so a reader never sees half a file.
    """
    path = Path(path)
    kwargs.setdefault("indent", 2)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text(dumps(value, **kwargs) + "\n", encoding="utf-8")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
