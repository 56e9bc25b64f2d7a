"""Program + Robot -> TaskController: families, the CasADi QP (built once) and its settings."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from reactive_dsl.compile.context import CompileContext
from reactive_dsl.compile.families import (
    Family,
    JointInvariantBounds,
    KeepVisibleConstraint,
    MinJointVelocity,
    TaskAccelBounds,
    TaskTracking,
    TaskVelocityBounds,
    TorqueLimits,
    WallConstraint,
)
from reactive_dsl.compile.families.support import (
    OverTargetConstraint,
    SupportConstraint,
    SupportSurface,
)
from reactive_dsl.control.qp import QPSpec, TwoStageQP
from reactive_dsl.errors import CompileError
from reactive_dsl.language import defaults

ANGULAR_SPEED_RAD_S = 1.0
ANGULAR_ACCEL_RAD_S2 = 3.0
FEATURE_ACCEL_PX_S2 = 1500.0
FRICTION_SPREAD = 0.3  # eq. (29): friction known to ±30 % under `robust`
#: Eq. (23) under `robust`: the realised wall-distance acceleration fell short of the command
#: by up to ~0.2 m/s² for whole braking manoeuvres under the `within` errors (the 0.1 s mean of
#: the one-step velocity residual, runtime/residuals.py); without it a braking TCP crossed the
#: wall by 1.7 mm.
ROBUST_WALL_M_S2 = 0.3
#: The same for image features, px/s² (FEATURE_ACCEL_PX_S2 is the braking the set counts on).
ROBUST_FEATURE_PX_S2 = 300.0
#: Share of ``τ_max`` the torque rows leave to the servos' feedback under `robust`: with the
#: plant's masses, inertias and friction off the model (the `within` errors) the servo adds
#: its correction to ``τ_ff``, and a QP that plans right up to ``τ_max`` then saturates it and
#: loses the acceleration a braking manoeuvre counts on (measured: 5–12 saturated cycles and a
#: wall crossed by 1.2 mm in randomized pushed episodes at 0, none at 10 %).
TORQUE_RESERVE = 0.1


@dataclass(frozen=True)
class CompileOptions:
    """Settings that are not part of the program text.

    Attributes:
        Ts: sampling time, s (paper: 4 ms).
        backend: QP backend name (see ``control.qp.available_backends``).
        robust: force robust bounds on/off; None follows the program's ``robust`` modifier.
        second_stage: solve the redundancy stage (12).
        jit: compile the controller's CasADi functions to machine code: ``"auto"``, ``"on"``
            or ``"off"`` (:mod:`reactive_dsl.control.jit`); None reads ``RTASK_JIT``.
        calibrated: robust boxes measured by ``rtask calibrate`` (see the attribute).
        support: the table under the hand (:class:`SupportSurface`, from the scene), or None
            for no such row (the embedding API without a scene).
    """

    Ts: float = 0.004
    backend: str = "daqp"
    robust: bool | None = None
    second_stage: bool = True
    jit: str | None = None
    #: Calibrated robust boxes (``rtask calibrate``), ``((key, value), ...)`` with keys of
    #: :class:`RobustErrors`; used for a ``robust`` written without numbers.
    calibrated: tuple[tuple[str, float], ...] | None = None
    support: SupportSurface | None = None


@dataclass(frozen=True)
class RobustErrors:
    """Error boxes of section 5 written into the QP's parameters (zeros = nominal)."""

    feature_px: float = 0.0
    feature_px_s: float = 0.0
    wall_m: float = 0.0
    wall_m_s: float = 0.0
    friction_spread: float = 0.0
    #: Share of ``τ_max`` the torque rows keep free for the servos' feedback (eq. (29)'s
    #: interval widened by the dynamics' model error).
    torque_reserve: float = 0.0
    #: One-step error of a joint's position (rad) and velocity (rad/s) the joint invariant
    #: set (3) keeps clear of the limits; 0 leaves its fixed margins (1 mrad, 1 % of q̇_max).
    #: Only a calibration sets them (``rtask calibrate`` measures the residual).
    joint_rad: float = 0.0
    joint_rad_s: float = 0.0
    #: Uncertain actuation ``Δp̈_max`` of eq. (23): how far the realised acceleration of a
    #: wall distance (m/s²) or an image feature (px/s²) may fall short of the commanded one
    #: for longer than a cycle; the invariant set then counts only on ``p̈_max − Δp̈_max``.
    wall_m_s2: float = 0.0
    feature_px_s2: float = 0.0


