"""What the product sees in a robot file, and the plant it simulates: ONE model check.

:func:`describe` reads an MJCF (an arm alone or a whole scene) or a URDF as published, with
what the user states beside it (``<stem>.robot.toml`` or ``--tcp/--elbow/--camera``), and
returns an :class:`ArmModel`: the arm's joints and their limits (with where each came from),
how every joint will be driven, the frames chosen for the roles ``tcp``/``elbow``/``camera``,
the start pose, and the plant model with the arm's actuators converted **in memory** (through
``mujoco.MjSpec``, never on disk) to the axis servo of :mod:`reactive_dsl.sim.actuation`::

    <general gainprm="1" biastype="affine" biasprm="0 -Kp -Kd" forcerange="-tau_max tau_max">

so ``ctrl = tau_ff + Kp q_ref(t) + Kd dq_ref`` and the controller's feed-forward torque goes in.
Published forms and how they are read (``g`` is the gear):

- position servo (``<position kp kv>``, ``<general gainprm="Kp" biasprm="0 -Kp -Kd">``, any
  ``ctrlrange``): ``Kp = g² kp``, ``Kd = g² kv`` (kv may be 0); the ``ctrlrange`` goes (the
  joint range remains the position limit);
- ``<intvelocity kp>``: the same servo around the integrated set-point (activation dropped);
- ``<velocity kv>``: ``Kd = g² kv``, ``Kp`` critically damped on the joint's inertia at home;
- ``<motor>`` (no servo in the file): the axis servo is supplied: ``Kp`` reaches the torque
  limit at :data:`SERVO_SATURATION_ERROR_RAD` (at least :data:`SERVO_BANDWIDTH_RAD_S` on the
  joint's inertia at home), critically damped; MuJoCo evaluates it in its implicit
  integrator like every other servo;
- no actuator (a URDF): the same supplied servo.

Torque limit per joint: the actuator's ``forcerange`` (× gear), else the joint's
``actuatorfrcrange`` (a URDF's ``effort``), else a motor's ``ctrlrange`` × gear × gain, else
``.robot.toml [limits] tau_max``; none -> :class:`RobotModelError` naming that key.

Lint, compile, run and ``rtask robot`` all go through this function, so what lint accepts is
what run simulates. This module needs MuJoCo only (no Pinocchio, nothing of the controller).
"""

from __future__ import annotations

import math
import os
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from reactive_dsl.errors import RobotModelError
from reactive_dsl.resources import check_model_files, check_model_numbers, default_mujoco_log
from reactive_dsl.robot.bundled import WORLD_PATH

#: The roles a task refers to (the names in a program); the file's own names map onto them.
TCP, ELBOW, CAMERA = "tcp", "elbow", "camera"
ROLES = (TCP, ELBOW, CAMERA)
#: Site names taken as the TCP when neither a ``tcp`` site nor a mapping exists (in order).
FLANGE_SITES = (
    "attachment_site", "pinch_site", "link_tcp", "tool0", "flange", "ee_site",
    "end_effector", "eef_site", "grip_site", "tool_site",
)  # fmt: skip
#: Degrees of freedom a task controls: the TCP's position and orientation (the compiler's
#: TASK_DIM; a test keeps them equal). An arm with fewer joints is refused.
TASK_DOF = 6
#: Defaults when neither the file nor ``.robot.toml [limits]`` states a limit.
DEFAULT_DQ_MAX = 2.0  # rad/s
DEFAULT_DDQ_MAX = 10.0  # rad/s^2
#: The axis servo supplied for motors and bare joints: stiff enough to reach the torque limit
#: at this position error (the bundled arm's servos do at 0.15-0.24 rad), and at least this
#: bandwidth on the joint's inertia at home (its joint 1: ~29 rad/s), critically damped.
SERVO_SATURATION_ERROR_RAD = 0.15
SERVO_BANDWIDTH_RAD_S = 30.0

_TOML_KEYS = {"tau_max": "N m", "dq_max": "rad/s", "ddq_max": "rad/s^2"}


@dataclass
class RobotConfig:
    """What a user states beside a robot file (``.robot.toml``) or on the command line.

    Attributes:
        frames: Role -> name in the file, for the roles that were named (``camera`` may be
            None: no camera).
        frame_origin: Role -> where its name came from (``--tcp``, ``.robot.toml [frames]``).
        limits: ``tau_max``/``dq_max``/``ddq_max`` -> one number or one per joint.
        home: Start pose, rad, one per arm joint, or None.
        sidecar: The ``.robot.toml`` read, if any.
    """

    frames: dict[str, str | None] = field(default_factory=dict)
    frame_origin: dict[str, str] = field(default_factory=dict)
    limits: dict[str, float | list[float]] = field(default_factory=dict)
    home: list[float] | None = None
    sidecar: Path | None = None


@dataclass
class FrameChoice:
    """A role's frame in the file: a site, a body (its origin) or a ``<camera>``."""

    role: str
    name: str
    kind: str  # "site", "body" or "camera"
    body: int  # MuJoCo body id it is fixed to
    pos: np.ndarray  # (3,) in that body
    quat: np.ndarray  # (4,) in that body (a camera's: OpenCV axes)
    origin: str  # where the choice came from

    def to_dict(self) -> dict[str, str]:
        return {"name": self.name, "kind": self.kind, "from": self.origin}


