"""Parametric two-stage QP over the joint accelerations ``u`` (eqs. (8)–(12)), built once.

The compiler hands over CasADi SX expressions of one flat parameter vector ``p``; this module
turns them into a handful of :class:`casadi.Function` objects **once** and re-solves them every
control cycle through the zero-copy ``Function.buffer()`` path (see PITFALLS: numpy-argument
calls cost ~90 µs, the buffer path costs about what the C code costs), compiled to machine
code together when a C compiler is present (:mod:`reactive_dsl.control.jit`):

* a *data* Function ``p -> (H, g, A, lb, ub, lbu, ubu)`` whose output arrays **are** the input
  arrays of the stage-1 conic Function (no copy in between);
* stage 1 (eq. (8)): ``min ½ uᵀHu + gᵀu  s.t.  lbu ≤ u ≤ ubu,  lb ≤ A u ≤ ub``;
* if stage 1 fails (solver status, NaN, or a numerical check of the solution against the rows),
  the *relaxed* stage 1: every non-hard row gets an exact ℓ1 slack penalty, hard rows and the
  box stay (issue 4, item 4); if that fails too, ``u = clip(u_fallback, lbu, ubu)``;
* stage 2 (eq. (12), redundancy): a **lexicographic second QP**
  ``min ½ uᵀH2u + g2ᵀu  s.t.  |keep·u − keep·u⁰| ≤ ε,  lbu ≤ u ≤ ubu,
  min(lb, Au⁰) ≤ A u ≤ max(ub, Au⁰)``; the rows are widened to contain ``A u⁰`` so that ``u⁰``
  is always feasible for stage 2 (it matters after a relaxed stage 1), and the equality
  ``keep·u = keep·u⁰`` is relaxed by a tiny ε because qpOASES' homotopy stops prematurely on
  exact equality rows (PITFALLS). If stage 2 fails, ``u⁰`` is kept. The single-QP alternative
  (a small null-space weight added to stage 1) is measured in ``benchmarks/bench_qp.py``.

The solution is never NaN: every solver answer is checked before it is used.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from reactive_dsl.control.jit import compile_functions
from reactive_dsl.errors import SolverError

__all__ = [
    "QPResult",
    "QPSpec",
    "RelaxedBlock",
    "RowBlock",
    "RowLayout",
    "TwoStageQP",
    "available_backends",
]

#: Solver options per CasADi conic plugin that gives correct answers on our test set
#: (random feasible QPs, infeasible rows, 7 × 43 case-study-shaped problems). Plugins left out
#: were measured wrong or unusable; see ``benchmarks/bench_qp.py`` (``--all``) and PITFALLS.
_BACKEND_OPTIONS: dict[str, dict[str, Any]] = {
    "qpoases": {"printLevel": "none"},
    "daqp": {},
}

#: Plugins not offered, with the reason (shown in the unknown-backend error). Stage-1 answers of
#: osqp, proxqp and highs matched DAQP to ~2e-7 in ``bench_qp.py --all``, but their relaxed and
#: stage-2 behaviour is not validated yet.
REJECTED_BACKENDS: dict[str, str] = {
    "hpipm": "wrong answers or segfaults through Function.buffer() on dense QPs",
    "osqp": "first-order method, prints unless silenced; relaxed/stage 2 not validated",
    "proxqp": "relaxed/stage 2 not validated",
    "highs": "relaxed/stage 2 not validated",
    "qrqp": "reported failure on almost every case-study cycle",
    "ipqp": "occasional failures, ~1e-7 answers",
}

#: Plugins never probed: loading them prints licence warnings on machines without them.
_NEVER_PROBE = frozenset({"cplex", "gurobi"})

_INF = float("inf")
_LIBC = ctypes.CDLL(None)


def available_backends() -> list[str]:
    """Names of the QP backends usable on this machine (CasADi conic plugins that load).

    Only plugins in the validated list are probed (never cplex/gurobi, which print warnings).

    Returns:
        Backend names, default (``"qpoases"``) first.
    """
    names = []
    for name in _BACKEND_OPTIONS:
        if name in _NEVER_PROBE:
            continue
        try:
            if ca.has_conic(name):
                names.append(name)
        except RuntimeError:
            continue
    return names


@dataclass(frozen=True)
class RowBlock:
    """A named block of linear rows ``lb ≤ A u ≤ ub`` (one DSL modifier or family member).

    Attributes:
        name: Human-readable name, e.g. ``"wall y>=0.2 [elbow]"``.
        A: Row matrix, SX of ``p``, shape (m, n) in the row's units per rad/s².
        lb: Lower bounds, SX of ``p``, shape (m, 1); may contain ``-inf``.
        ub: Upper bounds, SX of ``p``, shape (m, 1); may contain ``+inf``.
        hard: Hard rows are never relaxed (joint invariant bounds, torque limits).
        tag: Opaque payload (the DSL span), returned in reports.
        priority: Weight of the block's ℓ1 penalty in the relaxed stage 1, relative to 1: a
            block with a higher priority gives way only after the lower ones could not help
            (a wall before a task bound).
    """

    name: str
    A: ca.SX
    lb: ca.SX
    ub: ca.SX
    hard: bool = False
    tag: Any = None
    priority: float = 1.0


@dataclass(frozen=True)
class QPSpec:
    """Symbolic description of the two-stage QP (eqs. (8), (10), (12)).

    Attributes:
        u: Decision variable symbol (joint accelerations, rad/s²), shape (n, 1).
        p: Flat parameter symbol, shape (n_p, 1).
        H: Stage-1 Hessian, SX of ``p``, shape (n, n), PSD (regularised here).
        g: Stage-1 gradient, SX of ``p``, shape (n, 1).
        lbu: Hard lower box on ``u`` (joint invariant bounds, eq. (3)), shape (n, 1).
        ubu: Hard upper box on ``u``, shape (n, 1).
        blocks: Linear row blocks.
        H2: Stage-2 Hessian (eq. (12), e.g. ``Ts² W``), shape (n, n).
        g2: Stage-2 gradient (e.g. ``Ts W q̇``), shape (n, 1).
        keep: Rows whose value ``keep @ u⁰`` stage 2 preserves (task Jacobian), shape (k, n).
        u_fallback: Braking acceleration used when even the relaxed QP fails, shape (n, 1);
            clipped to the box.
    """

    u: ca.SX
    p: ca.SX
    H: ca.SX
    g: ca.SX
    lbu: ca.SX
    ubu: ca.SX
    blocks: Sequence[RowBlock]
    H2: ca.SX
    g2: ca.SX
    keep: ca.SX
    u_fallback: ca.SX


@dataclass(frozen=True)
class RowLayout:
    """Where a block's rows sit in the stacked row vector ``A u`` (for explain/trace)."""

    name: str
    tag: Any
    start: int
    stop: int
    hard: bool


