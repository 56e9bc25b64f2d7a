"""The controller's robot model: Pinocchio kinematics and dynamics at a joint state."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pinocchio as pin

from reactive_dsl.errors import RobotModelError
from reactive_dsl.robot.bundled import BUNDLED_FRAMES, SCENE_PATH
from reactive_dsl.robot.camera import CameraIntrinsics
from reactive_dsl.robot.loading import load
from reactive_dsl.robot.plant import RobotConfig

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Robot:
    """A torque-controlled arm with named frames ``tcp``, ``elbow`` and (optionally) ``camera``.

    Build it with :meth:`bundled` or :meth:`from_file`. :meth:`update` fills preallocated arrays
    (rows indexed by :meth:`frame_index`); the interpreter's loop writes the same quantities
    into them each cycle from its compiled copy of this model (``robot/symbolic.py``):

    - ``pos`` ``(nf, 3)`` frame origins in the world frame, m;
    - ``rot`` ``(nf, 3, 3)`` world-from-frame rotations (the camera's in OpenCV convention);
    - ``jac`` ``(nf, 6, n)`` frame Jacobians, rows ``[linear; angular]`` in world axes at the
      frame origin (``LOCAL_WORLD_ALIGNED``), m/rad and 1;
    - ``dJdq`` ``(nf, 6)`` drift ``J̇ q̇``: the frame's classical acceleration at ``q̈ = 0``,
      same convention, m/s^2 and rad/s^2 (the ``J̇ q̇`` of the paper's task-space model, eq. 1);
    - ``M`` ``(n, n)`` joint-space inertia ``B(q)`` including rotor armature, kg m^2;
    - ``h`` ``(n,)`` Coriolis, centrifugal and gravity torques ``C(q, q̇) q̇ + g(q)``, N m.

    :meth:`update_dynamics_terms` adds ``C`` ``(n, n)`` and ``g`` ``(n,)`` for a momentum
    observer. Friction is *not* in ``h``; :meth:`friction_torque` is the model of it.

    Attributes:
        n: Number of arm joints (the controller's degrees of freedom).
        joint_names: Arm joint names, in ``q`` order.
        q_min, q_max: Joint position limits, rad, ``(n,)``.
        dq_max: Joint velocity limits, rad/s, ``(n,)``.
        ddq_max: Joint acceleration limits, rad/s^2, ``(n,)``.
        tau_max: Joint torque limits (symmetric), N m, ``(n,)``.
        friction_viscous: Viscous coefficients ``d``, N m s/rad, ``(n,)``.
        friction_coulomb: Coulomb magnitudes ``f_c``, N m, ``(n,)``.
        friction_velocity_scale: Velocity of the smooth sign in the Coulomb term, rad/s.
        q_home: Start configuration (the file's ``home`` keyframe), rad, ``(n,)``.
        frames: Frame names in row order of the stacked arrays.
        camera: Intrinsics of the eye-in-hand camera, or None.
        model, data: The Pinocchio model (arm joints only) and its data.
        source: The robot file.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        tcp: str | None,
        elbow: str | None,
        camera: str | None,
        config: RobotConfig | None = None,
    ):
        loaded = load(path, {"tcp": tcp, "elbow": elbow, "camera": camera}, config)
        #: What the product saw in the file (plant model, limits' sources, drives, frames).
        self.arm = loaded.arm
        #: Role -> the file's name of its frame (what the simulator's ground truth reads).
        self.frame_names: dict[str, str] = {r: f.name for r, f in loaded.arm.frames.items()}
        self.model: pin.Model = loaded.model
        self.data: pin.Data = self.model.createData()
        self.source: Path = loaded.source
        self.n: int = int(self.model.nv)
        if self.model.nq != self.n:
            raise RobotModelError(
                f"{self.source}: the arm's configuration is not minimal (nq != nv)"
            )
        self.joint_names: list[str] = list(self.model.names[1:])
        self.q_min = self.model.lowerPositionLimit.copy()
        self.q_max = self.model.upperPositionLimit.copy()
        self.dq_max = loaded.dq_max
        self.ddq_max = loaded.ddq_max
        self.tau_max = loaded.tau_max
        self.friction_viscous = loaded.friction_viscous
        self.friction_coulomb = loaded.friction_coulomb
        self.friction_velocity_scale = 0.01
        self.q_home = loaded.q_home
        self.camera: CameraIntrinsics | None = loaded.camera
        self.frames: list[str] = list(loaded.frame_ids)
        self._fids = [loaded.frame_ids[f] for f in self.frames]
        self._index = {f: i for i, f in enumerate(self.frames)}
        for alias, role in loaded.aliases.items():
            self._index.setdefault(alias, self._index[role])

        nf, n = len(self.frames), self.n
        self.pos = np.zeros((nf, 3))
        self.rot = np.zeros((nf, 3, 3))
        self.jac = np.zeros((nf, 6, n))
        self.dJdq = np.zeros((nf, 6))
        self.M = np.zeros((n, n))
        self.h = np.zeros(n)
        self.C = np.zeros((n, n))
        self.g = np.zeros(n)
        self.q = np.zeros(n)
        self.dq = np.zeros(n)
        self._tri = np.tril_indices(n, -1)
        self._all_frames = list(enumerate(self._fids))
        self._fric = np.zeros(n)
        self._fric_tmp = np.zeros(n)

    @classmethod
    def bundled(cls) -> Robot:
        """The bundled Panda-like arm, read from the same scene MJCF the simulator loads."""
        f = BUNDLED_FRAMES
        return cls(SCENE_PATH, f["tcp"], f["elbow"], f["camera"])

    @classmethod
    def from_file(
        cls,
        path: str | os.PathLike[str],
        tcp: str | None = None,
        elbow: str | None = None,
        camera: str | None = "camera",
        config: RobotConfig | None = None,
    ) -> Robot:
        """Load a user's MJCF (arm-only or a whole scene) or URDF.

        Args:
            path: ``.urdf`` for URDF, anything else is read as MJCF.
            tcp: Site or body (URDF: link) of the tool centre point; None: a site named
                ``tcp``, else a flange site (``attachment_site``, ...), else the last body of
                the arm.
            elbow: Site or body of the elbow point; None: a site/body named ``elbow``, else the
                body of the middle joint.
            camera: Site, body or ``<camera>`` of the eye-in-hand camera (OpenCV axes for sites
                and bodies), or None. A missing frame under the default name ``camera`` means
                the robot has no camera; any other missing name is an error.
            config: ``.robot.toml`` contents (limits, ``home``, where names came from).

        Raises:
            RobotModelError: Bad file, missing frame, or a model that cannot be driven (the
                message names the frame, joint or key).
        """
        return cls(path, tcp, elbow, camera, config)

    def frame_source(self, name: str) -> str:
        """The file's name of a frame given by role or alias (for the simulator's truth)."""
        return self.frame_names[self.frames[self.frame_index(name)]]

    def frame_selection(self, names: list[str]) -> list[tuple[int, int]]:
        """A selection for :meth:`update`'s ``frames``: refresh only these frames.

        A compiled program reads only the frames its constraints bind, and each frame costs
        its Jacobian and drift every cycle.
        """
        rows = sorted({self.frame_index(nm) for nm in names})
        return [(k, self._fids[k]) for k in rows]

    def frame_index(self, name: str) -> int:
        """Row of frame ``name`` (role or file name) in ``pos``, ``rot``, ``jac``, ``dJdq``."""
        try:
            return self._index[name]
        except KeyError:
            raise RobotModelError(
                f"robot has no frame '{name}' (frames: {', '.join(self.frames)})"
            ) from None

    def update(
        self, q: np.ndarray, dq: np.ndarray, frames: list[tuple[int, int]] | None = None
    ) -> None:
        """Refresh every per-cycle quantity at joint positions ``q`` (rad) and velocities ``dq``.

        Args:
            q: Joint positions, shape ``(n,)``, rad.
            dq: Joint velocities, shape ``(n,)``, rad/s.
            frames: From :meth:`frame_selection`: refresh only those frames' rows (the
                others keep stale values); None refreshes every frame.
        """
        model, data = self.model, self.data
        self.q[:] = q
        self.dq[:] = dq
        # Kinematics with zero acceleration (so data.a is the drift), joint Jacobians, M, nle.
        pin.computeAllTerms(model, data, self.q, self.dq)
        pin.updateFramePlacements(model, data)
        for k, fid in self._all_frames if frames is None else frames:
            oMf = data.oMf[fid]
            self.pos[k] = oMf.translation
            self.rot[k] = oMf.rotation
            self.jac[k] = pin.getFrameJacobian(model, data, fid, _LWA)
            self.dJdq[k] = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).vector
        self.M[:] = data.M
        self.M[self._tri] = self.M.T[self._tri]
        self.h[:] = data.nle

    def update_dynamics_terms(self) -> None:
        """Fill ``C`` (Coriolis, ``h = C q̇ + g``) and ``g`` at the last :meth:`update` state."""
        self.C[:] = pin.computeCoriolisMatrix(self.model, self.data, self.q, self.dq)
        np.matmul(self.C, self.dq, out=self.g)
        np.subtract(self.h, self.g, out=self.g)  # g = h - C q̇ (one Pinocchio pass fewer)

    def friction_torque(self, dq: np.ndarray) -> np.ndarray:
        """Joint friction the controller models: ``d q̇ + f_c tanh(q̇ / v_s)``, N m, ``(n,)``.

        ``d`` and ``f_c`` are the plant's joint damping and Coulomb friction (MuJoCo
        ``damping``/``frictionloss``); the smooth sign with ``v_s = friction_velocity_scale``
        stands in for MuJoCo's regularised dry friction.
        """
        dq = np.asarray(dq, dtype=float)
        return self.friction_viscous * dq + self.friction_coulomb * np.tanh(
            dq / self.friction_velocity_scale
        )

    def friction_expr(self, dq):
        """:meth:`friction_torque` of a CasADi SX ``dq`` (n, 1), for compiled cycle functions."""
        import casadi as ca

        return ca.DM(self.friction_viscous) * dq + ca.DM(self.friction_coulomb) * ca.tanh(
            dq / self.friction_velocity_scale
        )

    def friction_torque_into(self, dq: np.ndarray, out: np.ndarray) -> np.ndarray:
        """:meth:`friction_torque` written into ``out`` (no allocation; for the hot loop)."""
        t = self._fric_tmp
        np.multiply(dq, 1.0 / self.friction_velocity_scale, out=t)
        np.tanh(t, out=t)
        t *= self.friction_coulomb
        np.multiply(self.friction_viscous, dq, out=out)
        out += t
        return out

    def __repr__(self) -> str:
        return f"Robot(n={self.n}, frames={self.frames}, source={self.source.name!r})"
