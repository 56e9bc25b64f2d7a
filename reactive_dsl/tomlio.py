"""Reading the TOML files a user hands us (scenarios, ``<stem>.robot.toml``), bounded.

``tomllib`` recurses once per nesting level (a deeply nested array is a ``RecursionError``)
and reads any size. :func:`read_toml` bounds both and turns every failure (unreadable, not
UTF-8, not TOML, too large, too deep) into one :class:`TomlError` with ``file:line:col``
where the TOML parser gives one.
"""

from __future__ import annotations

import os
import re
import tomllib
from pathlib import Path
from typing import Any

#: Largest TOML file read, bytes (a scenario of 20,000 pushes is ~2 MB).
MAX_TOML_BYTES = 16_000_000
#: Deepest nesting of tables and arrays accepted (our files use 3).
MAX_TOML_DEPTH = 16

_AT = re.compile(r"\(at line (\d+), column (\d+)\)")


class TomlError(ValueError):
    """A TOML file that cannot be used; ``str()`` is the user's message (with its place)."""


def _depth(value: Any) -> int:
    """Nesting depth of parsed TOML (iterative: never recurses on hostile input)."""
    deepest, stack = 0, [(value, 0)]
    while stack:
        v, d = stack.pop()
        deepest = max(deepest, d)
        if d > MAX_TOML_DEPTH:
            break
        if isinstance(v, dict):
            stack.extend((x, d + 1) for x in v.values())
        elif isinstance(v, list):
            stack.extend((x, d + 1) for x in v)
    return deepest


def parse_toml(text: str, name: str | os.PathLike[str]) -> dict[str, Any]:
    """Parse TOML ``text`` (``name`` labels messages), bounded in depth."""
    if len(text) > MAX_TOML_BYTES:
        raise TomlError(f"{name}: {len(text)} characters; at most {MAX_TOML_BYTES}")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        # tomllib states the position only in the message: "... (at line 3, column 14)"
        m = _AT.search(str(e))
        where = f"{name}:{m[1]}:{m[2]}" if m else str(name)
        msg = str(e)[: m.start()].strip() if m else str(e)
        raise TomlError(f"{where}: invalid TOML: {msg}") from None
    except RecursionError:
        raise TomlError(
            f"{name}: arrays or tables nested too deeply (at most {MAX_TOML_DEPTH})"
        ) from None
    if _depth(data) > MAX_TOML_DEPTH:
        raise TomlError(f"{name}: arrays or tables nested deeper than {MAX_TOML_DEPTH}")
    return data


def read_toml_text(path: str | os.PathLike[str]) -> str:
    """The UTF-8 text of a TOML file, size-checked before it is read whole."""
    p = Path(path)
    try:
        size = p.stat().st_size
        if size > MAX_TOML_BYTES:
            raise TomlError(f"{p}: {size} bytes; a TOML file may have at most {MAX_TOML_BYTES}")
        data = p.read_bytes()
    except OSError as e:
        raise TomlError(f"{p}: cannot read: {e.strerror or e}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data[: e.start].count(b"\n") + 1
        col = e.start - (data.rfind(b"\n", 0, e.start) + 1) + 1
        raise TomlError(
            f"{p}:{line}:{col}: byte 0x{data[e.start]:02x} is not valid UTF-8 (TOML is UTF-8 text)"
        ) from None


def read_toml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """:func:`read_toml_text` then :func:`parse_toml`."""
    return parse_toml(read_toml_text(path), path)
