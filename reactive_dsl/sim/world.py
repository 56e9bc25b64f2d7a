"""The MuJoCo world the controller drives: 1 kHz physics under a 250 Hz controller.

Each control period (``dt = 4 ms``) :meth:`Sim.step` runs 4 physics substeps of 1 ms under
the arm's axis servos (:mod:`reactive_dsl.sim.actuation`, which states the servo law).

What :meth:`Sim.step` returns, :class:`Measured`, is what a real arm reports: joint encoders,
joint velocities, motor torques (the servo's actuator force after saturation) and the gripper
opening (:mod:`reactive_dsl.sim.sensors`), never MuJoCo's contact or constraint forces. The
ground-truth accessors (:meth:`Sim.site_position`, :meth:`Sim.camera_pose`, ...) are for
summaries and plots, not for the controller.

The eye-in-hand camera is rendered offscreen at ``camera_rate_hz`` and each image is delivered
``camera_latency_s`` after its capture (:meth:`Sim.camera_frame`, :mod:`reactive_dsl.sim.camera`).
Pushes and placements are in :mod:`reactive_dsl.sim.disturbances`, the gripper in
:mod:`reactive_dsl.sim.gripper`. See ``docs/robot.md``.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from reactive_dsl.errors import RenderError, RobotModelError, TaskRuntimeError
from reactive_dsl.resources import (
    check_model_files,
    check_model_numbers,
    default_mujoco_log,
)
from reactive_dsl.robot.bundled import SCENE_PATH
from reactive_dsl.sim.actuation import GRIPPER_ACTUATOR, ArmServos
from reactive_dsl.sim.camera import (
    EXTERNAL_CAMERA,
    EYE_CAMERA,
    CameraFrame,
    ExternalCamera,
    EyeCamera,
)
from reactive_dsl.sim.disturbances import Pushes, check_push_bodies, free_body_placements
from reactive_dsl.sim.errors import ErrorModel, ErrorSpec, arm_bodies
from reactive_dsl.sim.gripper import LIFT_HEIGHT_M, Gripper
from reactive_dsl.sim.scenario import Scenario
from reactive_dsl.sim.sensors import ArmSensors, Measured

FloatArray = NDArray[np.float64]

__all__ = [
    "CONTROL_DT",
    "DESIGNATED_OBJECT_TEXT",
    "EXTERNAL_CAMERA",
    "EYE_CAMERA",
    "GRIPPER_ACTUATOR",
    "LIFT_HEIGHT_M",
    "PHYSICS_DT",
    "CameraFrame",
    "Measured",
    "Sim",
]

#: Control period, s (250 Hz).
CONTROL_DT = 0.004
#: Physics time step, s (1 kHz); the scene's ``<option timestep>`` is set to it.
PHYSICS_DT = 0.001
#: MJCF ``<custom><text>`` naming the scene's designated target object.
DESIGNATED_OBJECT_TEXT = "designated_object"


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
        arm: A :class:`reactive_dsl.robot.plant.ArmModel` (what ``plant.describe`` made of a
            robot file): the plant is its converted model (published actuators as axis
            servos, a URDF in the bundled world), the arm its joints, ``reset`` its start pose.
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
        errors: ErrorSpec | None = None,
        arm: Any = None,
    ) -> None:
        import mujoco  # after reactive_dsl set MUJOCO_GL

        self._mj = mujoco
        default_mujoco_log()  # never MUJOCO_LOG.TXT in the current folder
        self.arm = arm
        if arm is not None:  # a described robot file: its plant, actuators already servos
            m = arm.compile()
            scene = arm.path
        else:
            try:
                check_model_files(scene)  # includes confined to the scene's folder
            except RobotModelError as e:
                raise RobotModelError(f"cannot load the scene: {e}") from None
            try:
                m = mujoco.MjModel.from_xml_path(str(scene))
            except ValueError as e:
                raise RobotModelError(f"{scene}: cannot load the scene: {e}") from e
        check_model_numbers(m, scene)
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

        joints = list(arm.joint_names) if arm is not None else None
        self._servos = servos = ArmServos(mujoco, m, d, self.scene_path, kp, kd, joints)
        self.n = servos.n
        self.joint_names = servos.joint_names
        self.tau_max = servos.tau_max
        self.kp, self.kd = servos.kp, servos.kd
        self._qadr, self._dofadr = servos.qadr, servos.dofadr
        self._gripper = Gripper(mujoco, m, self.scene_path)
        self._sensors = ArmSensors(
            mujoco,
            m,
            servos.joints,
            servos.actuators,
            servos.qadr,
            servos.dofadr,
            self._gripper.finger_joints,
            self._gripper.finger_qadr,
        )
        self.sensors_complete = self._sensors.complete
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
        self._placements = free_body_placements(mujoco, m, bodies, placements)

        self._xfrc = d.xfrc_applied
        self._push_now = np.zeros(3)
        self._pushing = False
        self._k = 0
        self.seed = seed
        self.q_noise_std = float(q_noise_std)
        self.dq_noise_std = float(dq_noise_std)
        self._rng = np.random.default_rng(seed)
        #: Largest ``|demanded| - tau_max`` of any arm servo during the last step, N m (the
        #: servo law's torque before the actuator clips it).
        self.torque_excess = -math.inf
        #: Some servo sat at its torque limit during the last step (the plant clipped it).
        self.torque_saturated = False
        #: Some arm link, the hand or a finger touched the fixed scene (table, floor; not a
        #: free object such as the target) at the end of the last step.
        self.scene_contact = False
        #: Some arm link, the hand or a finger touched a free object (the target or another
        #: body on its own joints) at the end of the last step.
        self.object_contact = False
        self._geom_role = _geom_roles(m, servos.joints)
        self._nominal = ErrorModel.plant_parameters(m)
        self.errors: ErrorModel | None = None
        self._q_ref_link = np.zeros(self.n)
        self.plant_factors: dict[str, Any] = {}
        self.set_errors(errors if errors is not None else self.scenario.errors, seed)
        n = self.n
        self._meas = Measured(0.0, np.zeros(n), np.zeros(n), np.zeros(n), 0.0)
        self._object_rest_z: dict[str, float] = {}

        # Cameras.
        self.camera_enabled = bool(camera)
        self.camera_rate_hz = float(camera_rate_hz)
        self.camera_latency_s = float(camera_latency_s)
        self.eye_camera = eye_camera
        cams = self._names[mujoco.mjtObj.mjOBJ_CAMERA]
        self._eye = EyeCamera(
            mujoco,
            m,
            d,
            eye_camera,
            cams.get(eye_camera, -1),
            self._names[mujoco.mjtObj.mjOBJ_SITE].get(eye_camera, -1),
            self.camera_rate_hz,
            self.camera_latency_s,
            self.dt,
        )
        self._external = ExternalCamera(mujoco, m, d, cams.get(EXTERNAL_CAMERA, -1))
        if self.camera_enabled:
            if self._eye.cam < 0:
                raise RenderError(f"{scene}: the scene has no <camera name='{eye_camera}'>")
            self._eye.open()
        self.reset()

    def set_scenario(self, scenario: Scenario | None) -> None:
        """Use ``scenario``'s pushes from the next :meth:`reset` on (None: no push).

        Raises:
            ScenarioError: A push names a body the scene does not have.
        """
        bodies = self._names[self._mj.mjtObj.mjOBJ_BODY]
        scenario = scenario if scenario is not None else Scenario(name="nominal")
        check_push_bodies(scenario, bodies)
        if hasattr(self, "_pushes"):
            self._pushes.clear(self._xfrc)
        self.scenario = scenario
        self._pushes = Pushes(scenario, bodies)
        self.max_push_N = float(scenario.max_push_N)

    def set_errors(self, spec: ErrorSpec | None, seed: int) -> None:
        """Draw the world's errors from ``spec`` with ``seed`` (None or all zero: an exact world).

        The plant's parameters go back to the scene's before the new draw is applied, so a
        Sim reused for many episodes gives each the world its seed draws.
        """
        ErrorModel.restore_plant(self.model, self._nominal)
        self.errors, self.plant_factors = None, {}
        if spec is not None and spec.any:
            self.errors = ErrorModel(spec, seed, self.n)
            bodies = arm_bodies(self.model, self._servos.joints)
            last = int(self.model.jnt_bodyid[self._servos.joints[-1]])
            self.plant_factors = self.errors.apply_plant(self.model, bodies, self._dofadr, last)

    # ------------------------------------------------------------------ model discovery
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
        """Back to keyframe ``home`` at ``t = 0`` (arm at ``q0`` if given, at rest); with an
        ``arm``, to its keyframe and start pose (``q_home``) instead.

        The servos start holding the start pose with gravity compensated, so the first
        measured torques are the holding torques.

        Args:
            q0: Arm joint positions, shape ``(n,)``, rad (default: the keyframe's).

        Returns:
            The measurement at ``t = 0``.
        """
        mj, m, d = self._mj, self.model, self.data
        self._to_start(d, q0)
        self._servos.hold(d)
        mj.mj_forward(m, d)
        self._k = 0
        self._pushing = False
        self._rng = np.random.default_rng(self.seed)
        if self.errors is not None:
            self.errors.reset()
        self.torque_excess, self.torque_saturated = -math.inf, False
        self.scene_contact = self.object_contact = False
        self._eye.reset()
        self._object_rest_z = {
            name: float(d.xpos[b, 2]) for name, b in self._names[mj.mjtObj.mjOBJ_BODY].items()
        }
        if self._pushes.active(0.0):
            self._pushing = True
            self._pushes.apply(self._xfrc, 0.0)
            mj.mj_forward(m, d)
        self._measure()
        if self.camera_enabled:
            self._eye.capture(self.t, self._frame_timing())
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
        servos = self._servos
        if self.errors is not None and self.errors.spec.encoder_bias_rad > 0.0:
            # the servo closes its loop on the same (biased) encoder the controller reads:
            # its reference in link angles is the controller's less the bias
            np.subtract(q_ref, self.errors.q_bias, out=self._q_ref_link)
            q_ref = self._q_ref_link
        servos.command(q_ref, dq_ref, tau_ff, self.substeps, self.physics_dt)
        self._gripper.command(d.ctrl, gripper)

        pushes, xfrc = self._pushes, self._xfrc
        i0 = self._k * self.substeps
        excess = -math.inf
        for i in range(self.substeps):
            t = (i0 + i) * self.physics_dt
            if pushes.active(t):
                pushes.apply(xfrc, t)
                self._pushing = True
            elif self._pushing:
                pushes.clear(xfrc)
                self._pushing = False
            excess = max(excess, servos.demand_excess(d))
            mj.mj_step2(m, d)  # actuation, constraints, integration
            mj.mj_step1(m, d)  # kinematics and position/velocity sensors of the new state
            servos.advance()
        self.torque_excess = excess
        self.torque_saturated = excess >= -1e-9 * float(self.tau_max.min())
        if d.ncon:
            roles = self._geom_role[d.contact.geom]  # (ncon, 2): 1 arm, 2 scene, 3 object
            touch = roles[:, 0] * roles[:, 1]
            self.scene_contact = bool(np.any(touch == 2))
            self.object_contact = bool(np.any(touch == 3))
        else:
            self.scene_contact = self.object_contact = False
        self._k += 1
        if d.time < self.t - 1e-6:  # MuJoCo resets the data when the accelerations blow up
            raise TaskRuntimeError(
                f"the physics diverged at t = {self.t:.3f} s (MuJoCo reset the simulation); "
                "the command was probably unbounded"
            )
        self._measure()
        if self.camera_enabled and self._eye.due(self.t):
            self._eye.capture(self.t, self._frame_timing())
        return self._meas

    def measure(self) -> Measured:
        """The last measurement (the object :meth:`step` returned)."""
        return self._meas

    def _measure(self) -> None:
        meas = self._meas
        meas.t = self.t
        self._sensors.read(meas, self.data, self._servos.force)
        self._sensors.add_noise(meas, self._rng, self.q_noise_std, self.dq_noise_std)
        if self.errors is not None:
            self.errors.corrupt_joints(meas.q, meas.dq)

    def _frame_timing(self) -> tuple[bool, float, float] | None:
        return None if self.errors is None else self.errors.frame_timing(self.camera_latency_s)

    def joint_state(self, q_out: FloatArray, dq_out: FloatArray) -> None:
        """The arm's true joint positions and velocities (no encoder errors) into the arrays."""
        np.take(self.data.qpos, self._qadr, out=q_out)
        np.take(self.data.qvel, self._dofadr, out=dq_out)

    def support_surface(self, tcp: str, q0: ArrayLike | None = None) -> Any:
        """The table under the hand at the start pose (``q0``, default the scene's), with the
        hand's geometry and the objects' heights (also as ``object`` for the designated one)
        (:class:`~reactive_dsl.sim.support.SceneSupport`); None if the scene has no fixed
        surface below the hand.

        Read from a scratch state in the start pose, so the simulation is not touched.
        Geometry is what the scene file says: the error model scales masses, not shapes.
        """
        from reactive_dsl.sim.support import support_surface

        d = self._mj.MjData(self.model)
        self._to_start(d, q0)
        role = self._geom_role
        found = support_surface(self._mj, self.model, d, tcp, role == 2, role == 3)
        tops = {} if found is None else dict(found.objects)
        if self.designated_object in tops:  # a task's `object`
            found = found._replace(
                objects=(*found.objects, ("object", tops[self.designated_object]))
            )
        return found

    def _to_start(self, d: Any, q0: ArrayLike | None) -> None:
        """Put the data ``d`` in the start pose, at rest, kinematics computed: keyframe
        ``home`` (with an ``arm``, its keyframe and ``q_home``), the placements, ``q0``."""
        mj, m = self._mj, self.model
        if self.arm is not None:  # the described start: its keyframe, its home pose
            key = self.arm.key_id
            if q0 is None:
                q0 = self.arm.q_home
        else:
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

    # ------------------------------------------------------------------ ground truth
    def site_position(self, name: str) -> FloatArray:
        """World position of site ``name``, ``(3,)``, m (a copy)."""
        return self.data.site_xpos[self._id(self._mj.mjtObj.mjOBJ_SITE, name, "site")].copy()

    def frame_position(self, name: str) -> FloatArray:
        """World position of a frame by the scene's name: a site, else a body's origin, else a
        ``<camera>``, ``(3,)``, m (a copy). This is how a role's frame (a robot's
        ``frame_names``) is read, whatever kind the file made it."""
        O = self._mj.mjtObj
        if name in self._names[O.mjOBJ_SITE]:
            return self.data.site_xpos[self._names[O.mjOBJ_SITE][name]].copy()
        if name in self._names[O.mjOBJ_BODY]:
            return self.data.xpos[self._names[O.mjOBJ_BODY][name]].copy()
        if name in self._names[O.mjOBJ_CAMERA]:
            return self.data.cam_xpos[self._names[O.mjOBJ_CAMERA][name]].copy()
        shown = ", ".join(sorted(k for k in self._names[O.mjOBJ_SITE] if k))
        raise KeyError(f"the scene has no site, body or camera '{name}' (sites: {shown})")

    def body_position(self, name: str) -> FloatArray:
        """World position of body ``name``'s frame origin, ``(3,)``, m (a copy)."""
        return self.data.xpos[self._id(self._mj.mjtObj.mjOBJ_BODY, name, "body")].copy()

    def camera_pose(self) -> tuple[FloatArray, FloatArray]:
        """Eye-in-hand camera pose now: origin ``(3,)`` m, world-from-camera rotation ``(3, 3)``.

        OpenCV axes (x right, y down, z along the optical axis), from the ``camera`` site, or
        the MuJoCo camera turned by pi about x if the scene has no such site.
        """
        return self._eye.pose()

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
        d = self.data
        b = self._id(self._mj.mjtObj.mjOBJ_BODY, name, "body")
        rest_z = self._object_rest_z.get(name, float(d.xpos[b, 2]))
        return self._gripper.holds(self.model, d, b, rest_z)

    def arm_torque_violation(self) -> bool:
        """Some servo demanded more than its torque limit in the last substep (and was
        clipped: the applied torque itself never exceeds ``tau_max``)."""
        return self._servos.torque_violation()

    # ------------------------------------------------------------------ camera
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
        return self._eye.frame(self.t)

    def render_camera(self) -> NDArray[np.uint8]:
        """Render the eye-in-hand camera now, ``(H, W, 3)`` uint8 (no latency; for tests and
        benchmarks). Needs ``camera=True``."""
        if self._eye.renderer is None:
            raise RenderError("the Sim was built without a camera (Sim(camera=True))")
        return self._eye.render()

    def render_external(self, width: int = 640, height: int = 480) -> NDArray[np.uint8]:
        """Render the fixed ``external`` camera (full visuals), ``(height, width, 3)`` uint8.

        Raises:
            RenderError: Offscreen rendering is unavailable.
        """
        return self._external.render(width, height)

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Free the renderers' GL contexts (the Sim can still step, not render)."""
        if self._eye.renderer is not None:
            self._eye.close()
            self.camera_enabled = False
        self._external.close()

    def __enter__(self) -> Sim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return (
            f"Sim(scene={os.path.basename(self.scene_path)!r}, scenario={self.scenario.name!r}, "
            f"t={self.t:.3f}, camera={self.camera_enabled})"
        )


def _geom_roles(m: Any, joints: list[int]) -> np.ndarray:
    """Per geom: 1 for the moving arm (the subtree of its first joint: links, hand, fingers),
    2 for the fixed scene (the world and bodies welded to it), 3 for bodies that move on their
    own joints (the target, other objects) and 0 for the base the arm stands on (it touches
    its mount by design). A contact's product of roles is 2 for arm-scene, 3 for arm-object."""
    from reactive_dsl.sim.errors import arm_bodies

    role = np.full(m.nbody, 2, dtype=np.int64)
    role[arm_bodies(m, joints)] = 1
    b = int(m.body_parentid[m.jnt_bodyid[joints[0]]])
    while b > 0:  # the base the arm stands on
        role[b] = 0
        b = int(m.body_parentid[b])
    for b in range(1, m.nbody):  # a body that moves on its own joints (and its children)
        c = b
        while c > 0 and role[c] == 2:
            if m.body_jntnum[c] > 0:
                role[b] = 3
                break
            c = int(m.body_parentid[c])
    return role[m.geom_bodyid]
