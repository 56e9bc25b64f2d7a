"""The MuJoCo world the controller drives: 1 kHz physics under a 250 Hz controller.

Each control period (``dt = 4 ms``) :meth:`Sim.step` runs 4 physics substeps of 1 ms. Every
arm joint has an axis servo as on a real torque-controlled arm::

    tau = sat(tau_ff + Kp (q_ref(t) - q) + Kd (dq_ref - dq), +-tau_max)
    q_ref(t) = q_ref - dq_ref (t_k + dt - t),   t_k <= t < t_k + dt

i.e. ``q_ref`` is the set-point for the end of the period (the controller's ``q_{k+1}`` of
eq. (1)) and the servo walks up to it along the velocity reference inside the period (it
interpolates between 250 Hz set-points); ``dq_ref`` and ``tau_ff`` are held. (Advancing from
``q_ref`` instead would lead the arm by a whole period, i.e. add ``Kp dt q̇`` of
velocity-positive feedback: measured, it made joints run past their velocity limits.) MuJoCo
evaluates the law itself, at 1 kHz, inside its implicit integrator: the scene's arm actuators
are ``general`` with ``biastype="affine"``, ``biasprm = 0 -Kp -Kd`` and ``forcerange =
+-tau_max``, so ``ctrl = tau_ff + Kp q_ref(t) + Kd dq_ref``.

What :meth:`Sim.step` returns, :class:`Measured`, is what a real arm reports: joint encoders,
joint velocities, motor torques (the servo's actuator force after saturation) and the gripper
opening, read from the scene's sensors (with optional seeded Gaussian noise on ``q``/``dq``),
never MuJoCo's contact or constraint forces. The ground-truth accessors (:meth:`Sim.
site_position`, :meth:`Sim.camera_pose`, ...) are for summaries and plots, not for the
controller.

The eye-in-hand camera is rendered offscreen (``MUJOCO_GL=egl``, set by the package) at
``camera_rate_hz`` and each image is delivered ``camera_latency_s`` after its capture
(:meth:`Sim.camera_frame`). See ``docs/robot.md``.
"""

from __future__ import annotations

import math
import os
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from reactive_dsl.errors import RenderError, RobotModelError, ScenarioError, TaskRuntimeError
from reactive_dsl.robot.bundled import SCENE_PATH
from reactive_dsl.sim.scenario import Scenario

FloatArray = NDArray[np.float64]

#: Control period, s (250 Hz).
CONTROL_DT = 0.004
#: Physics time step, s (1 kHz); the scene's ``<option timestep>`` is set to it.
PHYSICS_DT = 0.001
#: Name of the eye-in-hand camera (a ``<camera>``; a ``<site>`` of the same name gives its
#: OpenCV-convention pose).
EYE_CAMERA = "camera"
#: Name of the fixed camera for videos.
EXTERNAL_CAMERA = "external"
#: Name of the gripper's actuator (a position actuator on one finger).
GRIPPER_ACTUATOR = "gripper"
#: MJCF ``<custom><text>`` naming the scene's designated target object.
DESIGNATED_OBJECT_TEXT = "designated_object"
#: How far above its resting height an object must be to count as lifted, m.
LIFT_HEIGHT_M = 0.01

_EPS_T = 1e-9
_RENDER_HINT = (
    "offscreen rendering needs EGL (MUJOCO_GL=egl, set by reactive_dsl); run with "
    "`--perception truth` to use the projected ground truth instead of camera images"
)


@dataclass
class Measured:
    """What the robot measures at time ``t`` (the arm's sensors only).

    The arrays are preallocated and **overwritten by the next** :meth:`Sim.step` or
    :meth:`Sim.reset`; use :meth:`copy` to keep one.

    Attributes:
        t: Time, s.
        q: Joint positions, shape ``(n,)``, rad (encoders, plus noise if configured).
        dq: Joint velocities, shape ``(n,)``, rad/s (plus noise if configured).
        tau: Motor torques actually applied, shape ``(n,)``, N m: the servo's output after
            saturation, during the last physics substep. Never contact forces.
        gripper: Gripper opening (distance between the fingers), m.
    """

    t: float
    q: FloatArray
    dq: FloatArray
    tau: FloatArray
    gripper: float

    def copy(self) -> Measured:
        """An independent copy (the arrays of the one :meth:`Sim.step` returns are reused)."""
        return Measured(self.t, self.q.copy(), self.dq.copy(), self.tau.copy(), self.gripper)