@dataclass(frozen=True)
class RelaxedBlock:
    """A block whose rows were violated by the relaxed stage-1 solution.

    Attributes:
        name: Block name.
        tag: Block tag (DSL span).
        rows: Indices of the violated rows inside the block.
        slack: Largest violation of the block's rows, in the rows' own units.
    """

    name: str
    tag: Any
    rows: tuple[int, ...]
    slack: float


#: Status values of :attr:`QPResult.status`.
OPTIMAL = "optimal"
RELAXED = "relaxed"
FALLBACK = "fallback"
#: Status values of :attr:`QPResult.stage2`.
STAGE2_OK = "ok"
STAGE2_FAILED = "failed"
STAGE2_SKIPPED = "skipped"


@dataclass(slots=True, eq=False)
class QPResult:
    """Result of :meth:`TwoStageQP.solve`; one object per QP, overwritten by every solve.

    Attributes:
        u: Joint accelerations, shape (n,), rad/s² (a view of the solver's own array: copy it
            if you keep it past the next solve).
        status: ``"optimal"`` (stage 1 solved as posed), ``"relaxed"`` (non-hard rows relaxed),
            or ``"fallback"`` (``clip(u_fallback, lbu, ubu)``).
        stage2: ``"ok"``, ``"failed"`` (``u⁰`` kept) or ``"skipped"``.
        relaxed: Blocks relaxed in this solve (empty unless ``status == "relaxed"``).
        slack: Violation of each row by ``u``, shape (m,), rows' units (zero unless relaxed).
        fallback: True when the braking fallback was used.
        t_data_ns: Time to evaluate the QP data, ns.
        t_stage1_ns: Time of stage 1 including check, relaxation and fallback, ns.
        t_stage2_ns: Time of stage 2 (its data, solve and check), ns.
    """

    u: np.ndarray
    slack: np.ndarray
    status: str = OPTIMAL
    stage2: str = STAGE2_SKIPPED
    relaxed: tuple[RelaxedBlock, ...] = ()
    fallback: bool = False
    t_data_ns: int = 0
    t_stage1_ns: int = 0
    t_stage2_ns: int = 0

    @property
    def infeasible(self) -> bool:
        """True when stage 1 could not be solved as posed (counts ``qp_infeasible_cycles``)."""
        return self.status != OPTIMAL