@dataclass
class Drive:
    """How one arm joint is driven in the simulation."""

    joint: str
    actuator: str | None  # the file's actuator, None when a servo is supplied
    form: str  # "servo", "position", "intvelocity", "velocity", "motor", "none"
    kp: float  # N m/rad
    kd: float  # N m s/rad
    how: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "joint": self.joint, "actuator": self.actuator, "form": self.form,
            "kp": self.kp, "kd": self.kd, "how": self.how,
        }  # fmt: skip


@dataclass
class ArmModel:
    """A robot file as the product sees it (see the module docstring).

    Attributes:
        path: The file; fmt: ``"mjcf"`` or ``"urdf"``; name: the model's name.
        spec: The converted ``MjSpec`` (arm actuators as axis servos; a URDF inside the
            bundled world); :meth:`compile` gives a fresh plant model from it.
        model: One compiled plant model (for reading; the Sim compiles its own).
        joint_ids, joint_names: The arm's joints in ``q`` order (root to TCP).
        continuous: Per joint, True when it has no position range.
        q_min, q_max: Position limits, rad (+-inf for continuous joints).
        tau_max, dq_max, ddq_max: Limits, N m, rad/s, rad/s^2; ``sources[key][i]`` says where
            each came from.
        q_home: Start pose, rad; home_source: where it came from; key_id: the plant's keyframe
            the Sim resets to (-1: none).
        drives: How each joint is driven.
        frames: Role -> :class:`FrameChoice` (``camera`` only when there is one).
        camera_id: The plant's eye-in-hand ``<camera>`` id, or -1.
        mass: Mass of the arm (its body tree), kg.
        notes: What was chosen or assumed, to say once.
        defaults: Which quantities are defaults (``dq_max``, ``frames.tcp``, ``home``, ...).
    """

    path: Path
    fmt: str
    name: str
    spec: Any
    model: Any
    joint_ids: list[int]
    joint_names: list[str]
    continuous: list[bool]
    q_min: np.ndarray
    q_max: np.ndarray
    tau_max: np.ndarray
    dq_max: np.ndarray
    ddq_max: np.ndarray
    sources: dict[str, list[str]]
    q_home: np.ndarray
    home_source: str
    key_id: int
    drives: list[Drive]
    frames: dict[str, FrameChoice]
    camera_id: int
    mass: float
    notes: list[str]
    defaults: list[str]

    @property
    def n(self) -> int:
        return len(self.joint_ids)

    def compile(self) -> Any:
        """A fresh plant ``MjModel`` (the Sim edits its own copy)."""
        return _compile(self.spec, self.path)

    def frame_name(self, role: str) -> str:
        """The file's name of a role's frame."""
        return self.frames[role].name

    def to_dict(self) -> dict[str, Any]:
        """Strict-JSON description (``rtask robot --format json``, ``summary.json`` ``robot``)."""

        def num(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        joints = []
        for i, name in enumerate(self.joint_names):
            joints.append(
                {
                    "name": name,
                    "continuous": self.continuous[i],
                    "q_min": num(self.q_min[i]),
                    "q_max": num(self.q_max[i]),
                    "tau_max": float(self.tau_max[i]),
                    "dq_max": float(self.dq_max[i]),
                    "ddq_max": float(self.ddq_max[i]),
                    "q_home": float(self.q_home[i]),
                    "sources": {k: v[i] for k, v in self.sources.items()},
                    "drive": self.drives[i].to_dict(),
                }
            )
        return {
            "name": self.name,
            "file": str(self.path),
            "format": self.fmt,
            "joints": joints,
            "frames": {r: f.to_dict() for r, f in self.frames.items()},
            "camera": self.frames[CAMERA].name if CAMERA in self.frames else None,
            "home_from": self.home_source,
            "mass_kg": float(self.mass),
            "defaults": list(self.defaults),
            "notes": list(self.notes),
        }


# ------------------------------------------------------------------------------- loading
def _compile(spec: Any, path: Path) -> Any:
    default_mujoco_log()  # never MUJOCO_LOG.TXT in the current folder
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            m = spec.compile()
    except ValueError as e:
        raise RobotModelError(f"{path}: MuJoCo cannot compile the model: {e}") from e
    check_model_numbers(m, path)  # a NaN quaternion segfaults mj_forward
    return m


def _load_spec(p: Path, notes: list[str]) -> tuple[Any, str]:
    import mujoco  # after reactive_dsl set MUJOCO_GL

    urdf = p.suffix.lower() == ".urdf"
    kind = "URDF" if urdf else "MJCF"
    if not urdf:
        check_model_files(p)  # includes and asset files confined to the model's folder
    default_mujoco_log()
    try:
        spec = mujoco.MjSpec.from_file(str(p))
    except ValueError as e:
        raise RobotModelError(f"{p}: not a valid {kind} file: {e}") from None
    if urdf:
        spec.compiler.fusestatic = False  # keep fixed links (a tool0 link is a frame)
        spec.compiler.discardvisual = False  # keep the world's visual-only geoms
        # Links without <inertial> are common in URDF (Pinocchio takes them massless);
        # MuJoCo needs a positive mass on every moving body: a negligible one.
        spec.compiler.boundmass = 1e-6
        spec.compiler.boundinertia = 1e-10
    _drop_missing_meshes(mujoco, spec, p, notes)
    _drop_missing_textures(spec, p, notes)
    return spec, "urdf" if urdf else "mjcf"


def _drop_missing_textures(spec: Any, p: Path, notes: list[str]) -> None:
    """Texture files that are missing (published models ship them beside the XML) are
    dropped with the materials' references to them: plain colours remain (said once)."""
    texdir = spec.compiler.texturedir or ""
    missing = set()
    for tex in list(spec.textures):
        f = tex.file or ""
        if f and not (Path(f) if os.path.isabs(f) else p.parent / texdir / f).is_file():
            missing.add(tex.name)
    if not missing:
        return
    for mat in spec.materials:
        names = list(mat.textures)
        if any(t in missing for t in names):
            mat.textures = ["" if t in missing else t for t in names]
    for tex in list(spec.textures):
        if tex.name in missing:
            spec.delete(tex)
    notes.append(f"{len(missing)} texture file(s) not found: drawn in plain colours")


def _drop_missing_meshes(mj: Any, spec: Any, p: Path, notes: list[str]) -> None:
    """Mesh geoms whose file is missing become small primitives (said once), so a model
    published without its meshes still loads; the controller needs only the inertials."""
    meshdir = spec.compiler.meshdir or spec.meshdir or ""
    missing = set()
    for mesh in list(spec.meshes):
        f = mesh.file or ""
        if f.startswith("package://"):
            f = f.split("/", 3)[-1]
        full = Path(f) if os.path.isabs(f) else p.parent / meshdir / f
        if not full.is_file():
            missing.add(mesh.name)
    if not missing:
        return
    n = 0
    for g in list(spec.geoms):
        if g.type == mj.mjtGeom.mjGEOM_MESH and g.meshname in missing:
            g.type = mj.mjtGeom.mjGEOM_SPHERE
            g.meshname = ""
            g.size = np.array([0.02, 0.0, 0.0])
            g.contype, g.conaffinity = 0, 0  # no collision from a stand-in
            g.mass = 0.0  # the body's <inertial> (if any) is the mass
            n += 1
    for mesh in list(spec.meshes):
        if mesh.name in missing:
            spec.delete(mesh)
    notes.append(
        f"{len(missing)} mesh file(s) not found: {n} mesh geoms drawn as small spheres "
        "without collision (the controller uses the inertials only)"
    )


# ------------------------------------------------------------------------------- describe
def describe(path: str | os.PathLike[str], config: RobotConfig | None = None) -> ArmModel:
    """Read a robot file as published (see the module docstring).

    Raises:
        RobotModelError: Unreadable file; a missing or unnamed frame; a floating base; a ball
            or free joint on the arm; an actuator form that cannot be driven; a joint without
            any torque limit (the message names the ``.robot.toml`` key to add); a bad
            ``[limits]`` or ``home`` length.
    """
    import mujoco

    cfg = config or RobotConfig()
    p = Path(path)
    if not p.is_file():
        raise RobotModelError(f"{p}: robot file not found")
    notes: list[str] = []
    defaults: list[str] = []
    spec, fmt = _load_spec(p, notes)
    m0 = _compile(spec, p)
    if fmt == "urdf":  # the world around the arm: floor, table, the bundled objects, camera
        spec = _urdf_world(mujoco, spec, p)
        m0 = _compile(spec, p)
        notes.append("a URDF is simulated in the bundled world (floor, table, objects)")
    d0 = mujoco.MjData(m0)
    key_id, home_key = _home_key(mujoco, m0)
    if key_id >= 0:
        mujoco.mj_resetDataKeyframe(m0, d0, key_id)
    mujoco.mj_forward(m0, d0)
    view = _View(mujoco, m0, p)

    frames = _choose_frames(view, cfg, notes, defaults)
    tcp_body = frames[TCP].body
    root = view.root_of(tcp_body)
    _check_base(view, root)
    joints = view.chain_joints(tcp_body)
    n = len(joints)
    names = [view.joint_name(j) for j in joints]
    for role, f in frames.items():
        if f.body == 0 or view.root_of(f.body) != root:
            raise RobotModelError(
                f"{p}: the {role} frame '{f.name}' is not on the arm that carries the tcp"
            )

    for j in joints:
        lo, hi = (float(v) for v in m0.jnt_range[j])
        finite = math.isfinite(lo) and math.isfinite(hi)  # MuJoCo unlimits a NaN range
        if not finite or (m0.jnt_limited[j] and not lo < hi):
            raise RobotModelError(
                f"{p}: joint '{view.joint_name(j)}' has range=\"{lo:g} {hi:g}\"; a joint's "
                "range is two finite numbers, lower < upper (rad or m)"
            )
    continuous = [not bool(m0.jnt_limited[j]) for j in joints]
    q_min = np.array([-math.inf if c else float(m0.jnt_range[j, 0]) for j, c in
                      zip(joints, continuous, strict=True)])  # fmt: skip
    q_max = np.array([math.inf if c else float(m0.jnt_range[j, 1]) for j, c in
                      zip(joints, continuous, strict=True)])  # fmt: skip
    if any(continuous):
        notes.append(
            "continuous joints (no range): "
            + ", ".join(nm for nm, c in zip(names, continuous, strict=True) if c)
        )

    toml = {k: _per_joint(cfg, k, n, p) for k in _TOML_KEYS}
    sources: dict[str, list[str]] = {"tau_max": [], "dq_max": [], "ddq_max": [], "q": []}
    for c in continuous:
        sources["q"].append("none (continuous)" if c else "joint range")

    # Actuators: what the file has on each arm joint, and the servo it becomes.
    M = np.zeros((m0.nv, m0.nv))
    mujoco.mj_fullM(m0, d0, M)
    tau_max = np.zeros(n)
    drives: list[Drive] = []
    acts: list[int | None] = []
    for i, j in enumerate(joints):
        inertia = float(M[m0.jnt_dofadr[j], m0.jnt_dofadr[j]])
        a = view.actuator_of(j)
        t, src = view.torque_limit(j, a)
        if t is None and toml["tau_max"] is not None:
            t, src = toml["tau_max"][i], ".robot.toml [limits] tau_max"
        elif t is not None and toml["tau_max"] is not None:
            notes.append(f"joint '{names[i]}': the file's torque limit ({src}) is used, "
                         "not [limits] tau_max")  # fmt: skip
        if t is None:
            raise RobotModelError(
                f"{p}: joint '{names[i]}' has no torque limit (no actuator forcerange, joint "
                "actuatorfrcrange or motor ctrlrange): add `tau_max = [...]` (N m, one number "
                f"or one per joint) under [limits] in {_sidecar_name(p)}"
            )
        if not (math.isfinite(t) and t > 0):
            raise RobotModelError(
                f"{p}: joint '{names[i]}' has a torque limit of {t:g} N m ({src}); it must be "
                "positive and finite"
            )
        tau_max[i] = t
        sources["tau_max"].append(src)
        acts.append(a)
        drives.append(view.drive(j, a, inertia, t))

    dq_file = _custom(mujoco, m0, "dq_max", n, p)
    ddq_file = _custom(mujoco, m0, "ddq_max", n, p)
    urdf_vel = _urdf_velocities(p) if fmt == "urdf" else {}
    dq_max, ddq_max = np.zeros(n), np.zeros(n)
    for i, nm in enumerate(names):
        if dq_file is not None:
            dq_max[i], s = dq_file[i], "custom numeric dq_max"
        elif urdf_vel.get(nm, 0.0) > 0:
            dq_max[i], s = urdf_vel[nm], "URDF <limit velocity>"
        elif toml["dq_max"] is not None:
            dq_max[i], s = toml["dq_max"][i], ".robot.toml [limits] dq_max"
        else:
            dq_max[i], s = DEFAULT_DQ_MAX, f"default {DEFAULT_DQ_MAX:g} rad/s"
        sources["dq_max"].append(s)
        if ddq_file is not None:
            ddq_max[i], s = ddq_file[i], "custom numeric ddq_max"
        elif toml["ddq_max"] is not None:
            ddq_max[i], s = toml["ddq_max"][i], ".robot.toml [limits] ddq_max"
        else:
            ddq_max[i], s = DEFAULT_DDQ_MAX, f"default {DEFAULT_DDQ_MAX:g} rad/s^2"
        sources["ddq_max"].append(s)
    for key in ("dq_max", "ddq_max"):
        if any(s.startswith("default") for s in sources[key]):
            defaults.append(key)
        vals = dq_max if key == "dq_max" else ddq_max
        if not np.all((vals > 0) & np.isfinite(vals)):
            raise RobotModelError(f"{p}: {key} must be > 0 and finite, got {vals.tolist()}")

    # Start pose.
    qadr = [int(m0.jnt_qposadr[j]) for j in joints]
    if key_id >= 0:
        q_home = d0.qpos[qadr].copy()
        home_source = f"keyframe '{home_key}'"
        if cfg.home is not None:
            notes.append(f"`home` of .robot.toml is not used: the file has keyframe '{home_key}'")
    elif cfg.home is not None:
        q_home = np.asarray(_vector(cfg.home, n, "home", p), dtype=float)
        home_source = ".robot.toml home"
    else:
        q_home = np.clip(np.zeros(n), q_min, q_max)
        home_source = "default: zero clipped into the joint ranges"
        defaults.append("home")
    lo, hi = np.where(np.isfinite(q_min), q_min, -np.inf), q_max
    if np.any(q_home < lo - 1e-9) or np.any(q_home > hi + 1e-9):
        bad = [nm for nm, q, a, b in zip(names, q_home, lo, hi, strict=True) if not a <= q <= b]
        raise RobotModelError(f"{p}: the start pose ({home_source}) is outside the range of "
                              f"joints {bad}")  # fmt: skip

    mass = float(sum(m0.body_mass[b] for b in view.subtree(root)))
    _convert_actuators(mujoco, spec, acts, drives, tau_max, names)
    if (
        CAMERA in frames
        and frames[CAMERA].kind != "camera"
        and frames[CAMERA].name not in view.cams
    ):
        _add_camera(mujoco, spec, view, frames[CAMERA])
        notes.append(f"camera: a 320 x 240, 60 deg <camera> added at {frames[CAMERA].kind} "
                     f"'{frames[CAMERA].name}' (z = optical axis)")  # fmt: skip
    model = _compile(spec, p)
    cam_id = -1
    if CAMERA in frames and frames[CAMERA].kind == "camera":
        cam_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, frames[CAMERA].name)
    return ArmModel(
        path=p, fmt=fmt, name=spec.modelname or p.stem,
        spec=spec, model=model, joint_ids=joints, joint_names=names, continuous=continuous,
        q_min=q_min, q_max=q_max, tau_max=tau_max, dq_max=dq_max, ddq_max=ddq_max,
        sources=sources, q_home=q_home, home_source=home_source, key_id=key_id,
        drives=drives, frames=frames, camera_id=cam_id, mass=mass, notes=notes,
        defaults=defaults,
    )  # fmt: skip


