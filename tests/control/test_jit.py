"""Compiled CasADi functions: same numbers as the virtual machine, cached, and safe fallbacks."""

from __future__ import annotations

import os
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from reactive_dsl.compile import CompileOptions, compile_program
from reactive_dsl.control import jit
from reactive_dsl.errors import SolverError
from reactive_dsl.language import parse
from reactive_dsl.robot import Robot

needs_cc = pytest.mark.skipif(jit.find_compiler() is None, reason="no C compiler here")

CASE_STUDY = "reach orange keep_visible 0 px wall y >= 0.2 m for tcp, elbow compliant robust"


def _fn(name: str = "twice", scale: float = 2.0) -> ca.Function:
    x = ca.SX.sym("x", 3)
    return ca.Function(name, [x], [scale * ca.sin(x), ca.dot(x, x)])


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("RTASK_CACHE_DIR", str(tmp_path))
    return tmp_path


@needs_cc
def test_compiled_function_matches_and_is_cached(cache) -> None:
    (f,) = jit.compile_functions([_fn()], "on")
    assert not f.is_a("SXFunction")
    x = np.array([0.1, -2.0, 3.0])
    ref = _fn()(x)
    for a, b in zip(f(x), ref, strict=True):
        assert np.array_equal(np.array(a), np.array(b))
    libs = list(cache.glob("rtask_*.so"))
    assert len(libs) == 1
    inode = libs[0].stat().st_ino
    jit.compile_functions([_fn()], "on")  # same source: loaded, not rebuilt
    assert [p.stat().st_ino for p in cache.glob("rtask_*.so")] == [inode]
    (g,) = jit.compile_functions([_fn(scale=3.0)], "on")  # other code: another library
    assert len(list(cache.glob("rtask_*.so"))) == 2
    # same function name in two libraries loaded in one process: each keeps its own code
    assert np.allclose(np.array(f(x)[0]).ravel(), 2.0 * np.sin(x))
    assert np.allclose(np.array(g(x)[0]).ravel(), 3.0 * np.sin(x))


@needs_cc
def test_off_and_oversized_stay_in_the_virtual_machine(cache, monkeypatch) -> None:
    assert jit.compile_functions([_fn()], "off")[0].is_a("SXFunction")
    monkeypatch.setattr(jit, "MAX_INSTRUCTIONS", 3)
    assert jit.compile_functions([_fn()], "on")[0].is_a("SXFunction")
    assert not list(cache.glob("*.so"))


def test_no_compiler(cache, monkeypatch) -> None:
    monkeypatch.setattr(jit, "find_compiler", lambda: None)
    assert jit.compile_functions([_fn()], "auto")[0].is_a("SXFunction")
    with pytest.raises(SolverError, match="no C compiler"):
        jit.compile_functions([_fn()], "on")


def test_failing_compiler_warns_and_falls_back(cache, monkeypatch) -> None:
    monkeypatch.setattr(jit, "find_compiler", lambda: "false")  # exits 1, writes nothing
    with pytest.warns(RuntimeWarning, match="not compiled"):
        f = jit.compile_functions([_fn("fails_once")], "auto")[0]
    assert f.is_a("SXFunction")
    with pytest.raises(SolverError, match="cannot compile"):
        jit.compile_functions([_fn("fails_twice")], "on")


def test_unknown_mode_and_environment(monkeypatch) -> None:
    with pytest.raises(SolverError, match="unknown jit mode"):
        jit.compile_functions([_fn()], "fast")
    monkeypatch.setenv("RTASK_JIT", "OFF")
    assert jit.default_mode() == "off"
    monkeypatch.setenv("RTASK_JIT", "bogus")
    assert jit.default_mode() == "auto"


@needs_cc
def test_case_study_qp_data_identical_compiled_or_not(cache) -> None:
    """The compiled QP data and solves give the virtual machine's numbers on random params."""
    robot = Robot.bundled()
    prog = parse(CASE_STUDY)
    vm = compile_program(prog, robot, CompileOptions(jit="off")).qp
    cc = compile_program(prog, robot, CompileOptions(jit="on")).qp
    assert cc.compiled and not vm.compiled
    rng = np.random.default_rng(2)
    for _ in range(20):
        p = rng.normal(size=vm.p.size)
        vm.p[:] = p
        cc.p[:] = p
        vm._d1.trigger()
        cc._d1.trigger()
        for k in range(8):
            a, b = vm._d1.arrays[("res", k)], cc._d1.arrays[("res", k)]
            assert np.allclose(a, b, rtol=1e-12, atol=1e-12, equal_nan=True), k


@needs_cc
def test_damaged_library_is_rebuilt(cache) -> None:
    jit.compile_functions([_fn("damaged")], "on")
    (lib,) = cache.glob("rtask_*.so")
    lib.write_bytes(b"not a shared library")
    (f,) = jit.compile_functions([_fn("damaged")], "on")
    assert not f.is_a("SXFunction")
    assert np.allclose(np.array(f([1.0, 2.0, 3.0])[1]), 14.0)


@needs_cc
def test_unwritable_cache_falls_back(tmp_path, monkeypatch) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache directory should be")
    monkeypatch.setenv("RTASK_CACHE_DIR", str(blocker / "cache"))
    with pytest.warns(RuntimeWarning, match="not compiled"):
        f = jit.compile_functions([_fn("unwritable")], "auto")[0]
    assert f.is_a("SXFunction")


@needs_cc
def test_two_compiled_controllers_in_one_process_keep_their_own_code(cache) -> None:
    """Same function names and shapes, other code: each answers with its own numbers."""
    robot = Robot.bundled()
    progs = [parse(f"reach [0.4, 0.3, 0.3] wall y {op} 0.2") for op in (">=", "<=")]
    compiled = [compile_program(p, robot, CompileOptions(jit="on")).qp for p in progs]
    vms = [compile_program(p, robot, CompileOptions(jit="off")).qp for p in progs]
    assert len(list(cache.glob("rtask_*.so"))) == 2
    p = np.random.default_rng(4).normal(size=compiled[0].p.size)
    outs = []
    for qp in compiled + vms:
        qp.p[:] = p
        qp._d1.trigger()
        outs.append(np.concatenate([qp._d1.arrays[("res", k)] for k in range(8)]))
    assert np.allclose(outs[0], outs[2], equal_nan=True)
    assert np.allclose(outs[1], outs[3], equal_nan=True)
    assert not np.allclose(outs[0], outs[1], equal_nan=True)


@needs_cc
def test_cache_keeps_the_most_recently_used(cache, monkeypatch) -> None:
    monkeypatch.setattr(jit, "CACHE_SIZE", 2)

    def build(scale: float) -> Path:
        before = set(cache.glob("rtask_*.so"))
        jit.compile_functions([_fn("lru", scale)], "on")
        (new,) = set(cache.glob("rtask_*.so")) - before
        return new

    a, b = build(1.0), build(2.0)
    os.utime(a, (1, 1))  # a is the oldest ...
    os.utime(b, (2, 2))
    jit.compile_functions([_fn("lru", 1.0)], "on")  # ... until it is used again
    c = build(3.0)  # a third library: the least recently used one (b) goes
    assert a.exists() and c.exists() and not b.exists()