@dataclass(frozen=True)
class CameraFrame:
    """One eye-in-hand image, delivered ``latency`` after it was taken.

    Attributes:
        t_capture: Time the image was taken, s.
        t_available: Time it was delivered (the first control cycle at or after
            ``t_capture + camera_latency_s``), s.
        image: RGB image, shape ``(H, W, 3)``, uint8 (row 0 at the top).
        cam_pos: Camera origin in the world at capture time, shape ``(3,)``, m.
        cam_rot: World-from-camera rotation at capture time, OpenCV axes (x right, y down,
            z forward), shape ``(3, 3)``.
    """

    t_capture: float
    t_available: float
    image: NDArray[np.uint8]
    cam_pos: FloatArray
    cam_rot: FloatArray


def _gl_backend() -> str:
    """The OpenGL backend MuJoCo picked when it was imported: ``egl``, ``glfw``, ``osmesa``..."""
    try:
        from mujoco.rendering.classic import gl_context
    except ImportError:  # older mujoco layouts
        try:
            from mujoco import gl_context  # type: ignore[no-redef]
        except ImportError:
            return "unknown"
    cls = getattr(gl_context, "GLContext", None)
    return getattr(cls, "__module__", "none").rsplit(".", 1)[-1] if cls else "none"


def _as_slice(idx: NDArray[np.int_]) -> slice | NDArray[np.int_]:
    """A slice for contiguous indices (a view, no gather), else the indices themselves."""
    if idx.size and np.all(np.diff(idx) == 1):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx


class _Pushes:
    """A scenario's pushes as flat arrays, evaluated at physics-substep times."""

    def __init__(self, scenario: Scenario | None, body_id: dict[str, int]) -> None:
        pushes = scenario.push if scenario is not None else ()
        self.n = len(pushes)
        self.start = [p.start_s for p in pushes]
        self.stop = [p.start_s + p.duration_s for p in pushes]
        self.ramp = [p.ramp_s for p in pushes]
        self.body = [body_id[p.body] for p in pushes]
        self.force = np.array([p.force_N for p in pushes], dtype=np.float64).reshape(-1, 3)
        self.bodies = sorted(set(self.body))
        self.t_first = min(self.start, default=math.inf)
        self.t_last = max(self.stop, default=-math.inf)

    def scale(self, i: int, t: float) -> float:
        """Trapezoid ramp factor of push ``i`` at time ``t`` (same law as :meth:`Push.scale`)."""
        s = t - self.start[i]
        dur = self.stop[i] - self.start[i]
        if s < 0.0 or s >= dur:
            return 0.0
        r = self.ramp[i]
        if r == 0.0:
            return 1.0
        return min(1.0, s / r, (dur - s) / r)

    def active(self, t: float) -> bool:
        return self.t_first <= t < self.t_last

    def apply(self, xfrc: FloatArray, t: float) -> None:
        """Write the forces at time ``t`` into ``data.xfrc_applied`` (rows of push bodies)."""
        for b in self.bodies:
            xfrc[b, :3] = 0.0
        for i in range(self.n):
            s = self.scale(i, t)
            if s > 0.0:
                xfrc[self.body[i], :3] += s * self.force[i]

    def clear(self, xfrc: FloatArray) -> None:
        for b in self.bodies:
            xfrc[b, :3] = 0.0

    def total(self, t: float, out: FloatArray) -> FloatArray:
        """Sum of all pushes' force vectors at time ``t``, N, world frame."""
        out[:] = 0.0
        for i in range(self.n):
            s = self.scale(i, t)
            if s > 0.0:
                out += s * self.force[i]
        return out


