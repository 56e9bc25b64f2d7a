"""Two-stage parametric QP (eqs. (8), (12)): answers, relaxation, fallback, buffers."""

from __future__ import annotations

import gc
from pathlib import Path

import casadi as ca
import daqp
import numpy as np
import pytest

from reactive_dsl.control.qp import (
    QPSpec,
    RowBlock,
    TwoStageQP,
    available_backends,
)
from reactive_dsl.errors import SolverError

TS = 0.004
N, NE = 7, 12
BACKENDS = [b for b in ("qpoases", "daqp") if b in available_backends()]


def case_spec() -> QPSpec:
    """A case-study-shaped problem: tracking cost in J u, torque rows (hard), wall rows."""
    u = ca.SX.sym("u", N)
    J = ca.SX.sym("J", 6, N)
    a = ca.SX.sym("a", 6)
    dq = ca.SX.sym("dq", N)
    lbu, ubu = ca.SX.sym("lbu", N), ca.SX.sym("ubu", N)
    E, f = ca.SX.sym("E", NE, N), ca.SX.sym("f", NE)
    B, h, tm = ca.SX.sym("B", N, N), ca.SX.sym("h", N), ca.SX.sym("tm", N)
    p = ca.vertcat(ca.vec(J), a, dq, lbu, ubu, ca.vec(E), f, ca.vec(B), h, tm)
    c = 0.5 * TS**2 * (TS**2 / 4 + 0.1)
    blocks = [
        RowBlock("torque", B, -tm - h, tm - h, hard=True, tag="span-torque"),
        RowBlock("walls", E, -ca.inf * ca.SX.ones(NE), f, tag=(3, 14)),
    ]
    return QPSpec(
        u=u,
        p=p,
        H=2 * c * J.T @ J,
        g=-2 * c * J.T @ a,
        lbu=lbu,
        ubu=ubu,
        blocks=blocks,
        H2=TS**2 * ca.SX.eye(N),
        g2=TS * dq,
        keep=J,
        u_fallback=-dq / TS,
    )


def case_params(rng: np.random.Generator, f_scale: float = 1.0) -> dict[str, np.ndarray]:
    return {
        "J": rng.normal(size=(6, N)),
        "a": rng.normal(size=6) * 5,
        "dq": rng.normal(size=N) * 0.5,
        "lbu": -20 * np.ones(N),
        "ubu": 20 * np.ones(N),
        "E": rng.normal(size=(NE, N)),
        "f": rng.uniform(1, 10, NE) * f_scale,
        "B": np.diag(rng.uniform(0.5, 2, N)),
        "h": rng.normal(size=N),
        "tm": 100 * np.ones(N),
    }


def pack(d: dict[str, np.ndarray]) -> np.ndarray:
    """Flatten like ``ca.vec`` (column-major) in the order of :func:`case_spec`."""
    keys = ["J", "a", "dq", "lbu", "ubu", "E", "f", "B", "h", "tm"]
    return np.concatenate([np.asarray(d[k]).ravel(order="F") for k in keys])


def generic_spec(n: int, m: int) -> QPSpec:
    """Dense QP with all data as parameters: H = LᵀL + I, box, rows (no stage 2 content)."""
    u = ca.SX.sym("u", n)
    L, g = ca.SX.sym("L", n, n), ca.SX.sym("g", n)
    A, lb, ub = ca.SX.sym("A", m, n), ca.SX.sym("lb", m), ca.SX.sym("ub", m)
    lbu, ubu = ca.SX.sym("lbu", n), ca.SX.sym("ubu", n)
    p = ca.vertcat(ca.vec(L), g, ca.vec(A), lb, ub, lbu, ubu)
    return QPSpec(
        u=u,
        p=p,
        H=L.T @ L + ca.SX.eye(n),
        g=g,
        lbu=lbu,
        ubu=ubu,
        blocks=[RowBlock("rows", A, lb, ub, tag="rows")],
        H2=ca.SX.eye(n),
        g2=ca.SX.zeros(n),
        keep=ca.SX(0, n),
        u_fallback=ca.SX.zeros(n),
    )


@pytest.mark.parametrize("backend", BACKENDS)
def test_random_feasible_qps_match_daqp_python_api(backend: str) -> None:
    n, m = 5, 8
    qp = TwoStageQP(generic_spec(n, m), backend=backend, second_stage=False, regularization=0.0)
    rng = np.random.default_rng(3)
    for _ in range(40):
        L, g, A = rng.normal(size=(n, n)), rng.normal(size=n) * 3, rng.normal(size=(m, n))
        x_feas = rng.uniform(-0.5, 0.5, n)
        ax = A @ x_feas
        lb, ub = ax - rng.uniform(0, 1, m), ax + rng.uniform(0, 1, m)
        lb[::3] = -np.inf
        lbu, ubu = -np.ones(n), np.ones(n)
        qp.p[:] = np.concatenate([L.ravel("F"), g, A.ravel("F"), lb, ub, lbu, ubu])
        res = qp.solve()
        H = L.T @ L + np.eye(n)
        big = 1e30
        x_ref, _, flag, _ = daqp.solve(
            H,
            g,
            A,
            np.concatenate([ubu, np.minimum(ub, big)]),
            np.concatenate([lbu, np.maximum(lb, -big)]),
        )
        assert flag == 1
        assert res.status == "optimal"
        np.testing.assert_allclose(res.u, x_ref, atol=1e-6)


