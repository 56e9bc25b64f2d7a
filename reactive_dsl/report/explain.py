"""What ``rtask explain`` shows: the compiled problem, and why the arm did what it did at a cycle.

Both are plain JSON-ready dicts (the CLI renders them as rich tables or prints them as JSON),
built from a compiled :class:`~reactive_dsl.compile.TaskController` and, for a cycle, from a
run's trace (``active`` and ``slack`` per QP row, ``status``, ``q``, ``dq``, ``u``...).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from reactive_dsl.compile.families import (
    JointInvariantBounds,
    KeepVisibleConstraint,
    TaskAccelBounds,
    TaskVelocityBounds,
    TorqueLimits,
    WallConstraint,
)
from reactive_dsl.report.inputs import STATUS_NAMES

#: A joint's acceleration is at its invariant-set bound (3) within this, rad/s².
BOX_TOL = 1e-6
SLACK_TOL = 1e-9


def span_dict(span: Any) -> dict[str, int] | None:
    """A DSL span as ``{line, column, end_line, end_column}`` (1-based), or None."""
    if span is None:
        return None
    return {
        "line": int(span.line),
        "column": int(span.column),
        "end_line": int(span.end_line),
        "end_column": int(span.end_column),
    }


def where(span: Mapping[str, int] | None) -> str:
    """``line:column`` of a span, or ``built-in``."""
    return "built-in" if span is None else f"{span['line']}:{span['column']}"


def _plain(value: Any) -> Any:
    """JSON-ready: numpy scalars and arrays as Python values, NaN and infinities as None."""
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    return value


def row_labels(family: Any, count: int, robot: Any) -> list[str]:
    """What each QP row of a family bounds, in the family's own terms."""
    if isinstance(family, TorqueLimits):
        names = list(getattr(robot, "joint_names", ()))
        if len(names) == count:
            return [f"τ {n}" for n in names]
    if isinstance(family, TaskVelocityBounds) and count == 6:
        return ["vx", "vy", "vz", "ωx", "ωy", "ωz"]
    if isinstance(family, TaskAccelBounds) and count == 6:
        return ["ax", "ay", "az", "αx", "αy", "αz"]
    if isinstance(family, KeepVisibleConstraint) and count == 2:
        return ["u (column)", "v (row)"]
    if isinstance(family, WallConstraint) and count == 1:
        return [f"{family.body} {family.axis}"]
    return [str(i) for i in range(count)]


def _blocks_of(controller: Any, family: Any) -> list[Any]:
    return [b for b in controller.qp.blocks if b.tag is family]


def _family_entry(controller: Any, family: Any, objective: bool = False) -> dict[str, Any]:
    span = span_dict(family.span)
    rows: dict[str, Any] | None
    if isinstance(family, JointInvariantBounds):
        rows = {"box": int(controller.qp.n)}  # the hard box lbu <= u <= ubu, not rows
    elif objective:
        rows = None
    else:
        blocks = _blocks_of(controller, family)
        if blocks:
            start, stop = blocks[0].start, blocks[-1].stop
            rows = {"start": int(start), "stop": int(stop), "count": int(stop - start)}
        else:
            rows = {"start": None, "stop": None, "count": 0}
    params = dict(family.parameters())
    e = controller.errors
    if isinstance(family, WallConstraint) and controller.robust:
        params.update(robust_position_error_m=e.wall_m, robust_velocity_error_m_s=e.wall_m_s)
    elif isinstance(family, KeepVisibleConstraint) and controller.robust:
        params.update(
            robust_feature_error_px=e.feature_px, robust_feature_error_px_s=e.feature_px_s
        )
    entry = {
        "name": family.name,
        "span": span,
        "text": family.source,
        "frames": list(family.frames()),
        "rows": rows,
        "parameters": _plain(params),
        "equation": family.equation,
    }
    if not objective:
        entry["hard"] = bool(family.hard)
    return entry


