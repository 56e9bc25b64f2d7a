"""Per-stage timing of the two-stage QP on a case-study-shaped 7 × 43 problem, per backend.

Run from the checkout root: ``python benchmarks/bench_qp.py [--cycles N] [--all]``.

The problem imitates Algorithm 1 on the paper's case study: 7 joints, tracking cost (10) with
``Q_p = I, Q_v = 0.1 I`` on the one-step prediction (5), invariant joint box (3), 43 rows
(7 hard torque rows (8d, 8f), 6 + 6 task velocity/acceleration rows (8g, 8h), TCP and elbow wall
rows, 2 image rows, 20 further event rows (8i)), stage 2 = minimum weighted joint velocity (12).
Data vary slowly along a smooth joint trajectory, as in closed loop, so warm starts matter.

Also measured: the single-QP alternative to the lexicographic stage 2 (stage-1 Hessian plus a
small null-space weight ``w·H2``), and its task-acceleration error against the two-stage answer.
``--all`` additionally tries CasADi conic plugins that are not in the supported list and reports
whether they agree with DAQP's own Python API.

Needs: the ``bench`` (or ``test``) extra for DAQP's own Python API: ``pip install '.[bench]'``.
"""

from __future__ import annotations

import argparse
import platform

import casadi as ca
import daqp
import numpy as np

from reactive_dsl.control import qp as qpmod
from reactive_dsl.control.qp import QPSpec, RowBlock, TwoStageQP, available_backends
from reactive_dsl.errors import SolverError

TS = 0.004
N = 7
N_EV = 20


def build_spec(null_weight: float | None = None) -> QPSpec:
    """Symbolic case-study QP; ``null_weight`` folds stage 2 into stage 1 (single QP)."""
    u = ca.SX.sym("u", N)
    J, Jdq, dq = ca.SX.sym("J", 6, N), ca.SX.sym("Jdq", 6), ca.SX.sym("dq", N)
    xr, dxr = ca.SX.sym("e0", 6), ca.SX.sym("de0", 6)  # x_k − x_ref, ẋ_k − ẋ_ref
    B, h = ca.SX.sym("B", N, N), ca.SX.sym("h", N)
    lbu, ubu = ca.SX.sym("lbu", N), ca.SX.sym("ubu", N)
    Jw, wl, wu = ca.SX.sym("Jw", 4, N), ca.SX.sym("wl", 4), ca.SX.sym("wu", 4)
    E, f = ca.SX.sym("E", N_EV, N), ca.SX.sym("f", N_EV)
    p = ca.vertcat(
        ca.vec(J), Jdq, dq, xr, dxr, ca.vec(B), h, lbu, ubu, ca.vec(Jw), wl, wu, ca.vec(E), f
    )
    tau_max, v_max, a_max = 80.0, 1.0, 5.0
    xdot = J @ dq
    e = xr + TS * xdot + 0.5 * TS**2 * (Jdq + J @ u)
    de = dxr + TS * (Jdq + J @ u)
    cost = 0.5 * ca.dot(e, e) + 0.05 * ca.dot(de, de)
    H, g = ca.hessian(cost, u)
    g = ca.substitute(ca.gradient(cost, u), u, ca.SX.zeros(N))
    W = ca.SX.eye(N)  # (q̇_max,i)^-2 with q̇_max = 1 rad/s
    H2, g2 = TS**2 * W, TS * W @ dq
    if null_weight is not None:
        H, g = H + null_weight * H2, g + null_weight * g2
    blocks = [
        RowBlock("torque", B, -tau_max - h, tau_max - h, hard=True),
        RowBlock("task velocity", TS * J, -v_max - xdot - TS * Jdq, v_max - xdot - TS * Jdq),
        RowBlock("task acceleration", J, -a_max - Jdq, a_max - Jdq),
        RowBlock("walls + image", Jw, wl, wu),
        RowBlock("events", E, -ca.inf * ca.SX.ones(N_EV), f),
    ]
    return QPSpec(u, p, H, g, lbu, ubu, blocks, H2, g2, J, -dq / TS)


def param_stream(cycles: int, seed: int = 0) -> np.ndarray:
    """Slowly varying parameters along a smooth trajectory, shape (cycles, n_p)."""
    rng = np.random.default_rng(seed)
    J0, dJ = 0.3 * rng.normal(size=(6, N)), 0.03 * rng.normal(size=(6, N))
    Jw0, E = 0.3 * rng.normal(size=(4, N)), 0.3 * rng.normal(size=(N_EV, N))
    L = rng.normal(size=(N, N)) * 0.3
    B = L @ L.T + np.eye(N)
    rows = []
    for k in range(cycles):
        t = k * TS
        s = np.sin(2 * np.pi * 0.3 * t + np.arange(N))
        J = J0 + dJ * np.sin(t)
        dq = 0.3 * s
        u_star = 2.0 * s  # a feasible point: the rows below are placed around it
        e0 = 0.02 * np.cos(t + np.arange(6))
        de0 = 0.05 * np.sin(2 * t + np.arange(6))
        h = 5 * s + 2
        lbu, ubu = -8 - 2 * s, 8 - 2 * s
        wl = Jw0 @ u_star - 0.5 - 0.2 * s[:4]
        wu = Jw0 @ u_star + 1.0 + 0.2 * s[:4]
        f = E @ u_star + 0.5 + 0.3 * np.cos(t + np.arange(N_EV))
        rows.append(
            np.concatenate(
                [
                    J.ravel("F"),
                    0.1 * s[:6],
                    dq,
                    e0,
                    de0,
                    (B * (1 + 0.01 * s[0])).ravel("F"),
                    h,
                    lbu,
                    ubu,
                    Jw0.ravel("F"),
                    wl,
                    wu,
                    E.ravel("F"),
                    f,
                ]
            )
        )
    return np.array(rows)