@contextlib.contextmanager
def _quiet_fd1() -> Iterator[None]:
    """Silence stdout, C-level and Python-level (qpOASES prints its licence banner when a
    solver is created).

    CasADi sends its plugins' output through Python's ``sys.stdout``; under a terminal's
    progress bar that is rich's proxy, which held the banner and printed it after the file
    descriptor was restored (seen twice per ``rtask run`` on a terminal, never when piped).
    So ``sys.stdout`` is swapped for a sink as well as file descriptor 1.
    """
    sys.stdout.flush()
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        fd = 1
    saved = os.dup(fd)
    devnull = os.open(os.devnull, os.O_WRONLY)
    saved_py = sys.stdout
    sink = open(os.devnull, "w", encoding="utf-8")  # noqa: SIM115 (closed below)
    try:
        os.dup2(devnull, fd)
        sys.stdout = sink
        yield
    finally:
        sys.stdout = saved_py
        sink.close()
        _LIBC.fflush(None)  # C stdio buffers the banner; flush it into /dev/null
        os.dup2(saved, fd)
        os.close(saved)
        os.close(devnull)


class _Bound:
    """A CasADi Function with its ``buffer()`` and the numpy arrays bound to it.

    Holds Python references to the buffer and every bound array: the trigger does not keep
    them alive and a collected buffer segfaults (PITFALLS).
    """

    def __init__(self, fn: ca.Function) -> None:
        self.fn = fn
        self.buf, self.trigger = fn.buffer()
        self.arrays: dict[tuple[str, int], np.ndarray] = {}

    def arg(self, i: int, arr: np.ndarray | None = None) -> np.ndarray:
        """Bind (or allocate and bind) input ``i``; returns the bound flat array."""
        return self._bind("arg", i, arr, self.fn.sparsity_in(i).nnz())

    def res(self, i: int, arr: np.ndarray | None = None) -> np.ndarray:
        """Bind (or allocate and bind) output ``i``; returns the bound flat array."""
        return self._bind("res", i, arr, self.fn.sparsity_out(i).nnz())

    def renew(self, fn: ca.Function) -> None:
        """Swap in ``fn`` (a new instance of the same Function) with a new buffer, the same
        arrays bound: a solver built anew starts cold, with no memory of earlier calls."""
        self.fn = fn
        self.buf, self.trigger = fn.buffer()
        for (kind, i), arr in self.arrays.items():
            if arr.size:
                (self.buf.set_arg if kind == "arg" else self.buf.set_res)(i, memoryview(arr))

    def _bind(self, kind: str, i: int, arr: np.ndarray | None, nnz: int) -> np.ndarray:
        if arr is None:
            arr = np.zeros(nnz)
        if arr.dtype != np.float64 or not arr.flags.c_contiguous or arr.size != nnz:
            raise SolverError(f"internal: buffer {kind} {i} of {self.fn.name()} needs {nnz} floats")
        self.arrays[(kind, i)] = arr
        if nnz:
            (self.buf.set_arg if kind == "arg" else self.buf.set_res)(i, memoryview(arr))
        return arr


#: Public name of the zero-copy Function wrapper, for other per-cycle CasADi functions.
BoundFunction = _Bound


def _dense(x: ca.SX, shape: tuple[int, int], what: str) -> ca.SX:
    x = ca.SX(x)
    if x.shape != shape:
        if x.numel() == shape[0] * shape[1] and 1 in x.shape and 1 in shape:
            x = ca.reshape(x, shape[0], shape[1])
        else:
            raise SolverError(f"QP spec: {what} has shape {x.shape}, expected {shape}")
    return ca.densify(x)


def _normalised_cost(H: ca.SX, g: ca.SX, n: int, reg: float) -> tuple[ca.SX, ca.SX]:
    """Symmetrise, scale and regularise a PSD cost: ``(½(H + Hᵀ)/s + reg·I, g/s)``.

    ``s`` is the mean diagonal of ``H`` (1 if H is zero). Scaling leaves the minimiser
    unchanged but matters: DAQP's tolerances are absolute and it returned rows violated by
    several percent on the case study's Hessian (≈1e-6 in magnitude) until it was scaled.
    """
    Hs = 0.5 * (H + H.T)
    tr = ca.trace(Hs) / max(n, 1)
    s = ca.if_else(tr > 0, tr, 1.0)
    return ca.densify(Hs / s + reg * ca.SX.eye(n)), ca.densify(g / s)