def _sidecar_name(p: Path) -> str:
    return f"{p.stem}.robot.toml"


def _home_key(mj: Any, m: Any) -> tuple[int, str]:
    """The keyframe named ``home``, else the first one, else (-1, "")."""
    k = mj.mj_name2id(m, mj.mjtObj.mjOBJ_KEY, "home")
    if k < 0 and m.nkey > 0:
        k = 0
    if k < 0:
        return -1, ""
    return k, mj.mj_id2name(m, mj.mjtObj.mjOBJ_KEY, k) or f"#{k}"


def _vector(v: float | list[float], n: int, key: str, p: Path) -> list[float]:
    vals = [float(v)] * n if isinstance(v, int | float) else [float(x) for x in v]
    if len(vals) != n:
        raise RobotModelError(
            f"{_sidecar_name(p)}: `{key}` has {len(vals)} values, the arm has {n} joints"
        )
    if not all(math.isfinite(x) for x in vals):
        raise RobotModelError(f"{_sidecar_name(p)}: `{key}` must be finite numbers")
    return vals


def _per_joint(cfg: RobotConfig, key: str, n: int, p: Path) -> list[float] | None:
    v = cfg.limits.get(key)
    if v is None:
        return None
    vals = _vector(v, n, f"[limits] {key}", p)
    if not all(x > 0 for x in vals):
        raise RobotModelError(f"{_sidecar_name(p)}: `[limits] {key}` must be > 0 "
                              f"({_TOML_KEYS[key]})")  # fmt: skip
    return vals


