"""``rtask bench``: the controller's per-cycle cost, side by side with mink, in one process.

Measured (issue targets in ``docs/performance.md``):

- ``step_us``: :meth:`Interpreter.step` (everything but the simulator) over a full case-study
  run in the bundled scene under the built-in push (1500 cycles: the approach, reached after
  ~2 s, then the hold), on its own, with its components (kinematics = the compiled sense
  function, otg, qp_data, stage1, stage2, other = goal logic, admittance, output, glue);
- ``step_interleaved_us``: the same step interleaved with mink and the fixed workload;
- ``mink_us``: mink's per-cycle time (update + ``solve_ik`` with a FrameTask, configuration and
  velocity limits, DAQP) on the same arm without its fingers, tracking a moving target, in the
  same process, interleaved with ours in blocks of 50 cycles; ``ratio_vs_mink`` = our
  interleaved p50 / mink's p50 (None without mink);
- ``realtime_factor_truth`` / ``realtime_factor_camera``: simulated / wall seconds of whole runs;
- ``scaling``: step p50 (and the QP's share, data + both stages) against the number of QP
  rows (1 ... 50 walls on TCP and elbow, up to 119 rows);
- ``scaling_dof``: step p50 of a reach with a wall on synthetic 7- and 14-joint chains;
- ``backends``: step p50 and non-optimal stage-1 cycles per available QP backend;
- ``alloc_bytes_per_step``: bytes allocated per step after warm-up (tracemalloc);
- ``machine_jitter_us``: a fixed workload timed in the same blocks as the step: its p99 / p50
  is what the machine alone does to a constant cost (preemption by other tenants);
- ``jit``: whether the controller ran compiled, and the step p50 compiled and in CasADi's
  virtual machine (``RTASK_JIT=off``, or no C compiler), interleaved.
"""

from __future__ import annotations

import gc
import platform
import time
import tracemalloc
from typing import Any

import numpy as np

from reactive_dsl.language import parse
from reactive_dsl.robot import ARM_PATH, Robot

CASE_STUDY = "reach orange keep_visible 0 px wall y >= 0.2 m for tcp, elbow compliant robust"
TS = 0.004
#: The case study's scenario (40 N towards the wall during the approach, as `rtask reproduce`):
#: the step measured under the push costs more than without it (more active rows, the
#: admittance and the feed-forward engaged), so the targets are checked under it.
PUSH = "push"


def _stats(us: np.ndarray) -> dict[str, float]:
    return {
        "p50": float(np.median(us)),
        "p99": float(np.percentile(us, 99)),
        "max": float(us.max()),
        "mean": float(us.mean()),
    }


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