def _check_fn(name: str, m: int, nz: int) -> ca.Function:
    """Feasibility check ``(A, lb, ub, lbx, ubx, x) -> (max scaled violation, xᵀx)``.

    Row violations are scaled by ``1 + Σ|a_ij x_j|`` and box violations by ``1 + |x_i|``; the
    second output is NaN exactly when ``x`` holds a NaN (``fmax`` would hide it).
    """
    A = ca.SX.sym("A", m, nz)
    lb = ca.SX.sym("lb", m)
    ub = ca.SX.sym("ub", m)
    lbx = ca.SX.sym("lbx", nz)
    ubx = ca.SX.sym("ubx", nz)
    x = ca.SX.sym("x", nz)
    terms = []
    if m:
        ax = ca.mtimes(A, x)
        scale = 1 + ca.mtimes(ca.fabs(A), ca.fabs(x))
        terms.append(ca.mmax(ca.fmax(lb - ax, ax - ub) / scale))
    terms.append(ca.mmax(ca.fmax(lbx - x, x - ubx) / (1 + ca.fabs(x))))
    viol = terms[0] if len(terms) == 1 else ca.fmax(terms[0], terms[1])
    return ca.Function(name, [A, lb, ub, lbx, ubx, x], [viol, ca.dot(x, x)])