def _modifier_entry(program: Any, controller: Any, modifier: Any) -> dict[str, Any]:
    kind = modifier.kind
    span = span_dict(modifier.span)
    text = program.source[modifier.span.start : modifier.span.end]
    params: dict[str, Any] = {}
    effect = ""
    mine = [f for f in controller.families if f.span == modifier.span]
    families = [f.name for f in mine]
    equation = ", ".join(dict.fromkeys(f.equation for f in mine))
    if kind == "compliant":
        params = {"mass_kg": modifier.mass_kg, "damping_N_s_per_m": modifier.damping_Ns_per_m}
        effect = "admittance filter on the planned reference (TCP yields to a push)"
        equation = "(13)-(14)"
    elif kind == "robust":
        e = controller.errors
        params = {
            "feature_px": e.feature_px,
            "feature_px_s": e.feature_px_s,
            "wall_m": e.wall_m,
            "wall_m_s": e.wall_m_s,
            "friction_spread": e.friction_spread,
            "torque_reserve": e.torque_reserve,
        }
        kinds = WallConstraint | KeepVisibleConstraint | TorqueLimits
        robust_rows = [f.name for f in controller.families if isinstance(f, kinds)]
        families = robust_rows
        if controller.robust:
            effect = "robust bounds on the rows of " + ", ".join(f"`{n}`" for n in robust_rows)
        else:
            effect = "off for this run (--no-robust): nominal bounds"
        equation = "(20)-(29)"
    elif kind == "timeout":
        params = {"seconds": modifier.seconds}
        effect = "task setting: the run ends with `timeout` after this long"
    elif kind == "tolerance":
        params = {"meters": modifier.meters}
        effect = "task setting: distance at which the target counts as reached"
    elif kind == "keep_visible":
        params = {"margin_px": modifier.margin_px}
        effect = "rows keeping the target's pixel inside the image minus the margin"
    elif kind == "wall":
        params = {
            "plane": f"{modifier.axis} {modifier.op} {modifier.value_m:g} m",
            "bodies": list(modifier.bodies),
        }
        effect = "one row per constrained frame"
    elif kind == "speed":
        params = {"max_m_s": modifier.max_m_s}
        effect = "planner speed and task velocity rows"
    elif kind == "accel":
        params = {"max_m_s2": modifier.max_m_s2}
        effect = "planner acceleration and task acceleration rows"
    return {
        "kind": kind,
        "span": span,
        "text": text,
        "compiles_to": families,
        "effect": effect,
        "parameters": _plain(params),
        "equation": equation,
    }


def explain_program(program: Any, controller: Any) -> dict[str, Any]:
    """The compiled problem: modifiers, constraint families with their rows, objectives."""
    ins = program.instruction
    target = ins.target
    if hasattr(target, "xyz"):
        target_text = "[" + ", ".join(f"{v:g}" for v in target.xyz) + "] m"
    else:
        target_text = target.name
    qp = controller.qp
    info = {
        "program": " ".join(program.source[ins.span.start : ins.span.end].split()),
        "action": ins.action,
        "target": target_text,
        "robust": bool(controller.robust),
        "qp": {
            "variables": int(qp.n),
            "rows": int(qp.m),
            "backend": controller.options.backend,
            "Ts_s": controller.options.Ts,
            "second_stage": controller.options.second_stage,
        },
        "task": {
            "speed_m_s": controller.speed,
            "accel_m_s2": controller.accel,
            "tolerance_m": controller.tolerance,
            "timeout_s": controller.timeout,
        },
        "modifiers": [_modifier_entry(program, controller, m) for m in ins.modifiers],
        "families": [_family_entry(controller, f) for f in controller.families],
        "objectives": [_family_entry(controller, f, objective=True) for f in controller.objectives],
    }
    return _plain(info)


def trace_matches(controller: Any, trace: Mapping[str, np.ndarray]) -> str | None:
    """Why ``trace`` was not recorded with this compiled program, or None if it was."""
    active = trace.get("active")
    if active is None or "t" not in trace:
        return "it has no per-row activity (`active`) column"
    if active.ndim != 2 or active.shape[1] != controller.qp.m:
        return f"its rows ({active.shape[-1]}) are not this program's ({controller.qp.m})"
    names = trace.get("row_names")
    if names is not None:
        mine = [b.name for b in controller.qp.blocks]
        theirs = [str(n) for n in np.asarray(names).tolist()]
        if theirs != mine:
            return f"its constraints ({', '.join(theirs)}) are not this program's"
    return None