def _custom(mj: Any, m: Any, key: str, n: int, p: Path) -> np.ndarray | None:
    """A per-joint vector from ``<custom><numeric name=key>``, or None."""
    i = mj.mj_name2id(m, mj.mjtObj.mjOBJ_NUMERIC, key)
    if i < 0:
        return None
    adr, size = int(m.numeric_adr[i]), int(m.numeric_size[i])
    if size != n:
        raise RobotModelError(f"{p}: custom numeric '{key}' has {size} values, the arm has {n} "
                              "joints")  # fmt: skip
    return m.numeric_data[adr : adr + size].astype(float)


def _urdf_velocities(p: Path) -> dict[str, float]:
    out: dict[str, float] = {}
    try:
        root = ET.parse(p).getroot()
    except ET.ParseError:
        return out
    for j in root.iter("joint"):
        lim = j.find("limit")
        if lim is not None and lim.get("velocity"):
            try:
                out[j.get("name", "")] = float(lim.get("velocity", "0"))
            except ValueError:
                continue
    return out


class _View:
    """Name lookups and tree walks on a compiled model."""

    def __init__(self, mj: Any, m: Any, p: Path) -> None:
        self.mj, self.m, self.p = mj, m, p
        O = mj.mjtObj
        self.sites = {mj.mj_id2name(m, O.mjOBJ_SITE, i): i for i in range(m.nsite)}
        self.bodies = {mj.mj_id2name(m, O.mjOBJ_BODY, i): i for i in range(m.nbody)}
        self.cams = {mj.mj_id2name(m, O.mjOBJ_CAMERA, i): i for i in range(m.ncam)}
        self.children: dict[int, list[int]] = {}
        for b in range(1, m.nbody):
            self.children.setdefault(int(m.body_parentid[b]), []).append(b)

    def joint_name(self, j: int) -> str:
        return self.mj.mj_id2name(self.m, self.mj.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"

    def body_name(self, b: int) -> str:
        return self.mj.mj_id2name(self.m, self.mj.mjtObj.mjOBJ_BODY, b) or ""

    def root_of(self, b: int) -> int:
        m = self.m
        while b != 0 and m.body_parentid[b] != 0:
            b = int(m.body_parentid[b])
        return b

    def subtree(self, b: int) -> list[int]:
        out, todo = [], [b]
        while todo:
            x = todo.pop()
            out.append(x)
            todo += self.children.get(x, [])
        return out

    def hinges(self, b: int) -> int:
        """Hinge joints in body ``b``'s subtree."""
        m, H = self.m, self.mj.mjtJoint.mjJNT_HINGE
        return sum(
            1
            for x in self.subtree(b)
            for j in range(m.body_jntadr[x], m.body_jntadr[x] + m.body_jntnum[x])
            if m.jnt_type[j] == H
        )

    def own_hinges(self, b: int) -> int:
        m, H = self.m, self.mj.mjtJoint.mjJNT_HINGE
        return sum(
            1
            for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b])
            if m.jnt_type[j] == H
        )

    def arm_root(self) -> int:
        """The top-level body tree with the most hinge joints (a scene's first body may be a
        table or an object)."""
        tops = self.children.get(0, [])
        best = max(tops, key=self.hinges, default=0)
        if best == 0 or self.hinges(best) == 0:
            raise RobotModelError(f"{self.p}: no body tree with hinge joints (no arm)")
        return best

    def chain_bodies(self, root: int) -> list[int]:
        """Bodies from ``root`` down the branch with the most hinge joints, to the last body
        with a hinge, then on through bodies rigidly attached as the only child (a flange)."""
        chain, b = [root], root
        while True:
            kids = [c for c in self.children.get(b, []) if self.hinges(c) > 0]
            if not kids:
                break
            b = max(kids, key=self.hinges)
            chain.append(b)
        while True:  # rigid single children (flange, hand) belong to the last link
            kids = self.children.get(b, [])
            if len(kids) != 1 or self.m.body_jntnum[kids[0]] != 0:
                break
            b = kids[0]
            chain.append(b)
        return chain

    def chain_joints(self, tcp_body: int) -> list[int]:
        m, mj, p = self.m, self.mj, self.p
        bodies: list[int] = []
        b = tcp_body
        while b != 0:
            bodies.append(b)
            b = int(m.body_parentid[b])
        bodies.reverse()
        arm: list[int] = []
        for b in bodies:
            for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b]):
                jt = int(m.jnt_type[j])
                if jt in (mj.mjtJoint.mjJNT_HINGE, mj.mjtJoint.mjJNT_SLIDE):
                    arm.append(j)
                elif jt == mj.mjtJoint.mjJNT_BALL:
                    raise RobotModelError(
                        f"{p}: joint '{self.joint_name(j)}' on the arm chain is a ball joint; "
                        "only hinge and slide joints can be controlled"
                    )
        if not arm:
            raise RobotModelError(f"{p}: no hinge or slide joint between the base and the tcp")
        return arm

    def find(self, role: str, name: str) -> FrameChoice | None:
        m, mj = self.m, self.mj
        if name in self.sites:
            i = self.sites[name]
            return FrameChoice(role, name, "site", int(m.site_bodyid[i]), m.site_pos[i].copy(),
                               m.site_quat[i].copy(), "")  # fmt: skip
        if name in self.bodies and name not in ("", "world"):
            return FrameChoice(role, name, "body", self.bodies[name], np.zeros(3),
                               np.array([1.0, 0.0, 0.0, 0.0]), "")  # fmt: skip
        if role == CAMERA and name in self.cams:
            i = self.cams[name]
            # A MuJoCo camera looks along -z with y up; OpenCV's frame is it turned by pi about x.
            q = np.zeros(4)
            mj.mju_mulQuat(q, m.cam_quat[i], np.array([0.0, 1.0, 0.0, 0.0]))
            return FrameChoice(role, name, "camera", int(m.cam_bodyid[i]), m.cam_pos[i].copy(),
                               q, "")  # fmt: skip
        return None

    def missing(self, role: str, name: str) -> RobotModelError:
        kinds = "site, body or camera" if role == CAMERA else "site or body"
        shown = ", ".join(sorted(k for k in list(self.sites) + list(self.bodies) if k)[:20])
        return RobotModelError(
            f"{self.p}: no {kinds} named '{name}' for the {role} frame (available: "
            f"{shown or 'none'})"
        )

    def actuator_of(self, j: int) -> int | None:
        """The one actuator with joint ``j`` as its transmission, or None."""
        m, mj = self.m, self.mj
        mine = [a for a in range(m.nu) if m.actuator_trntype[a] == mj.mjtTrn.mjTRN_JOINT
                and m.actuator_trnid[a, 0] == j]  # fmt: skip
        if len(mine) > 1:
            shown = ", ".join(self._act_name(a) for a in mine)
            raise RobotModelError(f"{self.p}: joint '{self.joint_name(j)}' has {len(mine)} "
                                  f"actuators ({shown}); keep one per arm joint")  # fmt: skip
        return mine[0] if mine else None

    def drive(self, j: int, a: int | None, inertia: float, tau_max: float) -> Drive:
        """How joint ``j`` (its actuator ``a``) is driven: the axis servo it becomes."""
        m, mj = self.m, self.mj
        jn = self.joint_name(j)
        inertia = max(inertia, 1e-6)
        kp_sup = max(inertia * SERVO_BANDWIDTH_RAD_S**2, tau_max / SERVO_SATURATION_ERROR_RAD)
        kd_sup = 2.0 * math.sqrt(kp_sup * inertia)
        supplied = (f"Kp {kp_sup:.4g} N m/rad (tau_max at {SERVO_SATURATION_ERROR_RAD:g} rad), "
                    f"Kd {kd_sup:.4g} N m s/rad (critically damped)")  # fmt: skip
        if a is None:
            return Drive(jn, None, "none", kp_sup, kd_sup, f"no actuator: axis servo {supplied}")
        an = self._act_name(a)
        g = float(m.actuator_gear[a, 0])
        gain = float(m.actuator_gainprm[a, 0])
        b1, b2 = float(m.actuator_biasprm[a, 1]), float(m.actuator_biasprm[a, 2])
        fixed = m.actuator_gaintype[a] == mj.mjtGain.mjGAIN_FIXED
        affine = m.actuator_biastype[a] == mj.mjtBias.mjBIAS_AFFINE
        none_bias = m.actuator_biastype[a] == mj.mjtBias.mjBIAS_NONE
        dyn = int(m.actuator_dyntype[a])
        Dy = mj.mjtDyn
        g2 = g * g
        if fixed and affine and dyn == Dy.mjDYN_NONE and m.actuator_biasprm[a, 0] == 0.0:
            if gain == 1.0 and g == 1.0 and not m.actuator_ctrllimited[a] and b1 < 0:
                how = "axis servo as written (ctrl = tau_ff + Kp q_ref + Kd dq_ref)"
                return Drive(jn, an, "servo", -b1, -b2, how)
            if gain > 0 and abs(b1 + gain) <= 1e-9 * gain:
                kp, kd = g2 * gain, max(0.0, -g2 * b2)
                how = f"position servo Kp {kp:g}, Kd {kd:g}, plus the feed-forward torque"
                return Drive(jn, an, "position", kp, kd, how)
            if gain > 0 and b1 == 0.0 and abs(b2 + gain) <= 1e-9 * gain:
                kd = g2 * gain
                kp = kd * kd / (4.0 * inertia)
                how = (f"velocity servo Kd {kd:g}, position gain Kp {kp:.4g} (critically "
                       "damped) added, plus the feed-forward torque")  # fmt: skip
                return Drive(jn, an, "velocity", kp, kd, how)
        if fixed and affine and dyn == Dy.mjDYN_INTEGRATOR and gain > 0:
            kp, kd = g2 * gain, max(0.0, -g2 * b2)
            how = (f"integrated-velocity servo run as a position servo Kp {kp:g}, Kd {kd:g}, "
                   "plus the feed-forward torque")  # fmt: skip
            return Drive(jn, an, "intvelocity", kp, kd, how)
        if fixed and none_bias and dyn == Dy.mjDYN_NONE and gain != 0:
            return Drive(jn, an, "motor", kp_sup, kd_sup, f"torque motor: axis servo {supplied}")
        raise RobotModelError(
            f"{self.p}: actuator '{an}' on joint '{jn}' is neither a position, velocity nor "
            "torque (motor) actuator; rtask cannot drive it"
        )

    def _act_name(self, a: int) -> str:
        return self.mj.mj_id2name(self.m, self.mj.mjtObj.mjOBJ_ACTUATOR, a) or f"#{a}"

    def torque_limit(self, j: int, a: int | None) -> tuple[float | None, str]:
        m, mj = self.m, self.mj
        if a is not None:
            g = abs(float(m.actuator_gear[a, 0]))
            if m.actuator_forcelimited[a]:
                return g * float(np.min(np.abs(m.actuator_forcerange[a]))), (
                    f"forcerange of actuator '{self._act_name(a)}'"
                )
        if m.jnt_actfrclimited[j]:
            return float(np.min(np.abs(m.jnt_actfrcrange[j]))), (
                f"actuatorfrcrange of joint '{self.joint_name(j)}'"
            )
        if (
            a is not None
            and m.actuator_biastype[a] == mj.mjtBias.mjBIAS_NONE
            and m.actuator_ctrllimited[a]
        ):
            g = abs(float(m.actuator_gear[a, 0])) * abs(float(m.actuator_gainprm[a, 0]))
            return g * float(np.min(np.abs(m.actuator_ctrlrange[a]))), (
                f"ctrlrange x gear of motor '{self._act_name(a)}'"
            )
        return None, ""