class TwoStageQP:
    """Two-stage parametric QP (eqs. (8), (12)) solved through CasADi's zero-copy buffers.

    Every Function is built once here; :meth:`solve` only runs triggers and a few scalar tests.
    Write the cycle's parameters into :attr:`p` (``qp.p[:] = ...``), then call :meth:`solve`.

    Args:
        spec: The symbolic problem.
        backend: CasADi conic plugin name (see :func:`available_backends`).
        second_stage: Solve stage 2 (eq. (12)); if False, ``u = u⁰``.
        regularization: Tikhonov term ``reg·I`` added to ``H`` and ``H2`` after each is scaled
            to unit mean diagonal (so it is relative; H may be only PSD when n > m).
        feas_tol: Tolerance of the numerical solution check (scaled violation).
        keep_eps: Relative half-width ε of the stage-2 equality ``keep·u = keep·u⁰``.
        penalty: Base ℓ1 penalty weight of the relaxed QP (see :meth:`_relaxed_data`).
        slack_weight: Weight σ of the tiny quadratic slack term, relative to H's mean diagonal.
        relaxed_backend: Backend of the relaxed stage 1; default qpOASES, because DAQP (through
            CasADi) reported most relaxed QPs infeasible in our tests (n + 2·m_soft variables).
        solver_options: Extra options merged into the backend's options.
        jit: Compile the QP's SX functions to machine code: ``"auto"``, ``"on"``, ``"off"``
            (see :mod:`reactive_dsl.control.jit`); None reads ``RTASK_JIT``.

    Raises:
        SolverError: Unknown or unavailable backend, or an inconsistent spec.
    """

    def __init__(
        self,
        spec: QPSpec,
        backend: str = "qpoases",
        second_stage: bool = True,
        *,
        regularization: float = 1e-6,
        feas_tol: float = 1e-6,
        keep_eps: float = 1e-8,
        penalty: float = 1e2,
        slack_weight: float = 1.0,
        relaxed_backend: str | None = None,
        solver_options: dict[str, Any] | None = None,
        jit: str | None = None,
    ) -> None:
        avail = available_backends()
        for name in (backend, relaxed_backend):
            if name is not None and name not in avail:
                rejected = f"; not offered: {', '.join(REJECTED_BACKENDS)}"
                raise SolverError(
                    f"unknown QP backend {name!r}; available: {', '.join(avail)}{rejected}"
                )
        if relaxed_backend is None:
            relaxed_backend = "qpoases" if "qpoases" in avail else backend
        self.backend = backend
        self.relaxed_backend = relaxed_backend
        self.second_stage = second_stage
        self.feas_tol = feas_tol
        self._slack_weight = slack_weight
        self._extra_opts = dict(solver_options or {})

        u, p = spec.u, spec.p
        n, n_p = u.shape[0], p.shape[0]
        if u.shape[1] != 1 or p.shape[1] != 1:
            raise SolverError("QP spec: u and p must be column vectors")
        self.n, self.n_p = n, n_p

        # Row layout.
        layouts, A_l, lb_l, ub_l = [], [], [], []
        row = 0
        for b in spec.blocks:
            mb = ca.SX(b.A).shape[0]
            A_l.append(_dense(b.A, (mb, n), f"block {b.name!r} A"))
            lb_l.append(_dense(b.lb, (mb, 1), f"block {b.name!r} lb"))
            ub_l.append(_dense(b.ub, (mb, 1), f"block {b.name!r} ub"))
            layouts.append(RowLayout(b.name, b.tag, row, row + mb, b.hard))
            row += mb
        self.blocks: tuple[RowLayout, ...] = tuple(layouts)
        self.m = m = row
        hard_mask = np.zeros(m, dtype=bool)
        priority = np.ones(m)
        for lay, b in zip(layouts, spec.blocks, strict=True):
            hard_mask[lay.start : lay.stop] = lay.hard
            priority[lay.start : lay.stop] = b.priority
        self._hard_mask = hard_mask
        self._priority = priority
        self._soft_rows = np.flatnonzero(~hard_mask)

        A = ca.vertcat(*A_l) if m else ca.SX(0, n)
        lb = ca.vertcat(*lb_l) if m else ca.SX(0, 1)
        ub = ca.vertcat(*ub_l) if m else ca.SX(0, 1)
        H, g = _normalised_cost(
            _dense(spec.H, (n, n), "H"), _dense(spec.g, (n, 1), "g"), n, regularization
        )
        lbu = _dense(spec.lbu, (n, 1), "lbu")
        ubu = _dense(spec.ubu, (n, 1), "ubu")
        keep = ca.SX(spec.keep)
        k = keep.shape[0] if keep.numel() else 0
        keep = _dense(keep, (k, n), "keep") if k else ca.SX(0, n)
        H2, g2 = _normalised_cost(
            _dense(spec.H2, (n, n), "H2"), _dense(spec.g2, (n, 1), "g2"), n, regularization
        )
        self._sym = {"A": A, "lb": lb, "ub": ub, "H": H, "g": g, "lbu": lbu, "ubu": ubu}

        # ---- every SX Function of the QP, built here and compiled together (jit) -----------
        fns = {
            "qp_data": ca.Function(
                "qp_data",
                [p],
                [H, g, A, lb, ub, lbu, ubu, _dense(spec.u_fallback, (n, 1), "u_fb")],
            ),
            "qp_check1": _check_fn("qp_check1", m, n),
        }
        self._relax_ok = self._soft_rows.size > 0
        nz = n + 2 * self._soft_rows.size
        if self._relax_ok:
            rdata = self._relaxed_data(H, g, A, lb, ub, lbu, ubu, penalty)
            fns["qp_relaxed_data"] = ca.Function("qp_relaxed_data", [p], rdata)
            fns["qp_check_relaxed"] = _check_fn("qp_check_relaxed", m, nz)
        if second_stage:
            u0 = ca.SX.sym("u0", n)
            As, lbs, ubs = ca.SX.sym("A", m, n), ca.SX.sym("lb", m), ca.SX.sym("ub", m)
            au0 = ca.mtimes(As, u0)
            ku0 = ca.mtimes(keep, u0)
            eps = keep_eps * (1 + ca.fabs(ku0))
            A2 = ca.densify(ca.vertcat(keep, As))
            lb2 = ca.densify(ca.vertcat(ku0 - eps, ca.fmin(lbs, au0)))
            ub2 = ca.densify(ca.vertcat(ku0 + eps, ca.fmax(ubs, au0)))
            fns["qp_stage2_data"] = ca.Function(
                "qp_stage2_data", [p, u0, As, lbs, ubs], [H2, g2, A2, lb2, ub2]
            )
            fns["qp_check2"] = _check_fn("qp_check2", k + m, n)
        # the relaxed stage 1 runs only on infeasible cycles and its data grows with the square
        # of the rows (92k instructions at 119 rows): it stays in CasADi's virtual machine
        hot = [f for name, f in fns.items() if "relaxed" not in name]
        fns.update((f.name(), f) for f in compile_functions(hot, jit))
        #: True when the QP's functions run as compiled code (see :mod:`~.jit`).
        self.compiled = not fns["qp_data"].is_a("SXFunction")

        # Parameters: the caller writes here; bound as input 0 of every data Function.
        self.p = np.zeros(n_p)
        #: Each solver's bound Function and how to build it anew (for :meth:`reset`).
        self._solvers: list[tuple[_Bound, Callable[[], ca.Function]]] = []

        # ---- stage-1 data and solver --------------------------------------------------
        self._d1 = _Bound(fns["qp_data"])
        self._d1.arg(0, self.p)
        o = [self._d1.res(i) for i in range(8)]
        self._H, self._g, self._A, self._lb, self._ub, self._lbu, self._ubu, self._ufb = o
        self._S1, self._x1 = self._solver("qp_stage1", n, m, o[:7])
        self._c1 = self._checker(fns["qp_check1"], [self._A, self._lb, self._ub, *o[5:7]], self._x1)

        # ---- relaxed stage 1 --------------------------------------------------------------
        if self._relax_ok:
            self._dr = _Bound(fns["qp_relaxed_data"])
            self._dr.arg(0, self.p)
            orr = [self._dr.res(i) for i in range(7)]
            self._Sr, self._xr = self._solver("qp_relaxed", nz, m, orr, relaxed_backend)
            self._cr = self._checker(fns["qp_check_relaxed"], [orr[2], *orr[3:7]], self._xr)

        # ---- stage 2 ----------------------------------------------------------------------
        if second_stage:
            self._d2 = _Bound(fns["qp_stage2_data"])
            for i, arr in enumerate([self.p, self._x1, self._A, self._lb, self._ub]):
                self._d2.arg(i, arr)
            o2 = [self._d2.res(i) for i in range(5)] + [self._lbu, self._ubu]
            self._S2, self._x2 = self._solver("qp_stage2", n, k + m, o2)
            self._c2 = self._checker(fns["qp_check2"], [o2[2], *o2[3:7]], self._x2)

        self._u = np.zeros(n)
        self._slack = np.zeros(m)
        self._ax = np.zeros(m)
        self._act_tmp = np.zeros(m)
        self._act_hit = np.zeros(m, dtype=bool)
        self.result = QPResult(u=self._u, slack=self._slack)

    # -- construction helpers --------------------------------------------------------------

    def _solver(
        self, name: str, nz: int, m: int, inputs: list[np.ndarray], backend: str | None = None
    ) -> tuple[_Bound, np.ndarray]:
        """Create a dense conic solver and bind its h, g, a, lba, uba, lbx, ubx and x."""
        backend = backend or self.backend
        sp = {"h": ca.Sparsity.dense(nz, nz), "a": ca.Sparsity.dense(m, nz)}
        extra = self._extra_opts if backend == self.backend else {}
        opts = {**_BACKEND_OPTIONS[backend], **extra, "error_on_fail": True}

        def build() -> ca.Function:
            return ca.conic(name, backend, sp, opts)

        try:
            with _quiet_fd1():  # qpOASES prints a banner when its memory is created
                bound = _Bound(build())
        except RuntimeError as e:
            raise SolverError(f"cannot create QP backend {backend!r}: {e}") from e
        self._solvers.append((bound, build))
        for i, arr in enumerate(inputs):
            bound.arg(i, arr)
        x = bound.res(0)
        bound.res(1)  # cost
        bound.res(2)  # lam_a
        bound.res(3)  # lam_x
        return bound, x

    def _checker(
        self, fn: ca.Function, rows: list[np.ndarray], x: np.ndarray
    ) -> tuple[_Bound, np.ndarray]:
        c = _Bound(fn)
        for i, arr in enumerate([*rows, x]):
            c.arg(i, arr)
        out = np.zeros(2)
        c.res(0, out[0:1])
        c.res(1, out[1:2])
        return c, out

    def _relaxed_data(
        self,
        H: ca.SX,
        g: ca.SX,
        A: ca.SX,
        lb: ca.SX,
        ub: ca.SX,
        lbu: ca.SX,
        ubu: ca.SX,
        penalty: float,
    ) -> list[ca.SX]:
        """Relaxed stage-1 data in ``z = [u; s⁺; s⁻]``, ``s± ≥ 0`` one pair per soft row.

        Soft row ``i`` becomes ``lb_i ≤ (a_i u)/ν_i + s⁺_i − s⁻_i ≤ ub_i`` (bounds divided by
        ``ν_i = ‖a_i‖₂``, so slacks are comparable across rows), cost
        ``½uᵀHu + gᵀu + ρ Σ w_i (s⁺_i + s⁻_i) + ½σ‖s‖²`` with ``w_i`` the row's block
        priority. The ℓ1 penalty is exact (the relaxed
        optimum violates a row only when the rows cannot all hold) when ρ exceeds the largest
        multiplier of the normalised rows; over the box that multiplier is bounded by the
        cost's gradient ``G = ‖g‖∞ + ‖H‖∞·‖u‖∞,box`` divided by the conditioning of the active
        rows, so ``ρ = penalty·(1 + √n·G)`` with ``penalty = 1e2`` leaves two decades of
        margin. (It was 1e4: with ρ near 1e8 and a unit Hessian qpOASES stopped with
        "premature homotopy termination because QP is infeasible" on relaxed QPs that are
        feasible by construction, and the run fell back to braking without its walls; 26 and
        525 such cycles in two pushed episodes, none at 1e2.) σ = mean diagonal of H keeps
        the Hessian positive definite.
        """
        n = self.n
        soft = self._soft_rows.tolist()
        hard = np.flatnonzero(self._hard_mask).tolist()
        ns = len(soft)
        As = A[soft, :]
        nu = ca.sqrt(ca.sum2(As * As)) + 1e-12
        box = ca.fmin(ca.mmax(ca.fmax(ca.fabs(lbu), ca.fabs(ubu))), 1e6)
        G = ca.mmax(ca.fabs(g)) + ca.mmax(ca.sum2(ca.fabs(H))) * box
        rho = penalty * (1 + np.sqrt(n) * G)
        sigma = self._slack_weight * ca.trace(H) / n
        Z = ca.SX(n, 2 * ns)
        Hr = ca.blockcat([[H, Z], [Z.T, sigma * ca.SX.eye(2 * ns)]])
        w = ca.DM(np.tile(self._priority[soft], 2))  # each block's priority on its slacks
        gr = ca.vertcat(g, rho * w)
        I = ca.SX.eye(ns)
        # Rows keep their original order so the check reports them at the same index.
        Ar = ca.SX(self.m, n + 2 * ns)
        lbr = ca.SX(self.m, 1)
        ubr = ca.SX(self.m, 1)
        Ar[soft, :] = ca.horzcat(As / nu, I, -I)
        lbr[soft] = lb[soft] / nu
        ubr[soft] = ub[soft] / nu
        if hard:
            Ar[hard, :] = ca.horzcat(A[hard, :], ca.SX(len(hard), 2 * ns))
            lbr[hard] = lb[hard]
            ubr[hard] = ub[hard]
        lbz = ca.vertcat(lbu, ca.SX.zeros(2 * ns, 1))
        ubz = ca.vertcat(ubu, _INF * ca.SX.ones(2 * ns, 1))
        return [ca.densify(v) for v in (Hr, gr, Ar, lbr, ubr, lbz, ubz)]

    def warm_up(self) -> None:
        """Evaluate the data and check functions once at the current :attr:`p` (their first
        call pages in compiled code and allocates work memory); the solvers are not called
        and :attr:`result` is unchanged."""
        self._d1.trigger()
        self._c1[0].trigger()
        if self.second_stage:
            self._d2.trigger()
            self._c2[0].trigger()

    def reset(self) -> None:
        """Back to the state after construction: :attr:`result` as new, solutions zeroed (the
        compiled functions and solver objects are kept)."""
        res = self.result
        res.status, res.stage2, res.relaxed, res.fallback = OPTIMAL, STAGE2_SKIPPED, (), False
        res.t_data_ns = res.t_stage1_ns = res.t_stage2_ns = 0
        self._u[:] = 0.0
        self._slack[:] = 0.0
        # qpOASES (through CasADi) hot-starts every call after the first from the working set
        # it kept: a run after another began where that one ended, and 11 of 400 randomized
        # episodes changed outcome with the order a worker ran them in. New solver objects
        # start cold, so a run depends only on its own inputs.
        with _quiet_fd1():
            for bound, build in self._solvers:
                bound.renew(build())

    # -- per cycle ---------------------------------------------------------------------

    @staticmethod
    def _run(solver: _Bound, check: tuple[_Bound, np.ndarray], tol: float) -> bool:
        """Trigger a solver, then its check; True when the answer is finite and feasible."""
        try:
            solver.trigger()
        except RuntimeError:
            return False
        check[0].trigger()
        c = check[1]
        return bool(c[0] <= tol and c[1] < _INF)

    def solve(self) -> QPResult:
        """Solve stage 1 (relaxing or falling back if needed), then stage 2, for :attr:`p`.

        Returns:
            :attr:`result`, updated in place (``u`` is a view; copy it to keep it).
        """
        res = self.result
        tol = self.feas_tol
        t0 = time.perf_counter_ns()
        self._d1.trigger()
        t1 = time.perf_counter_ns()
        if res.status != OPTIMAL:
            self._slack[:] = 0.0
            res.relaxed = ()
            res.fallback = False
        if self._run(self._S1, self._c1, tol):
            res.status = OPTIMAL
        else:
            self._infeasible(res, tol)
        t2 = time.perf_counter_ns()
        if res.status == FALLBACK:
            res.stage2 = STAGE2_SKIPPED
        elif self.second_stage:
            self._d2.trigger()
            if self._run(self._S2, self._c2, tol):
                self._u[:] = self._x2
                res.stage2 = STAGE2_OK
            else:
                self._u[:] = self._x1
                res.stage2 = STAGE2_FAILED
        else:
            self._u[:] = self._x1
            res.stage2 = STAGE2_SKIPPED
        t3 = time.perf_counter_ns()
        res.t_data_ns = t1 - t0
        res.t_stage1_ns = t2 - t1
        res.t_stage2_ns = t3 - t2
        return res

    def _infeasible(self, res: QPResult, tol: float) -> None:
        """Stage 1 failed: relaxed QP, else the clipped braking fallback (never NaN)."""
        n = self.n
        if self._relax_ok:
            self._dr.trigger()
            if self._run(self._Sr, self._cr, tol):
                self._x1[:] = self._xr[:n]  # u⁰ for stage 2 (its data reads _x1)
                res.status = RELAXED
                res.fallback = False
                res.relaxed = self._report_relaxed(tol)
                return
        u = np.clip(self._ufb, self._lbu, self._ubu)
        if not np.all(np.isfinite(u)):
            u = np.clip(np.zeros(n), self._lbu, self._ubu)
            u = np.nan_to_num(u, nan=0.0, posinf=0.0, neginf=0.0)
        self._u[:] = u
        self._x1[:] = u
        res.status = FALLBACK
        res.fallback = True
        res.relaxed = ()
        self._activity(self._u)
        np.maximum(np.maximum(self._lb - self._ax, self._ax - self._ub), 0.0, out=self._slack)

    def _activity(self, u: np.ndarray) -> np.ndarray:
        m, n = self.m, self.n
        if m:
            np.dot(self._A.reshape(n, m).T, u, out=self._ax)
        return self._ax

    def _report_relaxed(self, tol: float) -> tuple[RelaxedBlock, ...]:
        ax = self._activity(self._x1)
        viol = np.maximum(np.maximum(self._lb - ax, ax - self._ub), 0.0)
        self._slack[:] = viol
        scale = 1 + np.abs(self._A.reshape(self.n, self.m).T) @ np.abs(self._x1)
        out = []
        for lay in self.blocks:
            v = viol[lay.start : lay.stop]
            rows = np.flatnonzero(v > tol * scale[lay.start : lay.stop])
            if rows.size:
                out.append(RelaxedBlock(lay.name, lay.tag, tuple(rows.tolist()), float(v.max())))
        return tuple(out)

    # -- inspection --------------------------------------------------------------------

    def row_activity(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows of the last solve: ``(A u, lb, ub)``, each shape (m,), rows' units.

        Use with :attr:`blocks` to tell which rows were active (``A u`` at a bound).
        """
        return self._activity(self._u).copy(), self._lb.copy(), self._ub.copy()

    def active_rows(self, out: np.ndarray, tol: float = 1e-6) -> np.ndarray:
        """Which rows the last solve left at a bound, into ``out`` (bool, shape (m,)).

        A row is active when ``A u`` is within ``tol`` (relative) of ``lb`` or ``ub``; infinite
        bounds never are. Uses preallocated buffers (it runs every cycle of a recorded run).
        """
        ax = self._activity(self._u)
        t, hit = self._act_tmp, self._act_hit
        with np.errstate(invalid="ignore"):  # inf - inf in the tolerance of infinite bounds
            np.abs(self._lb, out=t)
            t += 1.0
            t *= tol
            t += self._lb
            np.less_equal(ax, t, out=out)
            np.abs(self._ub, out=t)
            t += 1.0
            t *= -tol
            t += self._ub
            np.greater_equal(ax, t, out=hit)
        out |= hit
        return out

    def data(self) -> dict[str, np.ndarray]:
        """Stage-1 data of the last solve as solved (copies; H and g scaled, H regularised)."""
        n, m = self.n, self.m
        return {
            "H": self._H.reshape(n, n).T.copy(),
            "g": self._g.copy(),
            "A": self._A.reshape(n, m).T.copy(),
            "lb": self._lb.copy(),
            "ub": self._ub.copy(),
            "lbu": self._lbu.copy(),
            "ubu": self._ubu.copy(),
        }

    def row_slice(self, name: str) -> slice:
        """Row range of the first block called ``name``.

        Raises:
            KeyError: No block has that name.
        """
        for lay in self.blocks:
            if lay.name == name:
                return slice(lay.start, lay.stop)
        raise KeyError(name)