class _StepLoop:
    """An Interpreter driving the sim; times only ``step`` (truth target, no perception)."""

    def __init__(
        self,
        program: str,
        robot: Robot,
        cycles: int,
        backend: str = "daqp",
        jit: str | None = None,
        scenario: str | None = None,
    ) -> None:
        from reactive_dsl.compile import CompileOptions
        from reactive_dsl.runtime import Interpreter, Measurements
        from reactive_dsl.runtime.run import support_of
        from reactive_dsl.sim import Sim, load_scenario

        self.sim = Sim(scenario=None if scenario is None else load_scenario(scenario))
        # the rows a run has, the scene's table included
        opts = CompileOptions(backend=backend, jit=jit, support=support_of(self.sim, robot))
        self.ctrl = Interpreter(parse(program), robot, opts)
        self.meas = self.sim.reset()
        m = self.m = Measurements()
        m.target_position = self.sim.body_position("orange")
        m.target_velocity = np.zeros(3)
        m.target_valid = True
        self.total = np.zeros(cycles)
        self.parts = np.zeros((cycles, 6))
        self.k = 0
        self.not_optimal = 0

    def run(self, count: int) -> None:
        ctrl, sim, m, perf = self.ctrl, self.sim, self.m, time.perf_counter_ns
        meas = self.meas
        for _ in range(min(count, self.total.size - self.k)):
            m.tau = meas.tau
            t0 = perf()
            cmd = ctrl.step(meas.q, meas.dq, m, meas.t)
            self.total[self.k] = perf() - t0
            self.parts[self.k] = ctrl.timings
            self.not_optimal += ctrl.last_result.status != "optimal"
            self.k += 1
            meas = sim.step(cmd.q_ref, cmd.dq_ref, cmd.tau_ff, cmd.gripper)
        self.meas = meas

    def result(self) -> dict[str, Any]:
        warm = min(50, self.k // 10)
        return {
            "total_us": self.total[warm : self.k] / 1000,
            "parts_us": self.parts[warm : self.k] / 1000,
            "rows": self.ctrl.tc.qp.m,
            "not_optimal": int(self.not_optimal),
            "ctrl": self.ctrl,
            "sim": self.sim,
            "meas": self.m,
        }


def _interleave(loops: list[Any], cycles: int, block: int = 50) -> None:
    """Run the loops round-robin in blocks, so machine drift hits all of them alike."""
    gc.collect()
    for _ in range(0, cycles, block):
        for loop in loops:
            loop.run(block)


def _step_loop(program: str, robot: Robot, cycles: int, backend: str = "daqp") -> dict[str, Any]:
    loop = _StepLoop(program, robot, cycles, backend)
    gc.collect()
    loop.run(cycles)
    return loop.result()


def _alloc_per_step(ctrl: Any, sim: Any, m: Any, steps: int = 300) -> float:
    meas = sim.measure()
    for _ in range(20):
        m.tau = meas.tau
        cmd = ctrl.step(meas.q, meas.dq, m, meas.t)
        meas = sim.step(cmd.q_ref, cmd.dq_ref, cmd.tau_ff, cmd.gripper)
    tracemalloc.start()
    tracemalloc.reset_peak()
    before = tracemalloc.get_traced_memory()[0]
    allocated = 0
    snap0 = tracemalloc.take_snapshot()
    for _ in range(steps):
        m.tau = meas.tau
        ctrl.step(meas.q, meas.dq, m, meas.t)
    snap1 = tracemalloc.take_snapshot()
    tracemalloc.stop()
    stats = snap1.compare_to(snap0, "filename")
    allocated = sum(max(s.size_diff, 0) for s in stats)
    del before
    return allocated / steps


class _FixedWork:
    """A fixed, deterministic workload (small matrix products in numpy's C code), timed per
    call: how much the machine alone spreads a constant cost (its p99 / p50)."""

    def __init__(self, cycles: int) -> None:
        self.a = np.random.default_rng(0).random((40, 40))
        self.b = np.empty((40, 40))
        self.times = np.zeros(cycles)
        self.k = 0

    def run(self, count: int) -> None:
        a, b, perf = self.a, self.b, time.perf_counter_ns
        for _ in range(min(count, self.times.size - self.k)):
            t0 = perf()
            for _ in range(8):
                np.matmul(a, a, out=b)
            self.times[self.k] = perf() - t0
            self.k += 1

    def result(self) -> dict[str, float]:
        return _stats(self.times[50 : self.k] / 1000)


class _MinkLoop:
    """mink (update + ``solve_ik``, FrameTask, configuration and velocity limits, DAQP) on the
    bundled arm without its fingers, tracking a moving target."""

    def __init__(self, cycles: int) -> None:
        import mink
        import mujoco

        spec = mujoco.MjSpec.from_file(str(ARM_PATH))
        for name in ("finger_left", "finger_right"):
            spec.delete(spec.joint(name))
        for e in list(spec.equalities):
            spec.delete(e)
        for a in list(spec.actuators):
            if a.name == "gripper":
                spec.delete(a)
        for sn in list(spec.sensors):
            if "finger" in sn.name:
                spec.delete(sn)
        model = spec.compile()
        robot = Robot.bundled()
        self.mink = mink
        self.cfg = mink.Configuration(model)
        self.cfg.update(robot.q_home)
        self.task = mink.FrameTask("tcp", "site", position_cost=1.0, orientation_cost=1.0)
        vmax = {name: float(v) for name, v in zip(robot.joint_names, robot.dq_max, strict=True)}
        self.limits = [mink.ConfigurationLimit(model), mink.VelocityLimit(model, vmax)]
        T0 = self.cfg.get_transform_frame_to_world("tcp", "site")
        self.rot, self.pos = T0.rotation(), T0.translation()
        self.times = np.zeros(cycles)
        self.k = 0

    def run(self, count: int) -> None:
        mink, perf = self.mink, time.perf_counter_ns
        for _ in range(min(count, self.times.size - self.k)):
            t = self.k * TS
            offset = np.array([0.1 * np.sin(t), 0.1 * np.cos(t) - 0.1, 0.05 * np.sin(2 * t)])
            target = mink.SE3.from_rotation_and_translation(self.rot, self.pos + offset)
            t0 = perf()
            self.task.set_target(target)
            vel = mink.solve_ik(self.cfg, [self.task], TS, "daqp", damping=1e-3, limits=self.limits)
            self.cfg.integrate_inplace(vel, TS)
            self.times[self.k] = perf() - t0
            self.k += 1

    def result(self) -> dict[str, float]:
        return _stats(self.times[100 : self.k] / 1000)


def _mink_available() -> bool:
    try:
        import mink  # noqa: F401
    except ImportError:
        return False
    return True


def mink_cycle_us(cycles: int = 1500) -> dict[str, float] | None:
    """mink's per-cycle time alone; None if mink is absent."""
    if not _mink_available():
        return None
    loop = _MinkLoop(cycles)
    loop.run(cycles)
    return loop.result()


def chain_mjcf(n: int) -> str:
    """A synthetic ``n``-joint arm (alternating z/y axes, 0.9 m long) with tcp/elbow sites."""
    link = 0.9 / n
    body, close = "", ""
    for i in range(n):
        axis = "0 0 1" if i % 2 == 0 else "0 1 0"
        pos = "0 0 0.1" if i == 0 else f"0 0 {link:.4f}"
        site = '<site name="elbow" size="0.01"/>' if i == n // 2 else ""
        body += (
            f'<body name="l{i}" pos="{pos}"><joint name="j{i}" axis="{axis}" range="-2.8 2.8" '
            f'damping="0.3" armature="0.05"/><geom type="capsule" fromto="0 0 0 0 0 {link:.4f}" '
            f'size="0.03" mass="{max(0.3, 3.0 - 0.2 * i):.2f}"/>{site}'
        )
        close += "</body>"
    tip = f'<site name="tcp" pos="0 0 {link:.4f}" size="0.01"/>'
    acts = "".join(
        f'<general joint="j{i}" gainprm="1" biastype="affine" biasprm="0 -300 -30" '
        'forcerange="-150 150"/>'
        for i in range(n)
    )
    home = " ".join("0.3" if i % 2 else "0" for i in range(n))
    limits = " ".join(["2"] * n), " ".join(["10"] * n)
    return (
        '<mujoco><compiler angle="radian"/><option timestep="0.001"/><custom>'
        f'<numeric name="dq_max" data="{limits[0]}"/><numeric name="ddq_max" data="{limits[1]}"/>'
        f'</custom><worldbody><body name="base">{body}{tip}{close}</body></worldbody>'
        f'<actuator>{acts}</actuator><keyframe><key name="home" qpos="{home}"/></keyframe>'
        "</mujoco>"
    )


class _ChainLoop:
    """A reach with a wall on a synthetic chain; the plant is the integrator (1)."""

    def __init__(self, path: Any, cycles: int) -> None:
        from reactive_dsl.runtime import Interpreter, Measurements

        robot = Robot.from_file(path, camera=None)
        n = robot.n
        robot.update(robot.q_home, np.zeros(n))
        x, y, z = robot.pos[robot.frame_index("tcp")]
        prog = parse(f"reach [{x + 0.1:.3f}, {y + 0.1:.3f}, {z - 0.1:.3f}] wall z >= 0.05")
        self.n = n
        self.ctrl = Interpreter(prog, robot)
        self.m = Measurements()
        self.q, self.dq = robot.q_home.copy(), np.zeros(n)
        self.times = np.zeros(cycles)
        self.k = 0

    def run(self, count: int) -> None:
        ctrl, perf = self.ctrl, time.perf_counter_ns
        for _ in range(min(count, self.times.size - self.k)):
            t0 = perf()
            cmd = ctrl.step(self.q, self.dq, self.m, self.k * TS)
            self.times[self.k] = perf() - t0
            self.q[:], self.dq[:] = cmd.q_ref, cmd.dq_ref
            self.k += 1


def dof_scaling(dofs: tuple[int, ...], cycles: int) -> list[dict[str, float]]:
    """Step p50 of a reach with a wall on synthetic chains, interleaved in blocks."""
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        loops = []
        for n in dofs:
            path = Path(tmp) / f"chain{n}.xml"
            path.write_text(chain_mjcf(n))
            loops.append(_ChainLoop(path, cycles))
        _interleave(loops, cycles)
    return [
        {
            "dof": lp.n,
            "rows": lp.ctrl.tc.qp.m,
            "p50": float(np.median(lp.times[50 : lp.k]) / 1000),
        }
        for lp in loops
    ]


def realtime_factor(perception: str) -> float:
    from reactive_dsl.runtime.run import RunConfig, run_program

    res = run_program(parse(CASE_STUDY), RunConfig(perception=perception))
    return float(res.summary.sim_time_s / res.meta["wall_time_s"])


def run_bench(quick: bool = False) -> dict[str, Any]:
    """Every figure of ``rtask bench`` (``quick``: fewer cycles, for tests)."""
    from reactive_dsl.control.qp import available_backends

    cycles = 300 if quick else 1500
    robot = Robot.bundled()
    # target 1: the step over a full run of its own (the simulator between steps, nothing else)
    alone = _StepLoop(CASE_STUDY, robot, cycles, scenario=PUSH)
    gc.collect()
    alone.run(cycles)
    main = alone.result()
    # target 2: ours and mink alternate in blocks of 50 cycles, so both see the same machine
    # (figures on a shared VM drift by up to 2x within a minute; the ratio is measured block
    # against block), with a fixed workload beside them as the machine's own spread
    ours = _StepLoop(CASE_STUDY, robot, cycles, scenario=PUSH)
    theirs = _MinkLoop(cycles) if _mink_available() else None
    fixed = _FixedWork(cycles)
    gc.collect()
    for _ in range(0, cycles, 50):
        ours.run(50)
        fixed.run(50)
        if theirs is not None:
            theirs.run(50)
    interleaved = _stats(ours.result()["total_us"])
    total, parts = main["total_us"], main["parts_us"]
    comp = {
        "kinematics": float(np.median(parts[:, 0])),
        "otg": float(np.median(parts[:, 1])),
        "qp_data": float(np.median(parts[:, 2])),
        "stage1": float(np.median(parts[:, 3])),
        "stage2": float(np.median(parts[:, 4])),
    }
    comp["other"] = float(np.median(parts[:, 5] - parts[:, :5].sum(axis=1)))
    mink_us = theirs.result() if theirs is not None else None
    step = _stats(total)
    # each wall binds TCP and elbow (2 rows); 50 walls stay within the language's token cap
    wall_counts = (1, 5, 10, 25, 50) if not quick else (1, 10)
    loops = [
        _StepLoop(
            "reach [0.45, 0.3, 0.3] "
            + " ".join(f"wall z >= {-0.01 * (i + 1):.2f}" for i in range(walls)),
            robot,
            cycles // 2,
        )
        for walls in wall_counts
    ]
    _interleave(loops, cycles // 2)
    scaling = []
    for walls, loop in zip(wall_counts, loops, strict=True):
        r = loop.result()
        qp = r["parts_us"][:, 2:5].sum(axis=1)
        scaling.append(
            {
                "walls": walls,
                "rows": r["rows"],
                "p50": float(np.median(r["total_us"])),
                "qp_p50": float(np.median(qp)),  # data + both stages: the solver's own share
            }
        )
    # the same step with CasADi's virtual machine (no C compiler) beside the compiled one
    vm = _StepLoop(CASE_STUDY, robot, cycles // 2, jit="off", scenario=PUSH)
    cc = _StepLoop(CASE_STUDY, robot, cycles // 2, scenario=PUSH)
    _interleave([vm, cc], cycles // 2)
    jit_rows = {
        "compiled": bool(cc.ctrl.cycle.compiled and cc.ctrl.tc.qp.compiled),
        "p50": float(np.median(cc.result()["total_us"])),
        "vm_p50": float(np.median(vm.result()["total_us"])),
    }
    backends: dict[str, Any] = {}
    bloops = {}
    for name in available_backends():
        try:
            bloops[name] = _StepLoop(CASE_STUDY, robot, cycles // 2, backend=name, scenario=PUSH)
        except Exception as e:
            backends[name] = {"error": str(e)}
    _interleave(list(bloops.values()), cycles // 2)
    for name, loop in bloops.items():
        r = loop.result()
        backends[name] = {
            "p50": float(np.median(r["total_us"])),
            "not_optimal_cycles": r["not_optimal"],
            "cycles": cycles // 2,
        }
    return {
        "cpu": _cpu_model(),
        "python": platform.python_version(),
        "program": CASE_STUDY,
        "rows": main["rows"],
        "cycles": int(total.size),
        "step_us": step,
        "components_us": comp,
        "mink_us": mink_us,
        "step_interleaved_us": interleaved,
        "ratio_vs_mink": None if mink_us is None else interleaved["p50"] / mink_us["p50"],
        "machine_jitter_us": fixed.result(),
        "jit": jit_rows,
        "realtime_factor_truth": realtime_factor("truth"),
        "realtime_factor_camera": realtime_factor("camera"),
        "scaling": scaling,
        "scaling_dof": dof_scaling((7, 14) if not quick else (7,), cycles // 2),
        "backends": backends,
        "alloc_bytes_per_step": _alloc_per_step(main["ctrl"], main["sim"], main["meas"]),
    }
