"""Robust bounds of section 5 against brute force over the error box (eqs. (20)–(27), (29))."""

from __future__ import annotations

import itertools

import casadi as ca
import numpy as np
import pytest

from reactive_dsl.control.robust import (
    evaluate_numeric,
    invariant_phi,
    robust_accel_bounds_np,
    robust_lower_accel,
    robust_lower_accel_np,
    robust_torque_bounds,
    robust_upper_accel,
    robust_upper_accel_np,
    robust_velocity_lower_accel_np,
    robust_velocity_upper_accel_np,
)

N_STATES = 400
N_ERRORS = 10_000


def _phi(p: np.ndarray, dp: np.ndarray, p_max: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Eq. (18) in plain numpy (independent of the CasADi code under test)."""
    return p + np.maximum(dp, 0.0) ** 2 / (2.0 * b) - p_max


def _cases(rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
    """Random constraint parameters and measured states near, on and beyond the boundary.

    Half of the cases are at metre scale (walls), half at pixel scale (image features).
    """
    scale = np.where(rng.random(n) < 0.5, 1.0, 500.0)
    a_max = rng.uniform(0.5, 30.0, n) * scale
    Ts = rng.choice([0.001, 0.004, 0.01], n)
    c = {
        "p_max": rng.uniform(-1.0, 1.0, n) * scale,
        "ddp_max": a_max,
        "Ts": Ts,
        "delta_p": rng.uniform(0.0, 4e-3, n) * scale,
        "delta_dp": rng.uniform(0.0, 4e-2, n) * scale,
        "v_p": rng.uniform(0.0, 2e-3, n) * scale,
        "v_dp": rng.uniform(0.0, 2e-2, n) * scale,
        "delta_ddp": rng.uniform(0.0, 0.3, n) * a_max,
    }
    dp = rng.uniform(-1.0, 1.5, n) * scale
    b = a_max - c["delta_ddp"]
    # Distance from the stopping point to the bound: mostly small, some negative (outside).
    stop_gap = rng.uniform(-0.01, 0.05, n) * scale
    c["dp"] = dp
    c["p"] = c["p_max"] - stop_gap - np.maximum(dp, 0.0) ** 2 / (2.0 * b)
    return c


def _error_samples(rng: np.random.Generator, n: int) -> np.ndarray:
    """Unit error samples in [-1, 1]^5 (Δp, Δṗ, v_p, v_ṗ, Δp̈): all 32 corners, then uniform."""
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=5)))
    return np.vstack([corners, rng.uniform(-1.0, 1.0, (n - len(corners), 5))])


def _next_phi(c: dict[str, np.ndarray], a: np.ndarray, e: np.ndarray) -> np.ndarray:
    """φ of the real next state (20) for commanded ``a`` (S,) and unit errors ``e`` (E, 5).

    Returns shape (S, E); the set counts on the braking p̈_max − Δp̈_max (eq. (23)).
    """
    col = {k: v[:, None] for k, v in c.items()}
    dlt_p = e[None, :, 0] * col["delta_p"]
    dlt_dp = e[None, :, 1] * col["delta_dp"]
    v_p = e[None, :, 2] * col["v_p"]
    v_dp = e[None, :, 3] * col["v_dp"]
    a_real = a[:, None] + e[None, :, 4] * col["delta_ddp"]
    Ts = col["Ts"]
    p_next = col["p"] + dlt_p + Ts * (col["dp"] + dlt_dp) + 0.5 * Ts**2 * a_real + v_p
    dp_next = col["dp"] + dlt_dp + Ts * a_real + v_dp
    return _phi(p_next, dp_next, col["p_max"], col["ddp_max"] - col["delta_ddp"])


def _upper(c: dict[str, np.ndarray]) -> np.ndarray:
    return robust_upper_accel_np(
        c["p"],
        c["dp"],
        c["p_max"],
        c["ddp_max"],
        c["Ts"],
        c["delta_p"],
        c["delta_dp"],
        c["v_p"],
        c["v_dp"],
        c["delta_ddp"],
    )


def _bisect_exact(c: dict[str, np.ndarray], corners: np.ndarray) -> np.ndarray:
    """Exact eq. (22)/(23): largest admissible a such that every error-box corner lands in 𝒮.

    The set (19) is convex, so the image of the error box lies in it iff its corners do.
    """
    a_max = c["ddp_max"]

    def ok(a: np.ndarray) -> np.ndarray:
        return np.all(_next_phi(c, a, corners) <= 0.0, axis=1)

    lo, hi = -a_max.copy(), a_max.copy()
    feasible_lo, feasible_hi = ok(lo), ok(hi)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        good = ok(mid)
        lo = np.where(good, mid, lo)
        hi = np.where(good, hi, mid)
    exact = np.where(feasible_hi, a_max, lo)
    return np.where(feasible_lo, exact, -a_max)


def test_upper_bound_holds_for_every_error_and_is_not_conservative() -> None:
    rng = np.random.default_rng(1)
    c = _cases(rng, N_STATES)
    errors = _error_samples(rng, N_ERRORS)
    a_sup = _upper(c)
    assert np.all(np.isfinite(a_sup))

    exact = _bisect_exact(c, errors[:32])
    feasible = exact > -c["ddp_max"]
    assert 0.2 * N_STATES < feasible.sum() < N_STATES, "the cases must mix feasible/infeasible"

    # Not violated: every sampled real evolution (20) stays in the set (19).
    phi = _next_phi(c, a_sup, errors)
    scale = np.abs(c["p_max"]) + 1.0
    worst = (phi.max(axis=1) / scale)[feasible]
    assert worst.max() <= 1e-12, f"worst normalised φ(k+1) = {worst.max():.3e}"

    # Exact: closed form equals the bisection answer (neither above nor below by > 1e-6).
    gap = a_sup - exact
    assert np.abs(gap).max() <= 1e-6, f"max |closed form - bisection| = {np.abs(gap).max():.3e}"
    # Where nothing is admissible the bound is the most braking command.
    np.testing.assert_array_equal(a_sup[~feasible], -c["ddp_max"][~feasible])


def test_lower_bound_holds_for_every_error() -> None:
    """p ≥ p_min, simulated directly (not through the mirror used by the implementation)."""
    rng = np.random.default_rng(2)
    c = _cases(rng, N_STATES)
    # The same geometry seen from the other side: the bound is below the state.
    p, dp, p_min = -c["p"], -c["dp"], -c["p_max"]
    errs = (c["delta_p"], c["delta_dp"], c["v_p"], c["v_dp"], c["delta_ddp"])
    a_inf = robust_lower_accel_np(p, dp, p_min, c["ddp_max"], c["Ts"], *errs)
    np.testing.assert_allclose(a_inf, -_upper(c), rtol=0, atol=1e-9)

    e = _error_samples(rng, N_ERRORS)
    col = {k: v[:, None] for k, v in c.items()}
    Ts = col["Ts"]
    dp_err = e[None, :, 1] * col["delta_dp"]
    a_real = a_inf[:, None] + e[None, :, 4] * col["delta_ddp"]
    p_next = (
        p[:, None]
        + e[None, :, 0] * col["delta_p"]
        + Ts * (dp[:, None] + dp_err)
        + 0.5 * Ts**2 * a_real
        + e[None, :, 2] * col["v_p"]
    )
    dp_next = dp[:, None] + dp_err + Ts * a_real + e[None, :, 3] * col["v_dp"]
    b = col["ddp_max"] - col["delta_ddp"]
    phi_lower = p_min[:, None] - p_next + np.minimum(dp_next, 0.0) ** 2 / (2 * b)
    feasible = a_inf < c["ddp_max"]
    assert feasible.sum() > 0.2 * N_STATES
    worst = phi_lower.max(axis=1) / (np.abs(p_min) + 1.0)
    assert worst[feasible].max() <= 1e-12


def _nominal_reference(p, dp, p_max, a_max, Ts):  # type: ignore[no-untyped-def]
    """Textbook largest root of φ(A π + B a) = 0 (zero errors), written independently."""
    A = Ts**2 / (2 * a_max)
    B = 0.5 * Ts**2 + Ts * dp / a_max
    C = p + Ts * dp + dp**2 / (2 * a_max) - p_max
    disc = np.maximum(B**2 - 4 * A * C, 0.0)
    a_quad = (-B + np.sqrt(disc)) / (2 * A)
    a_lin = 2 * (p_max - p - Ts * dp) / Ts**2
    quad_valid = (dp + Ts * a_quad >= 0) & (B**2 - 4 * A * C >= 0)
    a = np.where(quad_valid, a_quad, a_lin)
    return np.clip(a, -a_max, a_max)


def test_zero_errors_give_the_nominal_bound() -> None:
    rng = np.random.default_rng(3)
    c = _cases(rng, 20_000)
    args = (c["p"], c["dp"], c["p_max"], c["ddp_max"], c["Ts"])
    robust_zero = robust_upper_accel_np(*args, 0.0, 0.0, 0.0, 0.0, 0.0)
    np.testing.assert_array_equal(robust_zero, robust_upper_accel_np(*args))
    reference = _nominal_reference(*args)
    # The textbook form loses digits to cancellation; compare at that precision.
    tol = 1e-7 * c["ddp_max"]
    assert np.all(np.abs(robust_zero - reference) <= tol)


def test_errors_make_the_bound_more_conservative() -> None:
    rng = np.random.default_rng(4)
    c = _cases(rng, 5_000)
    nominal = robust_upper_accel_np(c["p"], c["dp"], c["p_max"], c["ddp_max"], c["Ts"])
    robust = _upper(c)
    assert np.all(robust <= nominal + 1e-12)
    interior = np.abs(nominal) < c["ddp_max"]
    assert interior.sum() > 200
    assert np.all(robust[interior] < nominal[interior])


def test_velocity_bound_against_brute_force() -> None:
    rng = np.random.default_rng(5)
    n = N_STATES
    scale = np.where(rng.random(n) < 0.5, 1.0, 500.0)
    dp_max = rng.uniform(0.1, 2.0, n) * scale
    dp = dp_max - rng.uniform(-0.05, 0.3, n) * scale
    Ts = rng.choice([0.001, 0.004, 0.01], n)
    a_max = rng.uniform(1.0, 30.0, n) * scale
    d_dp = rng.uniform(0.0, 0.03, n) * scale
    v_dp = rng.uniform(0.0, 0.03, n) * scale
    d_a = rng.uniform(0.0, 0.3, n) * a_max
    a_sup = robust_velocity_upper_accel_np(dp, dp_max, Ts, d_dp, v_dp, d_a, a_max)

    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))
    errors = np.vstack([corners, rng.uniform(-1, 1, (N_ERRORS - 8, 3))])

    def next_dp(a: np.ndarray, e: np.ndarray) -> np.ndarray:  # eq. (26)
        a_real = a[:, None] + e[None, :, 2] * d_a[:, None]
        noise = e[None, :, 0] * d_dp[:, None] + e[None, :, 1] * v_dp[:, None]
        return dp[:, None] + noise + Ts[:, None] * a_real

    lo, hi = -a_max.copy(), a_max.copy()
    feas_lo = np.all(next_dp(lo, corners) <= dp_max[:, None], axis=1)
    feas_hi = np.all(next_dp(hi, corners) <= dp_max[:, None], axis=1)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        good = np.all(next_dp(mid, corners) <= dp_max[:, None], axis=1)
        lo, hi = np.where(good, mid, lo), np.where(good, hi, mid)
    exact = np.where(feas_lo, np.where(feas_hi, a_max, lo), -a_max)
    assert 0.1 * n < (exact > -a_max).sum() < n
    assert np.abs(a_sup - exact).max() <= 1e-6
    excess = (next_dp(a_sup, errors) - dp_max[:, None]).max(axis=1)[exact > -a_max]
    assert excess.max() <= 1e-9 * scale.max()

    a_inf = robust_velocity_lower_accel_np(-dp, -dp_max, Ts, d_dp, v_dp, d_a, a_max)
    np.testing.assert_allclose(a_inf, -a_sup, atol=1e-12)
    # Unclipped by default: the linear bound of eq. (27) itself.
    free = robust_velocity_upper_accel_np(dp, dp_max, Ts)
    np.testing.assert_allclose(free, (dp_max - dp) / Ts, rtol=1e-12)


def test_two_sided_box_is_never_empty() -> None:
    rng = np.random.default_rng(6)
    n = 20_000
    width = rng.uniform(0.0, 0.02, n)
    p = rng.uniform(-0.05, 0.07, n)
    dp = rng.uniform(-2.0, 2.0, n)
    lo, hi = robust_accel_bounds_np(p, dp, 0.0, width, 10.0, 0.004, 1e-3, 1e-2, 1e-3, 1e-2, 1.0)
    assert np.all(lo <= hi)
    assert np.all(np.abs(lo) <= 10.0) and np.all(np.abs(hi) <= 10.0)
    # Where the two one-sided bounds do not cross the box is exactly theirs.
    up = robust_upper_accel_np(p, dp, width, 10.0, 0.004, 1e-3, 1e-2, 1e-3, 1e-2, 1.0)
    down = robust_lower_accel_np(p, dp, 0.0, 10.0, 0.004, 1e-3, 1e-2, 1e-3, 1e-2, 1.0)
    ok = down <= up
    assert 0 < ok.sum() < n
    np.testing.assert_array_equal(hi[ok], up[ok])
    np.testing.assert_array_equal(lo[ok], down[ok])


def test_no_nan_for_any_finite_input() -> None:
    rng = np.random.default_rng(7)
    n = 50_000

    def signed_logs(lo: float, hi: float) -> np.ndarray:
        return rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(lo, hi, n)

    p, dp = signed_logs(-12, 12), signed_logs(-12, 12)
    p_max = np.where(rng.random(n) < 0.1, np.finfo(float).max, signed_logs(-12, 12))
    a_max = np.where(rng.random(n) < 0.05, 0.0, 10.0 ** rng.uniform(-6, 6, n))
    Ts = np.where(rng.random(n) < 0.05, 0.0, 10.0 ** rng.uniform(-6, 0, n))
    errs = [10.0 ** rng.uniform(-12, 6, n) for _ in range(5)]
    for value in (
        robust_upper_accel_np(p, dp, p_max, a_max, Ts, *errs),
        robust_lower_accel_np(p, dp, -p_max, a_max, Ts, *errs),
        *robust_accel_bounds_np(p, dp, -p_max, p_max, a_max, Ts, *errs),
        robust_velocity_upper_accel_np(dp, p_max, Ts, *errs[:3]),
        robust_velocity_upper_accel_np(dp, p_max, Ts, *errs[:3], a_max),
    ):
        assert np.all(np.isfinite(value))


def test_symbolic_rows_match_numeric_wrappers() -> None:
    """The SX graph (vectorised over rows) gives the numbers the wrappers give."""
    rng = np.random.default_rng(8)
    c = _cases(rng, 7)
    p, dp = ca.SX.sym("p", 7), ca.SX.sym("dp", 7)
    rows = robust_upper_accel(
        p,
        dp,
        c["p_max"],
        c["ddp_max"],
        c["Ts"],
        c["delta_p"],
        c["delta_dp"],
        c["v_p"],
        c["v_dp"],
        c["delta_ddp"],
    )
    f = ca.Function("rows", [p, dp], [rows])
    np.testing.assert_allclose(np.asarray(f(c["p"], c["dp"])).ravel(), _upper(c), rtol=1e-14)
    # Plain floats work too.
    assert float(robust_upper_accel(0.0, 0.0, 1.0, 10.0, 0.004)) == pytest.approx(10.0)
    assert float(robust_lower_accel(0.0, 0.0, -1.0, 10.0, 0.004)) == pytest.approx(-10.0)
    assert float(invariant_phi(0.5, 1.0, 1.0, 1.0)) == pytest.approx(0.0)


def test_friction_robust_torque_rows() -> None:
    """Eq. (29): |B u + h + τ_f| ≤ τ_max for every friction in [τ_f,min, τ_f,max]."""
    rng = np.random.default_rng(9)
    tau_max = rng.uniform(10, 100, 7)
    f_lo = rng.uniform(-5, 1, 7)
    f_hi = f_lo + rng.uniform(0, 4, 7)
    lo, hi = robust_torque_bounds(tau_max, f_lo, f_hi)
    for bu_h in (lo, hi):
        for tau_f in (f_lo, f_hi):
            assert np.all(np.abs(bu_h + tau_f) <= tau_max + 1e-12)
    # And the rows are tight: one more newton metre beyond either side violates it.
    assert np.all(hi + 1.0 + f_hi > tau_max)
    assert np.all(lo - 1.0 + f_lo < -tau_max)
    # Exact friction reduces to the plain limit shifted by the friction.
    lo0, hi0 = robust_torque_bounds(tau_max, f_lo, f_lo)
    np.testing.assert_allclose(hi0 - lo0, 2 * tau_max)


def test_command_bound_beyond_the_sets_braking() -> None:
    """``ddp_cmd_max`` only widens the most braking command (a state pushed out of the set);
    inside the set the bound is the one of the set's own braking."""
    rng = np.random.default_rng(7)
    c = _cases(rng, N_STATES)
    args = [c[k] for k in ("p", "dp", "p_max", "ddp_max", "Ts", "delta_p", "delta_dp", "v_p",
                           "v_dp", "delta_ddp")]  # fmt: skip
    plain = robust_upper_accel_np(*args)
    wide = evaluate_numeric(robust_upper_accel, 1, *args, 3.0 * c["ddp_max"])
    inside = plain > -c["ddp_max"]
    np.testing.assert_allclose(wide[inside], plain[inside], rtol=0, atol=1e-9)
    assert np.all(wide <= c["ddp_max"] + 1e-12)  # never more towards the bound than p̈_max
    # outside and moving towards the bound: it brakes harder, never beyond a one-cycle stop
    v0 = c["dp"] + c["delta_dp"] + c["v_dp"]
    rushing = ~inside & (v0 / c["Ts"] > 1.01 * c["ddp_max"])
    assert rushing.sum() > 10
    assert np.all(wide[rushing] < -c["ddp_max"][rushing])
    floor = np.maximum(c["ddp_max"], np.minimum(3.0 * c["ddp_max"], v0 / c["Ts"]))
    assert np.all(wide >= -floor - 1e-9)
    np.testing.assert_allclose(wide[~rushing], plain[~rushing], rtol=0, atol=1e-9)