class Sim:
    """MuJoCo plant: the bundled (or a given) scene, axis servos, pushes, eye-in-hand camera.

    Args:
        scene: MJCF scene file (default: the bundled scene).
        scenario: Disturbance scenario (timed pushes), or None for none.
        seed: Seed of the measurement noise (re-seeded by every :meth:`reset`).
        camera: Render the eye-in-hand camera (needs EGL); :meth:`camera_frame` is then live.
        camera_rate_hz: Frame rate of the eye-in-hand camera, Hz.
        camera_latency_s: Delay between capture and delivery of an image, s.
        q_noise_std: Standard deviation of the Gaussian noise on measured ``q``, rad.
        dq_noise_std: Standard deviation of the Gaussian noise on measured ``dq``, rad/s.
        kp: Servo stiffness per arm joint, N m/rad (default: the scene's ``biasprm``).
        kd: Servo damping per arm joint, N m s/rad (default: the scene's ``biasprm``).
        eye_camera: Name of the eye-in-hand ``<camera>`` (and of the site with its OpenCV pose,
            if the scene has one).
        placements: Start positions (world, m) of free bodies, e.g. ``{"orange": (0.45,
            0.25, 0.04)}``, applied by every :meth:`reset` instead of the keyframe's.

    Raises:
        RobotModelError: The scene cannot be loaded or has no usable arm servos.
        ScenarioError: A push names a body the scene does not have.
        RenderError: ``camera=True`` and offscreen rendering is unavailable.

    Attributes:
        dt: Control period, s (0.004).
        physics_dt: Physics time step, s (0.001).
        substeps: Physics steps per control period (4).
        n: Number of arm joints.
        joint_names: Arm joint names, in ``q`` order.
        tau_max: Servo torque limits, N m, ``(n,)``.
        kp, kd: Servo gains, ``(n,)``.
        designated_object: Name of the scene's designated target object (``object`` in a task).
        max_push_N: Largest force magnitude the scenario applies, N.
        model, data: The MuJoCo model and data (ground truth; not for the controller).
    """

    def __init__(
        self,
        scene: str | os.PathLike[str] = SCENE_PATH,
        scenario: Scenario | None = None,
        seed: int = 0,
        camera: bool = False,
        camera_rate_hz: float = 30.0,
        camera_latency_s: float = 0.05,
        q_noise_std: float = 0.0,
        dq_noise_std: float = 0.0,
        *,
        kp: ArrayLike | None = None,
        kd: ArrayLike | None = None,
        placements: dict[str, ArrayLike] | None = None,
        eye_camera: str = EYE_CAMERA,
    ) -> None:
        import mujoco  # after reactive_dsl set MUJOCO_GL

        self._mj = mujoco
        try:
            m = mujoco.MjModel.from_xml_path(str(scene))
        except ValueError as e:
            raise RobotModelError(f"{scene}: cannot load the scene: {e}") from e
        m.opt.timestep = PHYSICS_DT
        self.model = m
        self.data = d = mujoco.MjData(m)
        self.scene_path = str(scene)
        self.dt = CONTROL_DT
        self.physics_dt = PHYSICS_DT
        self.substeps = round(CONTROL_DT / PHYSICS_DT)
        if camera_rate_hz <= 0.0 or camera_latency_s < 0.0:
            raise ValueError(
                f"bad camera timing: rate {camera_rate_hz} Hz, latency {camera_latency_s} s"
            )
        if q_noise_std < 0.0 or dq_noise_std < 0.0:
            raise ValueError("noise standard deviations must be >= 0")

        self._find_arm(m, kp, kd)
        self._find_gripper(m)
        self._find_sensors(m)
        self._names = {
            obj: {mujoco.mj_id2name(m, obj, i): i for i in range(count)}
            for obj, count in (
                (mujoco.mjtObj.mjOBJ_BODY, m.nbody),
                (mujoco.mjtObj.mjOBJ_SITE, m.nsite),
                (mujoco.mjtObj.mjOBJ_GEOM, m.ngeom),
                (mujoco.mjtObj.mjOBJ_CAMERA, m.ncam),
            )
        }
        self.designated_object = self._designated_object(m)

        bodies = self._names[mujoco.mjtObj.mjOBJ_BODY]
        self.set_scenario(scenario)
        self._placements: list[tuple[int, FloatArray]] = []
        for name, pos in (placements or {}).items():
            xyz = np.asarray(pos, dtype=float)
            if name not in bodies:
                raise ScenarioError(f"cannot place `{name}`: the scene has no such body")
            j = int(m.body_jntadr[bodies[name]])
            if j < 0 or m.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE:
                raise ScenarioError(f"cannot place `{name}`: it is not a free body")
            if xyz.shape != (3,) or not np.all(np.isfinite(xyz)):
                raise ScenarioError(f"placement of `{name}` must be 3 finite numbers (m)")
            self._placements.append((int(m.jnt_qposadr[j]), xyz))

        # Views into MjData (valid for the lifetime of ``data``) and preallocated buffers.
        self._ctrl_arm = d.ctrl[self._act_slice]
        self._act_force = d.actuator_force[self._act_slice]
        self._xfrc = d.xfrc_applied
        self._sens = d.sensordata
        n = self.n
        self._inc = np.zeros(n)
        self._tmp = np.zeros(n)
        self._noise = np.zeros(n)
        self._push_now = np.zeros(3)
        self._pushing = False
        self._k = 0
        self.seed = seed
        self.q_noise_std = float(q_noise_std)
        self.dq_noise_std = float(dq_noise_std)
        self._rng = np.random.default_rng(seed)
        self._meas = Measured(0.0, np.zeros(n), np.zeros(n), np.zeros(n), 0.0)
        self._object_rest_z: dict[str, float] = {}

        # Camera.
        self.camera_enabled = bool(camera)
        self.camera_rate_hz = float(camera_rate_hz)
        self.camera_latency_s = float(camera_latency_s)
        self._cam_period = 1.0 / self.camera_rate_hz
        self._next_capture = 0.0
        self._pending: deque[CameraFrame] = deque()
        self.eye_camera = eye_camera
        self._eye_site = self._names[mujoco.mjtObj.mjOBJ_SITE].get(eye_camera, -1)
        self._eye_cam = self._names[mujoco.mjtObj.mjOBJ_CAMERA].get(eye_camera, -1)
        self._renderer: Any = None
        self._external: dict[tuple[int, int], Any] = {}
        self._external_opt: Any = None
        if self.camera_enabled:
            if self._eye_cam < 0:
                raise RenderError(f"{scene}: the scene has no <camera name='{eye_camera}'>")
            self._renderer = self._make_eye_renderer()
        self.reset()

    def set_scenario(self, scenario: Scenario | None) -> None:
        """Use ``scenario``'s pushes from the next :meth:`reset` on (None: no push).

        Raises:
            ScenarioError: A push names a body the scene does not have.
        """
        bodies = self._names[self._mj.mjtObj.mjOBJ_BODY]
        scenario = scenario if scenario is not None else Scenario(name="nominal")
        for i, p in enumerate(scenario.push):
            if p.body not in bodies or p.body == "world":
                shown = ", ".join(b for b in bodies if b and b != "world")
                raise ScenarioError(
                    f"{scenario.where('push', i, 'body')}: field 'push[{i}].body': "
                    f"the scene has no body '{p.body}' (bodies: {shown})"
                )
        if hasattr(self, "_pushes"):
            self._pushes.clear(self._xfrc)
        self.scenario = scenario
        self._pushes = _Pushes(scenario, bodies)
        self.max_push_N = float(scenario.max_push_N)

    # ------------------------------------------------------------------ model discovery
    def _find_arm(self, m: Any, kp: ArrayLike | None, kd: ArrayLike | None) -> None:
        mj = self._mj
        arm = [
            a
            for a in range(m.nu)
            if m.actuator_trntype[a] == mj.mjtTrn.mjTRN_JOINT
            and m.jnt_type[m.actuator_trnid[a, 0]] == mj.mjtJoint.mjJNT_HINGE
            and mj.mj_id2name(m, mj.mjtObj.mjOBJ_ACTUATOR, a) != GRIPPER_ACTUATOR
        ]
        if not arm:
            raise RobotModelError(f"{self.scene_path}: no hinge-joint actuators (arm servos)")
        if arm != list(range(arm[0], arm[0] + len(arm))):
            raise RobotModelError(f"{self.scene_path}: the arm's actuators are not contiguous")
        for a in arm:
            name = mj.mj_id2name(m, mj.mjtObj.mjOBJ_ACTUATOR, a)
            ok = (
                m.actuator_gaintype[a] == mj.mjtGain.mjGAIN_FIXED
                and m.actuator_gainprm[a, 0] == 1.0
                and m.actuator_biastype[a] == mj.mjtBias.mjBIAS_AFFINE
                and m.actuator_biasprm[a, 0] == 0.0
                and abs(m.actuator_gear[a, 0]) == 1.0
                and not m.actuator_ctrllimited[a]
                and m.actuator_forcelimited[a]
            )
            if not ok:
                raise RobotModelError(
                    f"{self.scene_path}: actuator '{name}' is not an axis servo: expected "
                    '<general gainprm="1" biastype="affine" biasprm="0 -Kp -Kd" '
                    'forcerange="-tau_max tau_max"> with gear 1 and no ctrlrange'
                )
        self._act_slice = slice(arm[0], arm[-1] + 1)
        self._arm_act = np.array(arm)
        joints = [int(m.actuator_trnid[a, 0]) for a in arm]
        self.n = len(arm)
        self.joint_names = [mj.mj_id2name(m, mj.mjtObj.mjOBJ_JOINT, j) for j in joints]
        self._qadr = np.array([m.jnt_qposadr[j] for j in joints])
        self._dofadr = np.array([m.jnt_dofadr[j] for j in joints])
        self.tau_max = np.min(np.abs(m.actuator_forcerange[arm]), axis=1).astype(float)
        for name, gains, col in (("kp", kp, 1), ("kd", kd, 2)):
            if gains is not None:
                g = np.broadcast_to(np.asarray(gains, dtype=float), (self.n,))
                if np.any(g < 0) or not np.all(np.isfinite(g)):
                    raise ValueError(f"{name} must be finite and >= 0, got {g}")
                m.actuator_biasprm[arm, col] = -g
        self.kp = -m.actuator_biasprm[arm, 1].astype(float)
        self.kd = -m.actuator_biasprm[arm, 2].astype(float)

    def _find_gripper(self, m: Any) -> None:
        mj = self._mj
        a = mj.mj_name2id(m, mj.mjtObj.mjOBJ_ACTUATOR, GRIPPER_ACTUATOR)
        self._grip_act = a
        self._finger_joints: list[int] = []
        if a < 0:
            return
        lo, hi = (float(v) for v in m.actuator_ctrlrange[a])
        if not m.actuator_ctrllimited[a] or hi <= lo:
            raise RobotModelError(
                f"{self.scene_path}: actuator '{GRIPPER_ACTUATOR}' needs ctrlrange=\"closed open\""
            )
        self._grip_closed, self._grip_open = lo, hi
        j0 = int(m.actuator_trnid[a, 0])
        fingers = [j0]
        for e in range(m.neq):  # fingers coupled to the driven one by a joint equality
            if m.eq_type[e] == mj.mjtEq.mjEQ_JOINT:
                j1, j2 = int(m.eq_obj1id[e]), int(m.eq_obj2id[e])
                if j0 in (j1, j2) and j2 >= 0:
                    fingers.append(j2 if j1 == j0 else j1)
        self._finger_joints = fingers
        finger_bodies = {int(m.jnt_bodyid[j]) for j in fingers}
        self._finger_geoms = [
            {g for g in range(m.ngeom) if m.geom_bodyid[g] == b} for b in sorted(finger_bodies)
        ]

    def _find_sensors(self, m: Any) -> None:
        """Sensor addresses for q, dq, tau, fingers; the state itself where a sensor is missing."""
        mj = self._mj
        S = mj.mjtSensor

        def adr(kind: int, obj: int) -> int:
            for s in range(m.nsensor):
                if m.sensor_type[s] == kind and m.sensor_objid[s] == obj and m.sensor_dim[s] == 1:
                    return int(m.sensor_adr[s])
            return -1

        joints = [int(m.actuator_trnid[a, 0]) for a in self._arm_act]
        self._s_q = np.array([adr(S.mjSENS_JOINTPOS, j) for j in joints])
        self._s_dq = np.array([adr(S.mjSENS_JOINTVEL, j) for j in joints])
        self._s_tau = np.array([adr(S.mjSENS_ACTUATORFRC, a) for a in self._arm_act])
        self._s_finger = np.array([adr(S.mjSENS_JOINTPOS, j) for j in self._finger_joints])
        self._finger_qadr = np.array([m.jnt_qposadr[j] for j in self._finger_joints])
        self.sensors_complete = bool(
            np.all(self._s_q >= 0)
            and np.all(self._s_dq >= 0)
            and np.all(self._s_tau >= 0)
            and np.all(self._s_finger >= 0)
        )
        self._r_q, self._r_dq, self._r_tau = (
            _as_slice(a) for a in (self._s_q, self._s_dq, self._s_tau)
        )
        self._s_finger_list = [int(a) for a in self._s_finger]

    def _designated_object(self, m: Any) -> str | None:
        mj = self._mj
        i = mj.mj_name2id(m, mj.mjtObj.mjOBJ_TEXT, DESIGNATED_OBJECT_TEXT)
        if i >= 0:
            adr, size = int(m.text_adr[i]), int(m.text_size[i])
            name = bytes(m.text_data[adr : adr + size]).split(b"\0")[0].decode().strip()
            if name not in self._names[mj.mjtObj.mjOBJ_BODY]:
                raise RobotModelError(
                    f"{self.scene_path}: custom text '{DESIGNATED_OBJECT_TEXT}' names "
                    f"'{name}', which is not a body"
                )
            return name
        for j in range(m.njnt):  # else the first body with a free joint
            if m.jnt_type[j] == mj.mjtJoint.mjJNT_FREE:
                return mj.mj_id2name(m, mj.mjtObj.mjOBJ_BODY, int(m.jnt_bodyid[j]))
        return None

    def _id(self, obj: Any, name: str, kind: str) -> int:
        try:
            return self._names[obj][name]
        except KeyError:
            shown = ", ".join(sorted(k for k in self._names[obj] if k))
            raise KeyError(f"the scene has no {kind} '{name}' (available: {shown})") from None

    # ------------------------------------------------------------------ stepping
    @property
    def t(self) -> float:
        """Simulated time, s (an exact multiple of ``dt``)."""
        return self._k * self.dt

    def reset(self, q0: ArrayLike | None = None) -> Measured:
        """Back to keyframe ``home`` at ``t = 0`` (arm at ``q0`` if given, at rest).

        The servos start holding the start pose with gravity compensated, so the first
        measured torques are the holding torques.

        Args:
            q0: Arm joint positions, shape ``(n,)``, rad (default: the keyframe's).

        Returns:
            The measurement at ``t = 0``.
        """
        mj, m, d = self._mj, self.model, self.data
        key = mj.mj_name2id(m, mj.mjtObj.mjOBJ_KEY, "home")
        if key >= 0:
            mj.mj_resetDataKeyframe(m, d, key)
        else:
            mj.mj_resetData(m, d)
        for adr, pos in self._placements:
            d.qpos[adr : adr + 3] = pos
        if q0 is not None:
            q0 = np.asarray(q0, dtype=float)
            if q0.shape != (self.n,) or not np.all(np.isfinite(q0)):
                raise ValueError(f"q0 must be {self.n} finite joint positions, got {q0!r}")
            d.qpos[self._qadr] = q0
        d.qvel[:] = 0.0
        mj.mj_forward(m, d)
        # Hold the start pose: ctrl = g(q0) + Kp q0 (so tau = g(q0) at rest).
        self._ctrl_arm[:] = d.qfrc_bias[self._dofadr] + self.kp * d.qpos[self._qadr]
        mj.mj_forward(m, d)
        self._k = 0
        self._pushing = False
        self._rng = np.random.default_rng(self.seed)
        self._pending.clear()
        self._next_capture = 0.0
        self._object_rest_z = {
            name: float(d.xpos[b, 2]) for name, b in self._names[mj.mjtObj.mjOBJ_BODY].items()
        }
        if self._pushes.active(0.0):
            self._pushing = True
            self._pushes.apply(self._xfrc, 0.0)
            mj.mj_forward(m, d)
        self._measure()
        if self.camera_enabled:
            self._capture()
        return self._meas

    def step(
        self, q_ref: ArrayLike, dq_ref: ArrayLike, tau_ff: ArrayLike, gripper: float
    ) -> Measured:
        """Advance one control period (``substeps`` physics steps) under the servo law.

        Args:
            q_ref: Joint position reference for the end of the period, ``(n,)``, rad.
            dq_ref: Joint velocity reference, ``(n,)``, rad/s (also advances ``q_ref``
                within the period).
            tau_ff: Feed-forward torque, ``(n,)``, N m.
            gripper: 0 open .. 1 closed (clipped), mapped onto the gripper's position servo.

        Returns:
            The measurement at the end of the period (arrays reused by the next call).

        Raises:
            ValueError: A non-finite command.
            TaskRuntimeError: The physics diverged.
        """
        mj, m, d = self._mj, self.model, self.data
        ctrl, inc, tmp = self._ctrl_arm, self._inc, self._tmp
        kp = self.kp
        np.multiply(kp, q_ref, out=ctrl)
        np.multiply(self.kd, dq_ref, out=tmp)
        ctrl += tmp
        ctrl += tau_ff
        np.multiply(kp, dq_ref, out=inc)
        inc *= self.physics_dt
        # q_ref is where the joint should be at the END of the period (eq. (1): the controller
        # sends q_{k+1}); the servo's reference walks up to it along dq_ref.
        np.multiply(inc, self.substeps, out=tmp)
        ctrl -= tmp
        if not math.isfinite(ctrl @ inc):  # NaN or inf anywhere (or 1e154 overflow)
            raise ValueError("non-finite servo command (q_ref, dq_ref or tau_ff)")
        if self._grip_act >= 0:
            g = min(1.0, max(0.0, float(gripper)))
            d.ctrl[self._grip_act] = self._grip_open + g * (self._grip_closed - self._grip_open)

        pushes, xfrc = self._pushes, self._xfrc
        i0 = self._k * self.substeps
        for i in range(self.substeps):
            t = (i0 + i) * self.physics_dt
            if pushes.active(t):
                pushes.apply(xfrc, t)
                self._pushing = True
            elif self._pushing:
                pushes.clear(xfrc)
                self._pushing = False
            mj.mj_step2(m, d)  # actuation, constraints, integration
            mj.mj_step1(m, d)  # kinematics and position/velocity sensors of the new state
            ctrl += inc
        self._k += 1
        if d.time < self.t - 1e-6:  # MuJoCo resets the data when the accelerations blow up
            raise TaskRuntimeError(
                f"the physics diverged at t = {self.t:.3f} s (MuJoCo reset the simulation); "
                "the command was probably unbounded"
            )
        self._measure()
        if self.camera_enabled and self.t >= self._next_capture - _EPS_T:
            self._capture()
        return self._meas

    def measure(self) -> Measured:
        """The last measurement (the object :meth:`step` returned)."""
        return self._meas

    def _measure(self) -> None:
        meas, s, d = self._meas, self._sens, self.data
        meas.t = self.t
        if self.sensors_complete:
            meas.q[:] = s[self._r_q]
            meas.dq[:] = s[self._r_dq]
            meas.tau[:] = s[self._r_tau]
            meas.gripper = sum(float(s[a]) for a in self._s_finger_list)
        else:  # a scene without sensors: the same quantities from the state
            np.take(d.qpos, self._qadr, out=meas.q)
            np.take(d.qvel, self._dofadr, out=meas.dq)
            meas.tau[:] = self._act_force
            meas.gripper = float(d.qpos[self._finger_qadr].sum()) if self._finger_joints else 0.0
        if self.q_noise_std > 0.0:
            self._rng.standard_normal(out=self._noise)
            self._noise *= self.q_noise_std
            meas.q += self._noise
        if self.dq_noise_std > 0.0:
            self._rng.standard_normal(out=self._noise)
            self._noise *= self.dq_noise_std
            meas.dq += self._noise

    # ------------------------------------------------------------------ ground truth
    def site_position(self, name: str) -> FloatArray:
        """World position of site ``name``, ``(3,)``, m (a copy)."""
        return self.data.site_xpos[self._id(self._mj.mjtObj.mjOBJ_SITE, name, "site")].copy()

    def body_position(self, name: str) -> FloatArray:
        """World position of body ``name``'s frame origin, ``(3,)``, m (a copy)."""
        return self.data.xpos[self._id(self._mj.mjtObj.mjOBJ_BODY, name, "body")].copy()

    def camera_pose(self) -> tuple[FloatArray, FloatArray]:
        """Eye-in-hand camera pose now: origin ``(3,)`` m, world-from-camera rotation ``(3, 3)``.

        OpenCV axes (x right, y down, z along the optical axis), from the ``camera`` site, or
        the MuJoCo camera turned by pi about x if the scene has no such site.
        """
        d = self.data
        if self._eye_site >= 0:
            return (
                d.site_xpos[self._eye_site].copy(),
                d.site_xmat[self._eye_site].reshape(3, 3).copy(),
            )
        if self._eye_cam < 0:
            raise KeyError(f"the scene has no camera or site '{self.eye_camera}'")
        R = d.cam_xmat[self._eye_cam].reshape(3, 3) * np.array([1.0, -1.0, -1.0])
        return d.cam_xpos[self._eye_cam].copy(), R

    def object_radius(self, name: str) -> float:
        """Radius of the first sphere geom of body ``name``, m."""
        m, mj = self.model, self._mj
        b = self._id(mj.mjtObj.mjOBJ_BODY, name, "body")
        for g in range(m.ngeom):
            if m.geom_bodyid[g] == b and m.geom_type[g] == mj.mjtGeom.mjGEOM_SPHERE:
                return float(m.geom_size[g, 0])
        raise KeyError(f"body '{name}' has no sphere geom")

    def push_force(self) -> FloatArray:
        """Sum of the scenario's forces acting now (during the next substep), ``(3,)``, N."""
        return self._pushes.total(self.t, self._push_now).copy()

    def object_held(self, name: str) -> bool:
        """Body ``name`` is lifted > 1 cm above where it rested at reset and every finger
        touches it."""
        mj, d = self._mj, self.data
        b = self._id(mj.mjtObj.mjOBJ_BODY, name, "body")
        if not self._finger_joints:
            return False
        if d.xpos[b, 2] - self._object_rest_z.get(name, d.xpos[b, 2]) <= LIFT_HEIGHT_M:
            return False
        obj = {g for g in range(self.model.ngeom) if self.model.geom_bodyid[g] == b}
        touched = [False] * len(self._finger_geoms)
        for g1, g2 in d.contact.geom[: d.ncon]:
            for k, fg in enumerate(self._finger_geoms):
                if (g1 in obj and g2 in fg) or (g2 in obj and g1 in fg):
                    touched[k] = True
        return all(touched)

    def arm_torque_violation(self) -> bool:
        """Some servo demanded more than its torque limit in the last substep (and was
        clipped: the applied torque itself never exceeds ``tau_max``)."""
        return bool(np.any(np.abs(self._act_force) >= self.tau_max * (1.0 - 1e-9)))

    # ------------------------------------------------------------------ camera
    def _make_renderer(self, width: int, height: int, eye: bool) -> Any:
        mj, m = self._mj, self.model
        display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
        if _gl_backend() == "glfw" and not display:
            # GLFW without a display aborts the process instead of raising: refuse up front.
            raise RenderError(
                "MuJoCo chose the GLFW backend, which needs a display: mujoco was imported "
                "before reactive_dsl could set MUJOCO_GL=egl (import reactive_dsl first, or "
                f"export MUJOCO_GL=egl); {_RENDER_HINT}"
            )
        offsamples = m.vis.quality.offsamples
        if eye:  # multisampling triples the cost of a software-rendered frame
            m.vis.quality.offsamples = 0
        try:
            r = mj.Renderer(m, height=height, width=width)
        except Exception as e:  # EGL missing or unusable: any of several error types
            raise RenderError(f"cannot create an offscreen renderer: {e}; {_RENDER_HINT}") from e
        finally:
            m.vis.quality.offsamples = offsamples
        return r

    def _make_eye_renderer(self) -> Any:
        mj, m = self._mj, self.model
        w, h = (int(v) for v in m.cam_resolution[self._eye_cam])
        if w <= 1 or h <= 1:
            w, h = 320, 240
        r = self._make_renderer(w, h, eye=True)
        for flag in (mj.mjtRndFlag.mjRND_SHADOW, mj.mjtRndFlag.mjRND_REFLECTION):
            r.scene.flags[flag] = 0
        r.scene.flags[mj.mjtRndFlag.mjRND_SKYBOX] = 0
        self._eye_opt = mj.MjvOption()
        self._eye_opt.geomgroup[3] = 0  # markers for people (the wall), not for the robot
        self._eye_opt.sitegroup[:] = 0
        return r

    def _render_eye(self) -> NDArray[np.uint8]:
        r = self._renderer
        try:
            r.update_scene(self.data, camera=self._eye_cam, scene_option=self._eye_opt)
            return r.render()
        except Exception as e:
            msg = f"rendering the eye-in-hand camera failed: {e}; {_RENDER_HINT}"
            raise RenderError(msg) from e

    def _capture(self) -> None:
        t = self.t
        pos, rot = self.camera_pose()
        img = self._render_eye()
        due = t + self.camera_latency_s
        # Deliver at the first control cycle at or after capture + latency.
        t_avail = math.ceil((due - _EPS_T) / self.dt) * self.dt
        self._pending.append(CameraFrame(t, t_avail, img, pos, rot.copy()))
        while self._next_capture <= t + _EPS_T:
            self._next_capture += self._cam_period
        # Keep at most one delivered-but-unclaimed frame (the newest), like a camera driver.
        while len(self._pending) >= 2 and self._pending[1].t_available <= t + _EPS_T:
            self._pending.popleft()

    def camera_frame(self) -> CameraFrame | None:
        """The eye-in-hand image that has become available by now, once; else None.

        Frames are taken at ``camera_rate_hz`` (at the first control cycle at or after each
        due time) and delivered ``camera_latency_s`` later. If several became available since
        the last call, the newest is returned and the older ones are dropped.

        Raises:
            RenderError: The Sim was built with ``camera=False``.
        """
        if not self.camera_enabled:
            raise RenderError(
                "the Sim was built without a camera (Sim(camera=True)); or use `--perception truth`"
            )
        t = self.t + _EPS_T
        frame = None
        while self._pending and self._pending[0].t_available <= t:
            frame = self._pending.popleft()
        return frame

    def render_camera(self) -> NDArray[np.uint8]:
        """Render the eye-in-hand camera now, ``(H, W, 3)`` uint8 (no latency; for tests and
        benchmarks). Needs ``camera=True``."""
        if self._renderer is None:
            raise RenderError("the Sim was built without a camera (Sim(camera=True))")
        return self._render_eye()

    def render_external(self, width: int = 640, height: int = 480) -> NDArray[np.uint8]:
        """Render the fixed ``external`` camera (full visuals), ``(height, width, 3)`` uint8.

        Raises:
            RenderError: Offscreen rendering is unavailable.
        """
        key = (int(width), int(height))
        r = self._external.get(key)
        if r is None:
            r = self._external[key] = self._make_renderer(key[0], key[1], eye=False)
        if self._external_opt is None:
            self._external_opt = self._mj.MjvOption()
            self._external_opt.geomgroup[3] = 1  # show the wall marker in videos
        cam = self._names[self._mj.mjtObj.mjOBJ_CAMERA].get(EXTERNAL_CAMERA, -1)
        try:
            r.update_scene(self.data, camera=cam, scene_option=self._external_opt)
            return r.render()
        except Exception as e:
            raise RenderError(f"rendering the external camera failed: {e}; {_RENDER_HINT}") from e

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Free the renderers' GL contexts (the Sim can still step, not render)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
            self.camera_enabled = False
        for r in self._external.values():
            r.close()
        self._external.clear()

    def __enter__(self) -> Sim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return (
            f"Sim(scene={os.path.basename(self.scene_path)!r}, scenario={self.scenario.name!r}, "
            f"t={self.t:.3f}, camera={self.camera_enabled})"
        )