def test_qpoases_and_daqp_agree_on_case_study_shape() -> None:
    if len(BACKENDS) < 2:
        pytest.skip("needs both qpoases and daqp")
    spec = case_spec()
    qps = {b: TwoStageQP(spec, backend=b) for b in BACKENDS}
    rng = np.random.default_rng(0)
    for _ in range(30):
        p = pack(case_params(rng))
        us = []
        for qp in qps.values():
            qp.p[:] = p
            res = qp.solve()
            assert res.status == "optimal" and res.stage2 == "ok"
            us.append(res.u.copy())
        np.testing.assert_allclose(us[0], us[1], atol=1e-5)


@pytest.mark.parametrize("backend", BACKENDS)
def test_stage2_keeps_task_rows_and_lowers_its_cost(backend: str) -> None:
    spec = case_spec()
    two = TwoStageQP(spec, backend=backend)
    one = TwoStageQP(spec, backend=backend, second_stage=False)
    rng = np.random.default_rng(1)
    for _ in range(20):
        d = case_params(rng)
        two.p[:] = one.p[:] = pack(d)
        u2 = two.solve().u.copy()
        u0 = one.solve().u.copy()
        J = d["J"]
        np.testing.assert_allclose(J @ u2, J @ u0, atol=1e-5 * (1 + np.abs(J @ u0).max()))
        cost2 = 0.5 * TS**2 * u2 @ u2 + TS * d["dq"] @ u2
        cost0 = 0.5 * TS**2 * u0 @ u0 + TS * d["dq"] @ u0
        assert cost2 <= cost0 + 1e-12
        ax, lb, ub = two.row_activity()
        assert np.all(ax <= ub + 1e-6 * (1 + np.abs(ax))) and np.all(ax >= lb - 1e-6)


@pytest.mark.parametrize("backend", BACKENDS)
def test_conflicting_wall_rows_are_relaxed_and_reported_with_tags(backend: str) -> None:
    qp = TwoStageQP(case_spec(), backend=backend)
    rng = np.random.default_rng(2)
    d = case_params(rng)
    d["E"][1] = -d["E"][0]
    d["f"][1] = -d["f"][0] - 0.5  # rows 0 and 1 cannot both hold: e·u ≤ f0 and e·u ≥ f0 + 0.5
    qp.p[:] = pack(d)
    res = qp.solve()
    assert res.status == "relaxed" and res.infeasible and not res.fallback
    assert [(b.name, b.tag) for b in res.relaxed] == [("walls", (3, 14))]
    (blk,) = res.relaxed
    assert set(blk.rows) <= {0, 1}
    assert blk.slack == pytest.approx(0.5, abs=1e-4)  # ℓ1-exact: the total violation is minimal
    wall = qp.row_slice("walls")
    assert res.slack[wall].sum() == pytest.approx(0.5, abs=1e-4)
    ax, lb, ub = qp.row_activity()
    torque = qp.row_slice("torque")
    assert np.all(ax[torque] <= ub[torque] + 1e-6) and np.all(ax[torque] >= lb[torque] - 1e-6)
    assert np.all(res.u >= -20 - 1e-9) and np.all(res.u <= 20 + 1e-9)
    # The next feasible cycle clears the report.
    qp.p[:] = pack(case_params(rng))
    res = qp.solve()
    assert res.status == "optimal" and res.relaxed == () and not res.slack.any()


@pytest.mark.parametrize("backend", BACKENDS)
def test_infeasible_hard_rows_brake_with_clipped_fallback_never_nan(backend: str) -> None:
    qp = TwoStageQP(case_spec(), backend=backend)
    rng = np.random.default_rng(4)
    d = case_params(rng)
    d["tm"] = -np.ones(N)  # empty torque interval: hard rows infeasible
    d["dq"] = np.linspace(-1, 1, N)
    qp.p[:] = pack(d)
    res = qp.solve()
    assert res.status == "fallback" and res.fallback and res.stage2 == "skipped"
    np.testing.assert_allclose(res.u, np.clip(-d["dq"] / TS, -20, 20))
    d = case_params(rng)
    d["a"][0] = np.nan
    d["dq"][2] = np.nan
    qp.p[:] = pack(d)
    res = qp.solve()
    assert res.status == "fallback"
    assert np.all(np.isfinite(res.u))


def test_buffers_survive_garbage_collection() -> None:
    def make() -> TwoStageQP:
        return TwoStageQP(case_spec(), backend=BACKENDS[-1])

    qp = make()
    gc.collect()
    rng = np.random.default_rng(5)
    ps = [pack(case_params(rng)) for _ in range(5)]
    first = []
    for p in ps:
        qp.p[:] = p
        first.append(qp.solve().u.copy())
        gc.collect()
    for p, u in zip(ps, first, strict=True):
        gc.collect()
        qp.p[:] = p
        np.testing.assert_allclose(qp.solve().u, u, atol=1e-9)