def _choose_frames(
    view: _View, cfg: RobotConfig, notes: list[str], defaults: list[str]
) -> dict[str, FrameChoice]:
    frames: dict[str, FrameChoice] = {}
    chain: list[int] | None = None

    def the_chain() -> list[int]:
        nonlocal chain
        if chain is None:
            chain = view.chain_bodies(view.arm_root())
        return chain

    for role in ROLES:
        if role in cfg.frames:
            name = cfg.frames[role]
            if name is None:  # explicitly no camera
                continue
            f = view.find(role, name)
            if f is None:
                if role == CAMERA and name == CAMERA and cfg.frame_origin.get(role) is None:
                    continue
                raise view.missing(role, name)
            f.origin = cfg.frame_origin.get(role, f"named '{name}'")
            frames[role] = f
            continue
        f = view.find(role, role)  # a site/body named like the role
        if f is not None:
            f.origin = f"the file's {f.kind} '{role}'"
            frames[role] = f
            continue
        if role == CAMERA:
            continue
        if role == TCP:
            root = view.arm_root()
            subtree = set(view.subtree(root))
            for s in FLANGE_SITES:
                if s in view.sites and int(view.m.site_bodyid[view.sites[s]]) in subtree:
                    f = view.find(role, s)
                    break
            if f is None:
                f = view.find(role, view.body_name(the_chain()[-1]))
            if f is None:
                raise RobotModelError(f"{view.p}: the last body of the arm has no name; name "
                                      "the tcp frame with [frames] tcp = \"...\"")  # fmt: skip
            f.origin = f"default ({'flange site' if f.kind == 'site' else 'last body of the arm'})"
        else:  # elbow: the body of the middle joint of the chain root -> tcp
            bodies = _joint_bodies(view, frames[TCP].body)
            b = bodies[(len(bodies) - 1) // 2] if bodies else frames[TCP].body
            f = view.find(role, view.body_name(b))
            if f is None:
                raise RobotModelError(f"{view.p}: the middle body of the arm has no name; name "
                                      "the elbow frame with [frames] elbow = \"...\"")  # fmt: skip
            f.origin = "default (body of the middle joint)"
        frames[role] = f
        defaults.append(f"frames.{role}")
        notes.append(f"{role} frame: {f.kind} '{f.name}' ({f.origin})")
    return frames


def _joint_bodies(view: _View, tcp_body: int) -> list[int]:
    """Bodies on the path root -> ``tcp_body`` that carry a hinge or slide joint."""
    m = view.m
    out, b = [], tcp_body
    while b != 0:
        if m.body_jntnum[b] > 0 and any(
            int(m.jnt_type[j]) in (view.mj.mjtJoint.mjJNT_HINGE, view.mj.mjtJoint.mjJNT_SLIDE)
            for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b])
        ):
            out.append(b)
        b = int(m.body_parentid[b])
    return out[::-1]


