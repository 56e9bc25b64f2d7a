"""``rtask calibrate``: identify friction and size the robust boxes from measured residuals.

What the paper did offline on its arm (section 6: "friction torques and their variability have
been experimentally identified offline, using standard Least Squares"), here against the
simulated arm with the world's errors in force:

1. **Excitation**: every joint follows a sinusoid of its own frequency around the start pose,
   fed forward with the controller's nominal ``B(q) q̈ + h(q, q̇)``. The measured motor torque
   minus that model is the friction (plus whatever the model gets wrong); per joint, least
   squares on ``τ_f = d q̇ + f_c tanh(q̇ / v_s)`` gives the viscous ``d`` and Coulomb ``f_c``
   coefficients, and the residual's RMS how well the model fits.
2. **Residuals**: a program's robust quantities (walls, image features, joints) over a few
   randomized episodes (:mod:`reactive_dsl.runtime.episodes` draws) with the world's errors:
   the one-step residuals of :mod:`reactive_dsl.runtime.residuals` for walls and joints, and
   the controller's image feature against the target's true projection.
3. The boxes: measurement errors from the largest measured ones, model errors from the 99th
   percentile of the one-step residual, and the uncertain actuation (23) from the largest
   shortfall of the acceleration that lasts a braking manoeuvre (the 0.1 s mean), each times
   :data:`SAFETY`; for the joints, the largest one-step residual of position and velocity,
   which the joint invariant set (3) then keeps clear of the limits.

The result is written as ``<stem>.calib.toml`` (:func:`write_calibration`) and read back by
:func:`load_calibration`; ``rtask run`` uses the friction model and, for ``robust`` without
numbers, the boxes.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from reactive_dsl.errors import RobotModelError

#: Every calibrated box is the measured value times this.
SAFETY = 1.25
#: Window over which a persistent acceleration shortfall is measured (a braking manoeuvre), s.
PERSISTENT_WINDOW_S = 0.1
#: Excitation: amplitude (rad), frequencies (Hz, one per joint, cycled), duration (s).
EXCITATION_AMPLITUDE_RAD = 0.25
EXCITATION_FREQUENCIES_HZ = (0.31, 0.43, 0.37, 0.53, 0.47, 0.59, 0.41)
EXCITATION_S = 8.0
#: Samples slower than this are left out of the friction fit (stiction), rad/s.
MIN_SPEED_RAD_S = 0.02


@dataclass
class FrictionFit:
    """Identified friction per joint: ``τ_f = viscous q̇ + coulomb tanh(q̇ / velocity_scale)``."""

    viscous: list[float]
    coulomb: list[float]
    velocity_scale: float
    rms_residual_Nm: list[float]  # noqa: N815
    samples: int


@dataclass
class Calibration:
    """Friction model and robust boxes (section 5) for one robot, and what they came from."""

    robot: str
    friction: FrictionFit | None
    boxes: dict[str, float] = field(default_factory=dict)
    measured: dict[str, Any] = field(default_factory=dict)
    source: dict[str, Any] = field(default_factory=dict)


def excitation(robot: Any, sim: Any, duration_s: float = EXCITATION_S) -> FrictionFit:
    """Run the excitation motion on ``sim`` and fit friction by least squares (per joint).

    Args:
        robot: The controller's nominal model (its ``M``, ``h`` feed the motion).
        sim: The simulated arm (with the world's errors, if any).
        duration_s: Length of the excitation, s.
    """
    n = robot.n
    meas = sim.reset()
    q0 = meas.q.copy()
    lo, hi = robot.q_min + 0.05, robot.q_max - 0.05
    amp = np.minimum(EXCITATION_AMPLITUDE_RAD, np.maximum(0.0, np.minimum(q0 - lo, hi - q0)))
    w = 2.0 * math.pi * np.resize(np.array(EXCITATION_FREQUENCIES_HZ), n)
    Ts = sim.dt
    steps = int(duration_s / Ts)
    ys, xs_v, xs_c = [], [], []
    vs = robot.friction_velocity_scale
    for k in range(steps):
        t = k * Ts
        # a smooth start: the amplitude ramps in over the first second
        ramp = min(1.0, t)
        t1 = t + Ts
        r1 = min(1.0, t1)
        q_ref = q0 + r1 * amp * np.sin(w * t1)
        dq_ref = r1 * amp * w * np.cos(w * t1)
        ddq = ramp * -amp * w * w * np.sin(w * t)
        robot.update(meas.q, meas.dq)
        tau_model = robot.M @ ddq + robot.h
        if k > 250:  # after the first second
            ys.append(meas.tau - tau_model)
            xs_v.append(meas.dq.copy())
            xs_c.append(np.tanh(meas.dq / vs))
        meas = sim.step(q_ref, dq_ref, tau_model, 0.0)
    Y, V, C = np.array(ys), np.array(xs_v), np.array(xs_c)
    visc, coul, rms = [], [], []
    for j in range(n):
        ok = np.abs(V[:, j]) > MIN_SPEED_RAD_S
        X = np.stack([V[ok, j], C[ok, j]], axis=1)
        if ok.sum() < 20:
            raise RobotModelError(f"joint {j + 1} hardly moved during the excitation")
        theta, *_ = np.linalg.lstsq(X, Y[ok, j], rcond=None)
        theta = np.maximum(theta, 0.0)
        visc.append(float(theta[0]))
        coul.append(float(theta[1]))
        rms.append(float(np.sqrt(np.mean((Y[ok, j] - X @ theta) ** 2))))
    return FrictionFit(visc, coul, float(vs), rms, len(Y))


def feature_errors(trace: Any, robot: Any) -> tuple[np.ndarray, float]:
    """The controller's image point of the target against its true projection, ``(K, 2)`` px
    (rows where both exist and ``keep_visible`` is on), and the sampling time."""
    cam = robot.camera
    if cam is None:
        return np.zeros((0, 2)), 0.0
    i = robot.frame_index("camera")
    sel = robot.frame_selection(["camera"])
    q, dq, est, true = trace["q"], trace["dq"], trace["target_est"], trace["feature_true"]
    on = trace["visibility_on"] & np.all(np.isfinite(est), axis=1)
    on &= np.all(np.isfinite(true), axis=1)
    out = np.full((len(q), 2), np.nan)
    for k in np.flatnonzero(on):
        robot.update(q[k], dq[k], sel)
        c = robot.rot[i].T @ (est[k] - robot.pos[i])
        if c[2] <= 1e-6:
            continue
        out[k] = (cam.focal_px * c[0] / c[2] + cam.cu - true[k, 0],
                  cam.focal_px * c[1] / c[2] + cam.cv - true[k, 1])  # fmt: skip
    t = trace["t"]
    return out, float(t[1] - t[0]) if len(t) > 1 else 0.0


def _persistent(r_dp: np.ndarray, Ts: float) -> float:
    """Largest mean one-step velocity residual over a braking-length window, as m/s²."""
    w = max(1, round(PERSISTENT_WINDOW_S / Ts))
    if len(r_dp) < w:
        return float(np.abs(r_dp).mean() / Ts) if len(r_dp) else 0.0
    c = np.convolve(r_dp, np.ones(w) / w, mode="valid")
    return float(np.abs(c).max() / Ts)


def boxes_from_runs(runs: list[tuple[Any, Any, list[Any]]], Ts: float) -> tuple[dict, dict]:
    """Boxes and the measurements behind them from ``(trace, robot, walls)`` of several runs."""
    from reactive_dsl.runtime.residuals import one_step_residuals

    wall = {"delta_p": [], "delta_dp": [], "r_dp": [], "r_p": [], "persist": []}
    joint = {"r_p": [], "r_dp": []}
    feat, feat_rate = [], []
    for trace, robot, walls in runs:
        res = one_step_residuals(trace, robot, walls, Ts)
        for st, r in res["walls"].values():
            wall["delta_p"].append(st.delta_p)
            wall["delta_dp"].append(st.delta_dp)
            wall["r_p"].append(np.abs(r[:, 0]))
            wall["r_dp"].append(np.abs(r[:, 1]))
            wall["persist"].append(_persistent(r[:, 1], Ts))
        for st, _r in res["joints"]:
            joint["r_p"].append(st.r_p)
            joint["r_dp"].append(st.r_dp)
        fe, dt = feature_errors(trace, robot)
        ok = np.all(np.isfinite(fe), axis=1)
        if ok.any():
            feat.append(np.abs(fe[ok]).ravel())
            # the error's drift over a braking-length window (frame-to-frame it jumps at each
            # new image, which is not a velocity the bound sees)
            w = max(1, round(PERSISTENT_WINDOW_S / dt)) if dt > 0 else 1
            both = ok[w:] & ok[:-w]
            if both.any() and dt > 0:
                feat_rate.append((np.abs(fe[w:] - fe[:-w])[both] / (w * dt)).ravel())
    measured: dict[str, Any] = {}
    boxes: dict[str, float] = {}
    if wall["r_dp"]:
        r_p, r_dp = np.concatenate(wall["r_p"]), np.concatenate(wall["r_dp"])
        persist = max(wall["persist"])
        measured["walls"] = {
            "measurement_error_m": max(wall["delta_p"]),
            "measurement_error_m_s": max(wall["delta_dp"]),
            "one_step_position_p99_m": float(np.percentile(r_p, 99)),
            "one_step_position_max_m": float(r_p.max()),
            "one_step_velocity_p99_m_s": float(np.percentile(r_dp, 99)),
            "one_step_velocity_max_m_s": float(r_dp.max()),
            "persistent_shortfall_m_s2": persist,
            "cycles": len(r_dp),
        }
        v_dp = SAFETY * float(np.percentile(r_dp, 99))
        boxes["wall_m"] = SAFETY * max(max(wall["delta_p"]), float(np.percentile(r_p, 99)))
        boxes["wall_m_s"] = v_dp
        # eq. (23): the compiled wall row takes Δp̈ + v_ṗ/Ts off the braking
        boxes["wall_m_s2"] = max(0.0, SAFETY * persist - v_dp / Ts)
    if feat:
        f, fr = np.concatenate(feat), np.concatenate(feat_rate) if feat_rate else np.zeros(1)
        measured["features"] = {
            "error_p99_px": float(np.percentile(f, 99)),
            "error_max_px": float(f.max()),
            "rate_error_p99_px_s": float(np.percentile(fr, 99)),
            "samples": len(f),
        }
        boxes["feature_px"] = SAFETY * float(f.max())
        boxes["feature_px_s"] = SAFETY * float(np.percentile(fr, 99))
    if joint["r_p"]:
        measured["joints"] = {
            "one_step_position_max_rad": max(joint["r_p"]),
            "one_step_velocity_max_rad_s": max(joint["r_dp"]),
        }
        # the joint invariant set (3) keeps the largest one-step error clear of the limits
        boxes["joint_rad"] = SAFETY * max(joint["r_p"])
        boxes["joint_rad_s"] = SAFETY * max(joint["r_dp"])
    return boxes, measured


def calibration_path(robot_file: str | Path | None) -> Path:
    """Where ``rtask calibrate`` writes and ``rtask run`` looks: ``<stem>.calib.toml`` beside
    the robot file; for the bundled robot (None), ``bundled.calib.toml`` in the current folder."""
    if robot_file is None:
        return Path("bundled.calib.toml")
    p = Path(robot_file)
    return p.with_name(f"{p.stem}.calib.toml")


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(type(v))


def write_calibration(cal: Calibration, path: Path) -> None:
    """Write ``cal`` as TOML (tables ``[friction]``, ``[robust]``, ``[measured.*]``)."""
    lines = ["# Written by `rtask calibrate`: friction by least squares and robust boxes from",
             "# measured one-step residuals (docs/reproduction.md).",
             f"robot = {_toml_value(cal.robot)}", ""]  # fmt: skip
    if cal.friction is not None:
        f = cal.friction
        lines += ["[friction]", f"viscous = {_toml_value(f.viscous)}",
                  f"coulomb = {_toml_value(f.coulomb)}",
                  f"velocity_scale = {_toml_value(f.velocity_scale)}",
                  f"rms_residual_Nm = {_toml_value(f.rms_residual_Nm)}",
                  f"samples = {f.samples}", ""]  # fmt: skip
    if cal.boxes:
        lines += ["[robust]"] + [f"{k} = {_toml_value(v)}" for k, v in cal.boxes.items()] + [""]
    for name, table in cal.measured.items():
        lines += [f"[measured.{name}]"] + [f"{k} = {_toml_value(v)}" for k, v in table.items()]
        lines += [""]
    if cal.source:
        lines += ["[source]"] + [f"{k} = {_toml_value(v)}" for k, v in cal.source.items()] + [""]
    path.write_text("\n".join(lines))


ROBUST_KEYS = (
    "wall_m", "wall_m_s", "wall_m_s2", "feature_px", "feature_px_s", "feature_px_s2",
    "joint_rad", "joint_rad_s",
)  # fmt: skip


def load_calibration(path: Path, n: int, check_friction: bool = True) -> Calibration:
    """Read a ``.calib.toml``.

    Raises:
        RobotModelError: Unreadable, invalid, or friction of the wrong size.
    """
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise RobotModelError(f"{path}: cannot read the calibration: {e}") from e
    fric = None
    if "friction" in data:
        f = data["friction"]
        try:
            visc = [float(x) for x in f["viscous"]]
            coul = [float(x) for x in f["coulomb"]]
            vs = float(f.get("velocity_scale", 0.01))
        except (KeyError, TypeError, ValueError) as e:
            raise RobotModelError(f"{path}: [friction] needs viscous and coulomb lists") from e
        if check_friction and (len(visc) != n or len(coul) != n):
            raise RobotModelError(f"{path}: [friction] has {len(visc)} joints, the robot {n}")
        if not all(math.isfinite(x) and x >= 0 for x in visc + coul) or not vs > 0:
            raise RobotModelError(f"{path}: friction coefficients must be finite and >= 0")
        fric = FrictionFit(visc, coul, vs, list(f.get("rms_residual_Nm", [])), 0)
    boxes = {}
    for k, v in data.get("robust", {}).items():
        if k not in ROBUST_KEYS:
            raise RobotModelError(f"{path}: [robust] has no key '{k}' ({', '.join(ROBUST_KEYS)})")
        if isinstance(v, bool) or not isinstance(v, int | float) or not (v >= 0 and v < 1e9):
            raise RobotModelError(f"{path}: [robust] {k} must be a number >= 0")
        boxes[k] = float(v)
    return Calibration(str(data.get("robot", "")), fric, boxes, data.get("measured", {}))


def apply_calibrated_friction(robot: Any, path: str | Path) -> None:
    """Give ``robot`` the friction identified in the calibration file ``path``, if it has one
    (what ``rtask run --calibration`` and every episode with a calibration do)."""
    cal = load_calibration(Path(path), robot.n)
    if cal.friction is not None:
        apply_friction(robot, cal.friction)


def apply_friction(robot: Any, fit: FrictionFit) -> None:
    """Make ``robot``'s friction model the identified one (before compiling a program)."""
    robot.friction_viscous = np.asarray(fit.viscous, dtype=float)
    robot.friction_coulomb = np.asarray(fit.coulomb, dtype=float)
    robot.friction_velocity_scale = float(fit.velocity_scale)