def _joint_box(controller: Any, trace: Mapping[str, np.ndarray], k: int) -> list[dict[str, Any]]:
    """Joints whose acceleration sat at the invariant-set box (3) at cycle ``k``."""
    from reactive_dsl.control.invariance import invariant_accel_bounds_np

    fam = next((f for f in controller.families if isinstance(f, JointInvariantBounds)), None)
    if fam is None or not all(c in trace for c in ("q", "dq", "u")):
        return []
    r = controller.robot
    q_min = np.asarray(r.q_min, dtype=float) + fam.position_margin
    q_max = np.asarray(r.q_max, dtype=float) - fam.position_margin
    dq_max = np.asarray(r.dq_max, dtype=float) * (1.0 - fam.velocity_margin)
    lo, hi = invariant_accel_bounds_np(
        trace["q"][k], trace["dq"][k], q_min, q_max, dq_max, r.ddq_max, controller.options.Ts
    )
    lo, hi = np.ravel(lo), np.ravel(hi)
    u = np.asarray(trace["u"][k], dtype=float)
    names = list(getattr(r, "joint_names", [f"joint {j + 1}" for j in range(len(u))]))
    out = []
    for j in range(len(u)):
        tol = BOX_TOL * (1.0 + abs(u[j]))
        side = "lower" if u[j] <= lo[j] + tol else "upper" if u[j] >= hi[j] - tol else None
        if side is not None:
            out.append(
                {"joint": names[j], "side": side, "u_rad_s2": float(u[j]),
                 "bound_rad_s2": float(lo[j] if side == "lower" else hi[j])}
            )  # fmt: skip
    return out


def explain_cycle(
    program: Any, controller: Any, trace: Mapping[str, np.ndarray], k: int
) -> dict[str, Any]:
    """Cycle ``k`` of a run: active rows, slack, status and the DSL modifiers that limited it.

    Raises:
        IndexError: ``k`` is not a cycle of the trace.
    """
    from reactive_dsl.runtime.trace import PHASES

    n = len(trace["t"])
    if not 0 <= k < n:
        raise IndexError(f"cycle {k} is not in the trace (cycles 0..{n - 1})")
    active = np.asarray(trace["active"][k], dtype=bool)
    slack = np.asarray(trace["slack"][k], dtype=float) if "slack" in trace else None
    status = int(trace["status"][k]) if "status" in trace else 0
    phase = int(trace["phase"][k]) if "phase" in trace else 0
    blocks = []
    limited: list[dict[str, Any]] = []
    builtin: list[dict[str, Any]] = []
    for lay in controller.qp.blocks:
        fam = lay.tag
        labels = row_labels(fam, lay.stop - lay.start, controller.robot)
        on = [labels[i] for i in np.flatnonzero(active[lay.start : lay.stop])]
        s = slack[lay.start : lay.stop] if slack is not None else np.zeros(0)
        smax = float(s.max()) if s.size else 0.0
        span = span_dict(getattr(fam, "span", None))
        entry = {
            "name": lay.name,
            "span": span,
            "text": getattr(fam, "source", ""),
            "rows": {"start": int(lay.start), "stop": int(lay.stop)},
            "hard": bool(lay.hard),
            "active": on,
            "slack_max": smax,
            "relaxed": [labels[i] for i in np.flatnonzero(s > SLACK_TOL)],
        }
        blocks.append(entry)
        if on or entry["relaxed"]:
            (limited if span is not None else builtin).append(entry)
    t = float(trace["t"][k])
    info: dict[str, Any] = {
        "cycle": int(k),
        "cycles": int(n),
        "t_s": t,
        "phase": PHASES[phase] if 0 <= phase < len(PHASES) else str(phase),
        "status": STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status),
        "blocks": blocks,
        "limited_by": limited,
        "built_in_active": builtin,
        "joint_box_active": _joint_box(controller, trace, k),
    }
    for col, key in (("tcp_true", "tcp_m"), ("goal", "goal_m"), ("push", "push_N"),
                     ("force_est", "force_est_N"), ("feature_true", "feature_px")):  # fmt: skip
        if col in trace:
            info[key] = _plain(np.asarray(trace[col][k], dtype=float))
    if "tcp_true" in trace and "goal" in trace and np.any(trace["goal"][k]):
        info["error_m"] = float(np.linalg.norm(trace["tcp_true"][k] - trace["goal"][k]))
    if "wall_margin" in trace and np.asarray(trace["wall_margin"]).shape[1:] != (0,):
        names = [w.name for w in controller.walls]
        info["wall_margin_m"] = dict(zip(names, _plain(trace["wall_margin"][k]), strict=False))
    if "feature_margin" in trace and np.isfinite(trace["feature_margin"][k]):
        info["feature_margin_px"] = float(trace["feature_margin"][k])
    return _plain(info)
