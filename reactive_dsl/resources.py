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


#: Compiled MuJoCo model arrays that must be finite (a NaN quaternion made mj_forward
#: segfault; a NaN range made MuJoCo drop a joint's limits), by the object they belong to.
_FINITE_FIELDS = {
    "body": ("body_pos", "body_quat", "body_ipos", "body_iquat", "body_mass", "body_inertia"),
    "joint": ("jnt_pos", "jnt_axis", "jnt_range", "jnt_stiffness", "jnt_actfrcrange"),
    "dof": ("dof_damping", "dof_armature", "dof_frictionloss"),
    "geom": ("geom_size", "geom_pos", "geom_quat", "geom_friction"),
    "site": ("site_pos", "site_quat"),
    "camera": ("cam_pos", "cam_quat", "cam_fovy"),
    "actuator": ("actuator_gear", "actuator_gainprm", "actuator_biasprm", "actuator_ctrlrange",
                 "actuator_forcerange"),
    "key": ("key_qpos", "key_ctrl"),
}  # fmt: skip


def check_model_numbers(model, path: str | os.PathLike[str]) -> None:
    """Every number of a compiled MuJoCo model that describes the robot is finite.

    MuJoCo accepts ``nan`` and ``inf`` in most attributes (with a console warning) and then
    misbehaves: a NaN quaternion segfaulted ``mj_forward``; a NaN joint range silently turned
    the joint's limits off. Checked once, right after MuJoCo compiles the file.

    Raises:
        RobotModelError: The first non-finite number, with the element and attribute.
    """
    import mujoco
    import numpy as np

    from reactive_dsl.errors import RobotModelError

    kinds = {
        "body": mujoco.mjtObj.mjOBJ_BODY, "joint": mujoco.mjtObj.mjOBJ_JOINT,
        "geom": mujoco.mjtObj.mjOBJ_GEOM, "site": mujoco.mjtObj.mjOBJ_SITE,
        "camera": mujoco.mjtObj.mjOBJ_CAMERA, "actuator": mujoco.mjtObj.mjOBJ_ACTUATOR,
        "key": mujoco.mjtObj.mjOBJ_KEY,
    }  # fmt: skip
    for kind, fields in _FINITE_FIELDS.items():
        for field in fields:
            values = np.asarray(getattr(model, field, np.zeros(0)), dtype=float)
            if values.size == 0 or np.all(np.isfinite(values)):
                continue
            row = int(np.argwhere(~np.isfinite(values.reshape(len(values), -1)))[0][0])
            if kind == "dof":
                kind_obj, index = "joint", int(model.dof_jntid[row])
            else:
                kind_obj, index = kind, row
            name = mujoco.mj_id2name(model, kinds[kind_obj], index) or f"#{index}"
            attr = field.split("_", 1)[1]
            raise RobotModelError(
                f"{path}: {kind_obj} '{name}' has a non-finite {attr} "
                f"({' '.join(f'{v:g}' for v in values[row].ravel())}); every number of a model "
                "must be finite"
            )


_mujoco_log_chosen = False


def set_mujoco_log(path: str | os.PathLike[str] | None) -> None:
    """Send MuJoCo's warnings log to the file ``path`` (created on the first warning), or
    nowhere (None). MuJoCo's default, ``MUJOCO_LOG.TXT`` in the current folder, is a folder
    that is not ours to write to; ``rtask run --out DIR`` points the log into DIR."""
    global _mujoco_log_chosen
    _mujoco_log_chosen = True
    _configure_mujoco_log(path)


def default_mujoco_log() -> None:
    """No log file, unless :func:`set_mujoco_log` chose one; call before MuJoCo loads a model."""
    if not _mujoco_log_chosen:
        _configure_mujoco_log(None)


def _configure_mujoco_log(path: str | os.PathLike[str] | None) -> None:
    import mujoco

    config = mujoco.MjLogConfig.get()
    config.logto_file = path is not None
    if path is not None:
        config.logfile = os.fspath(path)
    config.set()