def test_unknown_backend_lists_available_names() -> None:
    with pytest.raises(SolverError, match="available: qpoases"):
        TwoStageQP(case_spec(), backend="no-such-solver")


def test_layout_and_data_shapes() -> None:
    qp = TwoStageQP(case_spec(), backend=BACKENDS[0])
    assert [(b.name, b.start, b.stop, b.hard) for b in qp.blocks] == [
        ("torque", 0, N, True),
        ("walls", N, N + NE, False),
    ]
    qp.p[:] = pack(case_params(np.random.default_rng(6)))
    qp.solve()
    d = qp.data()
    assert d["A"].shape == (N + NE, N) and d["H"].shape == (N, N)
    np.testing.assert_allclose(d["H"], d["H"].T)


def test_priority_decides_which_conflicting_block_gives_way() -> None:
    """Two single-row blocks that cannot both hold: the one with the lower priority yields."""
    u = ca.SX.sym("u", 2)
    p = ca.SX.sym("p", 1)
    e = ca.SX([[1.0, 0.0]])

    def solve(prio_a: float, prio_b: float) -> set[str]:
        spec = QPSpec(
            u=u, p=p, H=ca.SX.eye(2), g=ca.SX.zeros(2), lbu=-10 * ca.SX.ones(2),
            ubu=10 * ca.SX.ones(2),
            blocks=[RowBlock("a", e, ca.SX(1.0), ca.SX(ca.inf), priority=prio_a),
                    RowBlock("b", e, ca.SX(-ca.inf), ca.SX(-1.0), priority=prio_b)],
            H2=ca.SX.eye(2), g2=ca.SX.zeros(2), keep=ca.SX(0, 2), u_fallback=ca.SX.zeros(2),
        )  # fmt: skip
        qp = TwoStageQP(spec, backend="daqp", second_stage=False, jit="off")
        res = qp.solve()
        assert res.status == "relaxed"
        return {b.name for b in res.relaxed}

    assert solve(100.0, 1.0) == {"b"}
    assert solve(1.0, 100.0) == {"a"}


@pytest.mark.parametrize("penalty", [1e2, 1.0])
def test_relaxed_qp_of_a_pushed_arm_at_a_wall_is_solved_not_fallen_back(penalty: float) -> None:
    """Stage-1 data of a recorded cycle (case study, 51 N push, the `within` errors): a joint
    braking at its limit, the image point at the border, the TCP 2 mm from the wall. The rows
    cannot all hold, so the relaxed QP must answer; with the old penalty (1e4, ρ ≈ 2.5e8)
    qpOASES stopped with "premature homotopy termination" and the run braked blind to its
    walls. The answer keeps the hard torque rows and the wall rows."""
    d = np.load(Path(__file__).parents[1] / "data" / "relaxed_pushed_wall.npz")
    n, m = d["H"].shape[0], d["A"].shape[0]
    u = ca.SX.sym("u", n)
    Hs, gs = ca.SX.sym("H", n, n), ca.SX.sym("g", n)
    As, lbs, ubs = ca.SX.sym("A", m, n), ca.SX.sym("lb", m), ca.SX.sym("ub", m)
    lbu, ubu = ca.SX.sym("lbu", n), ca.SX.sym("ubu", n)
    p = ca.vertcat(ca.vec(Hs), gs, ca.vec(As), lbs, ubs, lbu, ubu)
    layout = [("torque limits", 0, 7, True, 1.0), ("task velocity", 7, 13, False, 1.0),
              ("task acceleration", 13, 19, False, 1.0), ("walls", 19, 21, False, 100.0),
              ("keep_visible", 21, 23, False, 10.0)]  # fmt: skip
    blocks = [
        RowBlock(name, As[a:b, :], lbs[a:b], ubs[a:b], hard=hard, priority=prio, tag=name)
        for name, a, b, hard, prio in layout
    ]
    spec = QPSpec(
        u=u, p=p, H=Hs, g=gs, lbu=lbu, ubu=ubu, blocks=blocks, H2=ca.SX.eye(n),
        g2=ca.SX.zeros(n), keep=ca.SX(0, n), u_fallback=ca.SX.zeros(n),
    )  # fmt: skip
    qp = TwoStageQP(spec, second_stage=False, jit="off", penalty=penalty)
    qp.p[:] = np.concatenate([np.asarray(d[k]).ravel(order="F") for k in
                              ("H", "g", "A", "lb", "ub", "lbu", "ubu")])  # fmt: skip
    res = qp.solve()
    assert res.status == "relaxed", res.status
    ax = d["A"] @ res.u
    assert np.all(ax[:7] >= d["lb"][:7] - 1e-6) and np.all(ax[:7] <= d["ub"][:7] + 1e-6)
    assert np.all(res.u >= d["lbu"] - 1e-9) and np.all(res.u <= d["ubu"] + 1e-9)
    relaxed = {b.name for b in res.relaxed}
    assert relaxed and "walls" not in relaxed  # the lowest priorities give way, not the walls
    assert np.all(ax[19:21] >= d["lb"][19:21] - 1e-6)