def stats(ns: np.ndarray) -> tuple[float, float, float]:
    us = np.asarray(ns) / 1e3
    return float(np.median(us)), float(np.percentile(us, 99)), float(us.max())


def run(qp: TwoStageQP, P: np.ndarray, warm: int = 50) -> dict[str, object]:
    t = np.zeros((len(P), 4))
    us = np.zeros((len(P), N))
    fails = fails2 = 0
    for k, p in enumerate(P):
        qp.p[:] = p
        r = qp.solve()
        t[k] = (r.t_data_ns, r.t_stage1_ns, r.t_stage2_ns, 0)
        fails += r.status != "optimal"
        fails2 += r.stage2 == "failed"
        us[k] = r.u
    t[:, 3] = t[:, :3].sum(1)
    t = t[warm:]
    return {"t": [stats(t[:, i]) for i in range(4)], "fails": f"{fails}/{fails2}", "u": us}


def reference_stage1(qp: TwoStageQP, p: np.ndarray) -> np.ndarray:
    """Stage-1 optimum from DAQP's own Python API on the same numeric data."""
    qp.p[:] = p
    qp._d1.trigger()
    d = qp.data()
    big = 1e30
    x, _, flag, _ = daqp.solve(
        d["H"],
        d["g"],
        d["A"],
        np.concatenate([d["ubu"], np.minimum(d["ub"], big)]),
        np.concatenate([d["lbu"], np.maximum(d["lb"], -big)]),
    )
    return x if flag == 1 else np.full(qp.n, np.nan)


def try_other_plugins(spec: QPSpec, P: np.ndarray) -> None:
    """Stage-1 answers of unsupported plugins against DAQP's Python API (``--all``)."""
    trial_opts = {
        "osqp": {"osqp": {"verbose": False, "eps_abs": 1e-9, "eps_rel": 1e-9}},
        "proxqp": {"proxqp": {"eps_abs": 1e-9}},
        "qrqp": {"print_iter": False, "print_header": False, "print_info": False},
        "ipqp": {"print_iter": False, "print_header": False, "print_info": False},
        "highs": {"highs": {"output_flag": False}},
    }  # hpipm is left out: it segfaulted through buffer() (PITFALLS)
    ref_qp = TwoStageQP(spec, backend="daqp", second_stage=False)
    refs = np.array([reference_stage1(ref_qp, p) for p in P])
    for name, opts in trial_opts.items():
        if not ca.has_conic(name):
            print(f"  {name:8s} not available")
            continue
        qpmod._BACKEND_OPTIONS[name] = opts
        try:
            qp = TwoStageQP(spec, backend=name, second_stage=False, relaxed_backend="qpoases")
            r = run(qp, P, warm=0)
            err = np.nanmax(np.abs(r["u"] - refs))
            print(f"  {name:8s} max |u − u_ref| = {err:.2e}, non-optimal cycles {r['fails']}")
        except (SolverError, RuntimeError) as e:
            print(f"  {name:8s} failed: {str(e).splitlines()[0][:90]}")
        finally:
            qpmod._BACKEND_OPTIONS.pop(name, None)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=2000)
    ap.add_argument("--all", action="store_true", help="also try unsupported conic plugins")
    args = ap.parse_args()
    P = param_stream(args.cycles)
    spec = build_spec()
    m = sum(ca.SX(b.A).shape[0] for b in spec.blocks)
    print(f"{N} variables × {m} rows, {args.cycles} cycles; {platform.processor() or ''}")
    print(
        f"{'backend':22s} {'data':>18s} {'stage 1':>18s} {'stage 2':>18s} {'total':>18s}"
        "  not optimal/stage-2 failed"
    )
    print(f"{'':22s}" + "  p50 / p99 / max µs" * 4)
    results = {}
    for be in available_backends():
        qp = TwoStageQP(spec, backend=be)
        r = run(qp, P)
        results[be] = r
        cols = " ".join(f"{a:5.1f}/{b:5.1f}/{c:5.0f}" for a, b, c in r["t"])
        print(f"{be:22s} {cols}   {r['fails']}")
    ref = results.get("daqp", next(iter(results.values())))["u"]
    for be, r in results.items():
        print(f"  {be}: max |u − u_daqp| over the run = {np.abs(r['u'] - ref).max():.2e}")
    # Single-QP alternative: null-space weight folded into stage 1.
    J_of = ca.Function("J", [spec.p], [spec.keep])
    for w in (1e-2, 1e-4):
        spec1 = build_spec(null_weight=w)
        for be in available_backends():
            qp = TwoStageQP(spec1, backend=be, second_stage=False)
            r = run(qp, P)
            cols = " ".join(f"{a:5.1f}/{b:5.1f}/{c:5.0f}" for a, b, c in r["t"])
            Js = [np.array(J_of(p)) for p in P[::50]]
            err = max(
                np.abs(J @ (u1 - u2)).max()
                for J, u1, u2 in zip(Js, r["u"][::50], results[be]["u"][::50], strict=True)
            )
            print(f"{be + f' single w={w:g}':22s} {cols}   {r['fails']}  |J(u−u_2stage)| {err:.1e}")
    if args.all:
        print("unsupported plugins, stage 1 vs DAQP Python API:")
        try_other_plugins(spec, P[:200])


if __name__ == "__main__":
    main()