@dataclass
class TaskController:
    """A compiled program: the QP and everything the interpreter needs to feed it."""

    program: Any
    robot: Any
    options: CompileOptions
    families: list[Family]
    objectives: list[Family]
    qp: TwoStageQP
    slices: dict[str, slice]
    speed: float
    accel: float
    tolerance: float
    timeout: float
    robust: bool
    errors: RobustErrors
    compliance: tuple[float, float] | None
    keep_visible: KeepVisibleConstraint | None
    walls: list[WallConstraint] = field(default_factory=list)
    #: The scene's table as a row (:mod:`reactive_dsl.compile.families.support`), or None.
    support: SupportConstraint | None = None
    #: The plane over the program's target while approaching it (same module), or None.
    over_target: OverTargetConstraint | None = None


def _span_text(program: Any, span: Any) -> str:
    return program.source[span.start : span.end] if span is not None else ""


def compile_program(
    program: Any, robot: Any, options: CompileOptions | None = None
) -> TaskController:
    """Compile a typed program for ``robot`` into a :class:`TaskController`.

    Raises:
        CompileError: the program needs something the robot lacks (a frame, a camera).
    """
    opts = options or CompileOptions()
    ins = program.instruction
    speed = ins.speed.max_m_s if ins.speed else defaults.SPEED_MAX_M_S
    accel = ins.accel.max_m_s2 if ins.accel else defaults.ACCEL_MAX_M_S2
    tolerance = ins.tolerance.meters if ins.tolerance else defaults.TOLERANCE_M
    timeout = ins.timeout.seconds if ins.timeout else defaults.TIMEOUT_S
    robust_on = ins.robust is not None if opts.robust is None else opts.robust
    rb = ins.robust
    if robust_on:
        errors = RobustErrors(
            feature_px=rb.feature_px if rb else defaults.ROBUST_FEATURE_PX,
            feature_px_s=rb.feature_px_s if rb else defaults.ROBUST_FEATURE_PX_S,
            wall_m=rb.wall_m if rb else defaults.ROBUST_WALL_M,
            wall_m_s=rb.wall_m_s if rb else defaults.ROBUST_WALL_M_S,
            friction_spread=FRICTION_SPREAD,
            torque_reserve=TORQUE_RESERVE,
            wall_m_s2=ROBUST_WALL_M_S2,
            feature_px_s2=ROBUST_FEATURE_PX_S2,
        )
        given = set(rb.model_fields_set) - {"span"} if rb is not None else set()
        if opts.calibrated and not given:
            errors = replace(errors, **dict(opts.calibrated))
    else:
        errors = RobustErrors()

    def text(m: Any) -> str:
        return _span_text(program, m.span) if m is not None else ""

    families: list[Family] = [
        JointInvariantBounds(
            "joint invariant bounds",
            None,
            "",
            True,
            "(3), (8e)",
            # a calibration's measured one-step joint residual widens the set's margins
            position_margin=max(JointInvariantBounds.position_margin, errors.joint_rad),
            velocity_margin=max(
                JointInvariantBounds.velocity_margin,
                errors.joint_rad_s / float(np.min(robot.dq_max)),
            ),
        ),
        TorqueLimits(
            "torque limits",
            None,
            "",
            True,
            "(8d), (8f), (29)",
            friction_uncertainty=errors.friction_spread,
            torque_reserve=errors.torque_reserve,
        ),
        TaskVelocityBounds(
            "task velocity",
            ins.speed.span if ins.speed else None,
            text(ins.speed),
            False,
            "(6), (8g)",
            linear=speed,
            angular=ANGULAR_SPEED_RAD_S,
        ),
        TaskAccelBounds(
            "task acceleration",
            ins.accel.span if ins.accel else None,
            text(ins.accel),
            False,
            "(6), (8h)",
            linear=accel,
            angular=ANGULAR_ACCEL_RAD_S2,
        ),
    ]
    walls: list[WallConstraint] = []
    for w in ins.walls:
        sign = 1.0 if w.op == ">=" else -1.0
        for body in w.bodies:
            wall = WallConstraint(
                f"wall {w.axis}{w.op}{w.value_m:g} [{body}]",
                w.span,
                text(w),
                False,
                "(17)-(24), (8i)",
                axis=w.axis,
                sign=sign,
                value=w.value_m,
                body=body,
                accel_max=accel,
            )
            walls.append(wall)
    families += walls
    support = over = None
    if opts.support is not None:
        sup = opts.support
        level = sup.top_z + sup.clearance
        # the table, and the plane over the program's target (a scene object the scene knows)
        plane = dict(
            axis="z", sign=1.0, value=level, body="tcp", accel_max=accel, top_z=sup.top_z,
            points=tuple(tuple(float(c) for c in o) for o in sup.points),
        )  # fmt: skip
        eqs = "(17)-(24), (8i)"
        support = SupportConstraint(f"support z>={level:.3f} [hand]", None, "", False, eqs, **plane)
        families.append(support)
        name = getattr(ins.target, "name", None)
        top = dict(sup.objects).get(name)
        if top is not None:
            over = OverTargetConstraint(
                f"above {name} [hand]", None, "", False, eqs, **plane,
                target_top=top, target_clearance=sup.target_clearance,
            )  # fmt: skip
            families.append(over)
    kv = None
    if ins.keep_visible is not None:
        if robot.camera is None:
            raise CompileError("`keep_visible` needs a camera, and this robot has none")
        kv = KeepVisibleConstraint(
            "keep_visible",
            ins.keep_visible.span,
            text(ins.keep_visible),
            False,
            "(30)-(33)",
            margin_px=ins.keep_visible.margin_px,
            accel_max_px_s2=FEATURE_ACCEL_PX_S2,
        )
        families.append(kv)
    tracking = TaskTracking("task tracking", ins.span, "", False, "(5), (10)")
    redundancy = MinJointVelocity("minimum joint velocity", None, "", False, "(12)")

    ctx = CompileContext(robot=robot, Ts=opts.Ts)
    H, g = tracking.cost(ctx)
    lbu, ubu = families[0].box(ctx)
    blocks = [b for f in families for b in f.blocks(ctx)]
    H2, g2 = redundancy.cost(ctx)
    keep = tracking.keep(ctx)
    spec = QPSpec(
        u=ctx.u,
        p=ctx.layout.finish(),
        H=H,
        g=g,
        lbu=lbu,
        ubu=ubu,
        blocks=blocks,
        H2=H2,
        g2=g2,
        keep=keep,
        u_fallback=-ctx.dq / opts.Ts,
    )
    qp = TwoStageQP(spec, backend=opts.backend, second_stage=opts.second_stage, jit=opts.jit)
    compliance = None
    if ins.compliant is not None:
        compliance = (ins.compliant.mass_kg, ins.compliant.damping_Ns_per_m)
    return TaskController(
        program=program,
        robot=robot,
        options=opts,
        families=families,
        objectives=[tracking, redundancy],
        qp=qp,
        slices=dict(ctx.layout.slices),
        speed=speed,
        accel=accel,
        tolerance=tolerance,
        timeout=timeout,
        robust=robust_on,
        errors=errors,
        compliance=compliance,
        keep_visible=kv,
        walls=walls,
        support=support,
        over_target=over,
    )
