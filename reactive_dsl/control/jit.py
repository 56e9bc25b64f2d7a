"""The controller's CasADi functions as machine code: generated C, compiled once, cached on disk.

CasADi evaluates an SX Function in its virtual machine at about 3 ns per instruction; the
case-study cycle runs ~15 000 of them (kinematics, dynamics, observer, QP data), ~45 µs of the
step. The same functions as generated C compiled with ``-O1`` run ~10x faster. A controller's
functions go into **one** C file; its SHA-256 (with the compiler command and the CasADi
version) names a shared library in the cache directory, so each distinct (program, robot) is
compiled once per machine (about a second) and loaded from then on (milliseconds).

Mode (``CompileOptions.jit``, default from the ``RTASK_JIT`` environment variable):

- ``"auto"`` (default): compile when a C compiler is found (``$CC``, ``cc``, ``gcc`` or
  ``clang``), otherwise keep the virtual machine (same results, slower);
- ``"on"``: compile, and fail with :class:`~reactive_dsl.errors.SolverError` if that is
  impossible;
- ``"off"``: never compile.

The cache lives in ``$RTASK_CACHE_DIR``, else ``$XDG_CACHE_HOME/reactive_dsl``, else
``~/.cache/reactive_dsl``; deleting it is always safe. It keeps the :data:`CACHE_SIZE` libraries
used most recently (about 100–300 kB each) and deletes older ones when it builds a new one.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca

from reactive_dsl.errors import SolverError

__all__ = ["JIT_MODES", "cache_dir", "compile_functions", "default_mode", "find_compiler"]

JIT_MODES = ("auto", "on", "off")
_FLAGS = ("-O1", "-shared", "-fPIC", "-fno-math-errno")
#: Functions larger than this stay in the virtual machine: compile time grows faster than
#: linearly with the size of one C function (gcc -O1 on a 92k-instruction one: minutes).
MAX_INSTRUCTIONS = 40_000
#: Libraries kept in the cache (least recently used ones beyond this are deleted).
CACHE_SIZE = 200
_FAILED: set[str] = set()  # libraries whose compilation failed in this process (no retry)


def default_mode() -> str:
    """``RTASK_JIT`` if it names a mode, else ``"auto"``."""
    mode = os.environ.get("RTASK_JIT", "auto").strip().lower()
    return mode if mode in JIT_MODES else "auto"


def find_compiler() -> str | None:
    """Path of the C compiler to use, or None."""
    cc = os.environ.get("CC")
    for name in ([cc] if cc else []) + ["cc", "gcc", "clang"]:
        path = shutil.which(name)
        if path:
            return path
    return None


def cache_dir() -> Path:
    """Where compiled libraries are kept (see the module docstring)."""
    env = os.environ.get("RTASK_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg else Path.home() / ".cache"
    return base / "reactive_dsl"


def _source(fns: list[ca.Function]) -> str:
    cg = ca.CodeGenerator("rtask_kernels.c", {"with_header": False, "with_export": True})
    for f in fns:
        cg.add(f)
    return cg.dump()


def _build(src: str, lib: Path, cc: str) -> None:
    lib.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
        c_file = Path(tmp) / "kernels.c"
        c_file.write_text(src, encoding="utf-8")
        out = Path(tmp) / lib.name
        proc = subprocess.run(
            [cc, *_FLAGS, "-o", str(out), str(c_file), "-lm"],
            capture_output=True,
            text=True,
            check=False,
        )
        if proc.returncode != 0:
            raise SolverError(f"C compiler failed ({cc}): {proc.stderr.strip()[:400]}")
        os.replace(out, lib)  # atomic: a concurrent process sees all of it or nothing


def compile_functions(fns: list[ca.Function], mode: str | None = None) -> list[ca.Function]:
    """The same functions, compiled (or loaded from the cache) when ``mode`` allows.

    Args:
        fns: SX Functions with distinct names (others, and SX Functions of more than
            :data:`MAX_INSTRUCTIONS`, are returned unchanged).
        mode: ``"auto"``, ``"on"`` or ``"off"``; None reads :func:`default_mode`.

    Returns:
        Functions with the same signatures, in the same order.

    Raises:
        SolverError: ``mode == "on"`` and no compiler is found or compilation fails; or an
            unknown mode.
    """
    mode = default_mode() if mode is None else mode
    if mode not in JIT_MODES:
        raise SolverError(f"unknown jit mode {mode!r}; expected one of {', '.join(JIT_MODES)}")
    sx = [f for f in fns if f.is_a("SXFunction") and f.n_instructions() <= MAX_INSTRUCTIONS]
    if mode == "off" or not sx:
        return list(fns)
    cc = find_compiler()
    if cc is None:
        if mode == "on":
            raise SolverError("jit is on but no C compiler was found (set CC)")
        return list(fns)
    src = _source(sx)
    key = hashlib.sha256(
        "\0".join([src, cc, " ".join(_FLAGS), ca.__version__]).encode()
    ).hexdigest()[:24]
    lib = cache_dir() / f"rtask_{key}.so"
    if key in _FAILED:
        return list(fns)
    try:
        compiled = _load(sx, lib, src, cc)
    except (OSError, RuntimeError, SolverError) as e:
        _FAILED.add(key)
        if mode == "on":
            raise SolverError(f"cannot compile the controller: {e}") from e
        warnings.warn(
            f"controller not compiled ({e}); running CasADi's virtual machine",
            RuntimeWarning,
            stacklevel=2,
        )
        return list(fns)
    return [compiled.get(f.name(), f) for f in fns]


def _prune(folder: Path, keep: int) -> None:
    """Delete all but the ``keep`` most recently used libraries (best effort)."""
    libs = []
    for path in folder.glob("rtask_*.so"):
        try:
            libs.append((path.stat().st_mtime, path))
        except OSError:
            continue
    libs.sort(reverse=True)
    for _, path in libs[keep:]:
        path.unlink(missing_ok=True)


def _load(sx: list[ca.Function], lib: Path, src: str, cc: str) -> dict[str, ca.Function]:
    """The functions from ``lib``, built first if it is missing or cannot be loaded."""
    if lib.exists():
        with contextlib.suppress(OSError):  # a read-only cache still loads
            os.utime(lib)  # most recently used: kept by the next prune
    else:
        _build(src, lib, cc)
        _prune(lib.parent, CACHE_SIZE)
    try:
        return {f.name(): ca.external(f.name(), str(lib)) for f in sx}
    except RuntimeError:  # a damaged file in the cache: build it again, once
        lib.unlink(missing_ok=True)
        _build(src, lib, cc)
        return {f.name(): ca.external(f.name(), str(lib)) for f in sx}