def _check_base(view: _View, root: int) -> None:
    m, mj = view.m, view.mj
    for b in view.subtree(root):
        for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b]):
            if m.jnt_type[j] == mj.mjtJoint.mjJNT_FREE:
                where = "base" if b == root else f"body '{view.body_name(b)}'"
                raise RobotModelError(
                    f"{view.p}: the arm's {where} has a free joint ('{view.joint_name(j)}'): "
                    "a floating base cannot be driven by rtask; fix the base to the world "
                    "(remove the <freejoint>)"
                )


# ------------------------------------------------------------------------------- convert
def _convert_actuators(
    mj: Any,
    spec: Any,
    acts: list[int | None],
    drives: list[Drive],
    tau_max: np.ndarray,
    names: list[str],
) -> None:
    """Rewrite (or add) each arm joint's actuator as the axis servo, in the spec (in memory)."""
    spec_acts = list(spec.actuators)
    dropped_act = False
    for a, drv, t, jn in zip(acts, drives, tau_max, names, strict=True):
        if drv.form == "servo":
            continue  # already the servo (the bundled arm): untouched
        if a is None:
            act = spec.add_actuator()
            act.name = f"{jn}_servo"
            act.trntype = mj.mjtTrn.mjTRN_JOINT
            act.target = jn
        else:
            act = spec_acts[a]
        if act.dyntype != mj.mjtDyn.mjDYN_NONE:
            dropped_act = True
        act.dyntype = mj.mjtDyn.mjDYN_NONE
        act.gaintype = mj.mjtGain.mjGAIN_FIXED
        act.biastype = mj.mjtBias.mjBIAS_AFFINE
        gp, bp = np.zeros(10), np.zeros(10)
        gp[0] = 1.0
        bp[1], bp[2] = -drv.kp, -drv.kd
        act.gainprm, act.biasprm = gp, bp
        act.dynprm = np.zeros(10)
        act.gear = np.array([1.0, 0, 0, 0, 0, 0])
        act.ctrllimited = mj.mjtLimited.mjLIMITED_FALSE
        act.actlimited = mj.mjtLimited.mjLIMITED_FALSE
        act.forcelimited = mj.mjtLimited.mjLIMITED_TRUE
        act.forcerange = np.array([-float(t), float(t)])
    nu = len(list(spec.actuators))
    for key in spec.keys:  # keyframes written for the file's controls and activations
        if len(key.ctrl) and len(key.ctrl) != nu:
            key.ctrl = np.zeros(0)
        if dropped_act and len(key.act):
            key.act = np.zeros(0)


