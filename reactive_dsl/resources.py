"""Locate data files that ship inside the wheel and also live at the top of a source checkout."""

from __future__ import annotations

import os
import re
from pathlib import Path

_PKG = Path(__file__).resolve().parent


def grammar_path() -> Path:
    """Path of ``task.lark``: inside the installed package, else the checkout's ``grammar/``."""
    for candidate in (_PKG / "grammar" / "task.lark", _PKG.parent / "grammar" / "task.lark"):
        if candidate.is_file():
            return candidate
    raise FileNotFoundError("task.lark is missing from the installation (grammar/task.lark)")


#: Largest MJCF file (and each file it includes) read, bytes; published arm models are < 1 MB.
MAX_MODEL_BYTES = 50_000_000
#: Deepest chain of ``<include>``s followed.
MAX_INCLUDE_DEPTH = 16
#: Attributes that name files MuJoCo reads (the ``*dir`` ones prefix asset files).
_FILE_ATTRS = ("file", "meshdir", "texturedir", "assetdir")


_COMMENT = re.compile(r"<!--.*?-->", re.DOTALL)
_TAG = re.compile(r"<([A-Za-z_][\w.:-]*)([^<>]*)>")
_ATTR = re.compile(r"""\b(file|meshdir|texturedir|assetdir)\s*=\s*("([^"]*)"|'([^']*)')""")


def check_model_files(path: str | os.PathLike[str]) -> None:
    """Confine an MJCF model to its own folder, before MuJoCo or Pinocchio opens it.

    Every ``<include file=...>`` (followed recursively) and every other file MuJoCo would
    read (``file=`` of meshes, textures, height fields, skins; ``meshdir``, ``texturedir``,
    ``assetdir``) must be a relative path that stays inside the folder of the model file: an
    absolute path or one that leaves it through ``..`` or a symbolic link is refused.

    The tags are read with a scanner as lenient as MuJoCo's parser (which accepts comments
    an XML parser refuses, such as ``--`` inside one); an attribute the scanner sees but
    MuJoCo would not is refused too, never the other way round.

    Raises:
        RobotModelError: A file outside the folder, a missing include, a file over
            :data:`MAX_MODEL_BYTES`, or includes nested deeper than :data:`MAX_INCLUDE_DEPTH`.
    """
    from reactive_dsl.errors import RobotModelError

    main = Path(path)
    root_dir = main.resolve().parent

    def confined(value: str, where: str) -> Path:
        p = Path(value)
        target = (root_dir / p).resolve()
        if p.is_absolute() or not target.is_relative_to(root_dir):
            raise RobotModelError(
                f"{where}: `{value}` is outside the model's folder {root_dir}; a model may "
                "read files only from its own folder (give a path relative to it)"
            )
        return target

    def visit(file: Path, depth: int, chain: tuple[Path, ...]) -> None:
        if depth > MAX_INCLUDE_DEPTH:
            raise RobotModelError(f"{main}: includes nested deeper than {MAX_INCLUDE_DEPTH}")
        try:
            size = file.stat().st_size
            if size > MAX_MODEL_BYTES:
                raise RobotModelError(
                    f"{file}: {size} bytes; a model file may have at most {MAX_MODEL_BYTES}"
                )
            text = file.read_text(encoding="utf-8", errors="replace")
        except OSError as e:
            raise RobotModelError(f"{file}: cannot read: {e.strerror or e}") from None
        text = _COMMENT.sub(" ", text)
        for tag in _TAG.finditer(text):
            name = tag[1]
            for attr in _ATTR.finditer(tag[2]):
                key, value = attr[1], attr[3] if attr[3] is not None else attr[4]
                line = text.count("\n", 0, tag.start()) + 1
                where = f"{file}:{line}: <{name} {key}=...>"
                target = confined(value, where)
                if name == "include" and key == "file":
                    if target in chain:
                        raise RobotModelError(f"{where}: including {target.name} makes a cycle")
                    if not target.is_file():
                        raise RobotModelError(f"{where}: included file `{value}` not found")
                    visit(target, depth + 1, (*chain, target))

    visit(main, 0, (main.resolve(),))


def examples_dir() -> Path:
    """The bundled example programs: the package's ``examples/``, else the checkout's
    ``programs/`` (the source they ship from)."""
    for candidate in (_PKG / "examples", _PKG.parent / "programs"):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError("the example programs are missing from the installation")


def example_programs() -> dict[str, Path]:
    """Every bundled example program by name (``case_study`` -> ``.../case_study.task``)."""
    return {p.stem: p for p in sorted(examples_dir().glob("*.task"))}
