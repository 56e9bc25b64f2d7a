"""Robot-model and simulator timings: Robot.update, Sim.step, one camera render, real-time factor.

Run: ``python benchmarks/bench_robot_sim.py [--out results.json] [--seconds 5]``.

Measured per call (median and 99th percentile, µs):

- ``Robot.update``: every per-cycle quantity of the controller's Pinocchio model (frame
  poses, Jacobians, ``J̇q̇``, ``B(q)``, ``h(q, q̇)``) at a moving state;
- ``symbolic update``: the same quantities from ``robot/symbolic.py`` as one compiled CasADi
  function through its buffer (what the controller's *sense* step evaluates), same states;
- ``4 x mj_step``: the bare physics of one control period (MuJoCo's own stepping);
- ``Sim.step``: one control period as the runtime calls it (servo command, 4 substeps, pushes,
  sensors into ``Measured``);
- ``camera render``: one 320 x 240 eye-in-hand frame with the Sim's settings (needs EGL).

Real-time factor (simulated seconds per wall-clock second, > 1 is faster than real time) of a
headless Sim holding its reference, without and with the camera at 30 Hz.

Needs: only the package's own dependencies (``pip install .``); the render timing needs EGL.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from collections.abc import Callable

import numpy as np

import reactive_dsl  # noqa: F401  (MUJOCO_GL=egl before mujoco)
from reactive_dsl.errors import RenderError
from reactive_dsl.robot import Robot
from reactive_dsl.sim import Sim, load_scenario


def _times_us(fn: Callable[[], object], n: int, warmup: int = 50) -> np.ndarray:
    for _ in range(warmup):
        fn()
    out = np.empty(n)
    clock = time.perf_counter_ns
    for i in range(n):
        t0 = clock()
        fn()
        out[i] = clock() - t0
    return out / 1e3


def _stats(us: np.ndarray) -> dict[str, float]:
    return {
        "median_us": float(np.median(us)),
        "p99_us": float(np.percentile(us, 99)),
        "mean_us": float(us.mean()),
        "n": int(us.size),
    }


def _states(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """64 random states within the limits, cycled through by both update benchmarks."""
    rng = np.random.default_rng(0)
    qs = rng.uniform(robot.q_min, robot.q_max, (64, robot.n))
    return qs, rng.uniform(-robot.dq_max, robot.dq_max, (64, robot.n))


def bench_robot_update(n: int) -> dict[str, float]:
    robot = Robot.bundled()
    qs, dqs = _states(robot)
    k = [0]

    def call() -> None:
        i = k[0] = (k[0] + 1) % 64
        robot.update(qs[i], dqs[i])

    return _stats(_times_us(call, n))


def bench_symbolic_update(n: int) -> dict[str, float]:
    import casadi as ca

    from reactive_dsl.control.jit import compile_functions
    from reactive_dsl.control.qp import BoundFunction
    from reactive_dsl.robot.symbolic import SymbolicRobot

    robot = Robot.bundled()
    q, dq = ca.SX.sym("q", robot.n), ca.SX.sym("dq", robot.n)
    sr = SymbolicRobot(robot.model, q, dq)
    outs = []
    for fid in robot._fids:
        fe = sr.frame(fid)
        outs += [fe.pos, fe.rot, fe.jac, fe.drift]
    outs += [sr.mass_matrix(), sr.nonlinear_effects()]
    (fn,) = compile_functions([ca.Function("bench_update", [q, dq], outs, {"cse": True})])
    b = BoundFunction(fn)
    qa, dqa = b.arg(0), b.arg(1)
    for i in range(fn.n_out()):
        b.res(i)
    qs, dqs = _states(robot)
    k = [0]

    def call() -> None:
        i = k[0] = (k[0] + 1) % 64
        qa[:] = qs[i]
        dqa[:] = dqs[i]
        b.trigger()

    out = _stats(_times_us(call, n))
    out["compiled"] = not fn.is_a("SXFunction")
    return out


def _hold(sim: Sim) -> Callable[[], object]:
    m = sim.reset()
    q, z, tau = m.q.copy(), np.zeros(sim.n), m.tau.copy()
    return lambda: sim.step(q, z, tau, 0.0)


def bench_mj_steps(n: int) -> dict[str, float]:
    import mujoco

    sim = Sim()
    _hold(sim)()
    m, d = sim.model, sim.data

    def four() -> None:
        for _ in range(4):
            mujoco.mj_step(m, d)

    return _stats(_times_us(four, n))


def bench_sim_step(n: int, scenario: str) -> dict[str, float]:
    sim = Sim(scenario=load_scenario(scenario))
    return _stats(_times_us(_hold(sim), n))


def bench_render(n: int) -> dict[str, float] | None:
    try:
        sim = Sim(camera=True)
    except RenderError as e:
        print(f"camera render: skipped ({e})")
        return None
    sim.reset()
    out = _stats(_times_us(sim.render_camera, n, warmup=5))
    sim.close()
    return out


def bench_realtime(seconds: float, camera: bool) -> dict[str, float] | None:
    try:
        sim = Sim(camera=camera, scenario=load_scenario("push"))
    except RenderError as e:
        print(f"real-time factor with camera: skipped ({e})")
        return None
    step = _hold(sim)
    steps = round(seconds / sim.dt)
    frames = 0
    t0 = time.perf_counter()
    for _ in range(steps):
        step()
        if camera and sim.camera_frame() is not None:
            frames += 1
    wall = time.perf_counter() - t0
    sim.close()
    return {"sim_s": seconds, "wall_s": wall, "rtf": seconds / wall, "frames": frames}


def main(argv: list[str] | None = None) -> dict[str, object]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", help="write the results as JSON to this file")
    ap.add_argument("--n", type=int, default=5000, help="calls per timed function")
    ap.add_argument("--renders", type=int, default=200, help="camera renders timed")
    ap.add_argument("--seconds", type=float, default=5.0, help="simulated s per RTF run")
    args = ap.parse_args(argv)

    results: dict[str, object] = {
        "machine": {"python": platform.python_version(), "processor": platform.machine()},
        "robot_update": bench_robot_update(args.n),
        "symbolic_update": bench_symbolic_update(args.n),
        "mj_step_x4": bench_mj_steps(args.n),
        "sim_step": bench_sim_step(args.n, "nominal"),
        "sim_step_push": bench_sim_step(args.n, "push"),
        "camera_render": bench_render(args.renders),
        "rtf_headless": bench_realtime(args.seconds, camera=False),
        "rtf_camera_30hz": bench_realtime(args.seconds, camera=True),
    }

    print(f"{'measurement':<34} {'median µs':>10} {'p99 µs':>10}")
    rows = [
        ("Robot.update (all per-cycle terms)", "robot_update"),
        ("same, symbolic (compiled CasADi)", "symbolic_update"),
        ("4 x mj_step (bare physics)", "mj_step_x4"),
        ("Sim.step (servo + 4 substeps)", "sim_step"),
        ("Sim.step, push scenario", "sim_step_push"),
        ("camera render 320x240", "camera_render"),
    ]
    for label, key in rows:
        r = results[key]
        if r is None:
            print(f"{label:<34} {'n/a':>10} {'n/a':>10}")
        else:
            print(f"{label:<34} {r['median_us']:>10.1f} {r['p99_us']:>10.1f}")
    for label, key in (("headless", "rtf_headless"), ("camera at 30 Hz", "rtf_camera_30hz")):
        r = results[key]
        if r is not None:
            print(
                f"real-time factor, {label:<16} {r['rtf']:>8.1f}x "
                f"({r['sim_s']:g} s simulated in {r['wall_s']:.2f} s)"
            )
    if args.out:
        with open(args.out, "w", encoding="utf-8") as f:
            json.dump(results, f, indent=2)
        print(f"wrote {args.out}")
    return results


if __name__ == "__main__":
    main()