def _add_camera(mj: Any, spec: Any, view: _View, f: FrameChoice) -> None:
    """A ``<camera>`` at a site/body frame whose z is the optical axis (OpenCV axes), so the
    eye-in-hand camera can render: the MuJoCo camera is that frame turned by pi about x."""
    body = spec.body(view.body_name(f.body)) if f.body else spec.worldbody
    q = np.zeros(4)
    mj.mju_mulQuat(q, f.quat, np.array([0.0, 1.0, 0.0, 0.0]))
    cam = body.add_camera()
    cam.name = f.name
    cam.pos = f.pos
    cam.quat = q
    cam.fovy = 60.0
    cam.resolution = np.array([320.0, 240.0])


_GEOM_ATTRS = ("name", "type", "pos", "quat", "size", "material", "rgba", "contype",
               "conaffinity", "friction", "condim", "mass", "group")  # fmt: skip


def _copy(src: Any, dst: Any, attrs: tuple[str, ...]) -> None:
    for a in attrs:
        setattr(dst, a, getattr(src, a))


def _urdf_world(mj: Any, robot: Any, p: Path) -> Any:
    """The URDF arm inside the bundled world of ``world.xml`` (floor, table, objects, video
    camera, light), its root moved to where the bundled arm's base stands, (0, 0.4, 0)."""
    world = mj.MjSpec.from_file(str(WORLD_PATH))
    tops = list(robot.worldbody.bodies)
    if not tops:
        raise RobotModelError(f"{p}: the URDF has no links below its root")
    for b in tops:
        b.pos = np.asarray(b.pos) + np.array([0.0, 0.4, 0.0])
    robot.option.timestep = world.option.timestep
    robot.option.integrator = world.option.integrator
    robot.option.cone = world.option.cone
    robot.option.impratio = world.option.impratio
    robot.visual.global_.offwidth = world.visual.global_.offwidth
    robot.visual.global_.offheight = world.visual.global_.offheight
    for t in world.textures:
        _copy(t, robot.add_texture(), ("name", "type", "builtin", "rgb1", "rgb2", "width",
                                        "height"))  # fmt: skip
    for mat in world.materials:
        _copy(mat, robot.add_material(), ("name", "rgba", "specular", "shininess", "texrepeat",
                                          "textures"))  # fmt: skip
    for t in world.texts:
        _copy(t, robot.add_text(), ("name", "data"))
    for lt in world.worldbody.lights:
        _copy(lt, robot.worldbody.add_light(), ("name", "pos", "dir", "diffuse", "specular"))
    for g in world.worldbody.geoms:
        _copy(g, robot.worldbody.add_geom(), _GEOM_ATTRS)
    for c in world.worldbody.cameras:
        _copy(c, robot.worldbody.add_camera(), ("name", "pos", "quat", "fovy"))
    for b in world.worldbody.bodies:  # the objects: free bodies with their geoms
        nb = robot.worldbody.add_body()
        _copy(b, nb, ("name", "pos", "quat"))
        for j in b.joints:
            _copy(j, nb.add_joint(), ("name", "type"))
        for g in b.geoms:
            _copy(g, nb.add_geom(), _GEOM_ATTRS)
    return robot
