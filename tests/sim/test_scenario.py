"""Disturbance scenarios: built-ins, the ramp law, and errors that name the field and line."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from reactive_dsl.errors import ScenarioError
from reactive_dsl.sim import Push, Scenario, Sim, builtin_scenarios, load_scenario, parse_scenario

GOOD = """\
name = "two"
description = "two pushes"

[[push]]
start_s = 0.5
duration_s = 1.0
body = "hand"
force_N = [0.0, -30.0, 0.0]
ramp_s = 0.25

[[push]]
start_s = 0.2
duration_s = 0.1
body = "orange"
force_N = [1.0, 0.0, 0.0]
ramp_s = 0.0
"""


def test_builtins_load() -> None:
    assert {"nominal", "push"} <= set(builtin_scenarios())
    nominal = load_scenario("nominal")
    assert nominal.push == () and nominal.max_push_N == 0.0
    push = load_scenario("push")
    assert push.name == "push" and len(push.push) == 1
    p = push.push[0]
    # The issue: tens of newtons for about a second, sideways on the end effector, towards -y.
    assert p.body == "hand" and 20.0 <= p.peak_N <= 80.0 and 0.5 <= p.duration_s <= 2.0
    assert p.force_N[1] < 0 and p.force_N[2] == 0.0
    assert push.max_push_N == pytest.approx(p.peak_N)


def test_load_from_file_and_unknown_name(tmp_path: Path) -> None:
    f = tmp_path / "mine.toml"
    f.write_text(GOOD)
    sc = load_scenario(f)
    assert sc.name == "two" and len(sc.push) == 2
    assert sc.max_push_N == pytest.approx(30.0)
    with pytest.raises(ScenarioError, match=r"unknown scenario 'nope'.*nominal, push"):
        load_scenario("nope")


def test_ramp_profile() -> None:
    p = Push(start_s=1.0, duration_s=1.0, body="hand", force_N=(0, 10, 0), ramp_s=0.2)
    t = np.array([0.0, 0.999, 1.0, 1.1, 1.2, 1.5, 1.8, 1.9, 1.999, 2.0, 3.0])
    expect = [0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 0.5, 0.005, 0.0, 0.0]
    np.testing.assert_allclose([p.scale(x) for x in t], expect, atol=1e-9)
    step = Push(start_s=0.0, duration_s=0.5, body="hand", force_N=(1, 0, 0), ramp_s=0.0)
    assert step.scale(0.0) == 1.0 and step.scale(0.4999) == 1.0 and step.scale(0.5) == 0.0


def test_sim_applies_the_ramped_force_on_the_body() -> None:
    """push_force() and data.xfrc_applied follow the trapezoid, on the named body only."""
    sc = parse_scenario(GOOD)
    sim = Sim(scenario=sc)
    m = sim.reset()
    hand, orange = sim.model.body("hand").id, sim.model.body("orange").id
    q, z = m.q.copy(), np.zeros(sim.n)
    seen = []
    while sim.t < 1.7:
        t = sim.t
        f = sim.push_force()
        expected = sum(np.array(p.force_N) * p.scale(t) for p in sc.push)
        np.testing.assert_allclose(f, expected, atol=1e-12)
        seen.append((t, f[1]))
        sim.step(q, z, m.tau, 0.0)
        # The last substep of the period applied the force of time t + 3 ms.
        ts = t + 3 * sim.physics_dt
        np.testing.assert_allclose(
            sim.data.xfrc_applied[hand, :3], np.array(sc.push[0].force_N) * sc.push[0].scale(ts)
        )
        np.testing.assert_allclose(
            sim.data.xfrc_applied[orange, :3], np.array(sc.push[1].force_N) * sc.push[1].scale(ts)
        )
        assert not np.any(sim.data.xfrc_applied[:, 3:])  # forces at the COM, no torques
    ts, fy = np.array(seen).T
    assert fy.min() == pytest.approx(-30.0)
    assert fy[np.searchsorted(ts, 0.6 - 1e-9)] == pytest.approx(-12.0)  # 40 % up the ramp
    assert np.all(fy[ts < 0.5 - 1e-9] == 0.0) and np.all(fy[ts >= 1.5 - 1e-9] == 0.0)
    assert sim.max_push_N == pytest.approx(30.0)


BAD = {
    "unknown_field": (
        '[[push]]\nstart_s = 1.0\nduration_s = 1.0\nbody = "hand"\nforce_N = [0, 1, 0]\n'
        "strength = 3\n",
        6,
        "push[0].strength",
        "Extra inputs",
    ),
    "negative_duration": (
        'name = "x"\n\n[[push]]\nstart_s = 1.0\nduration_s = -1.0\nbody = "hand"\n'
        "force_N = [0, 1, 0]\n",
        5,
        "push[0].duration_s",
        "greater than 0",
    ),
    "negative_start": (
        '[[push]]\nstart_s = -1\nduration_s = 1.0\nbody = "hand"\nforce_N = [0, 1, 0]\n',
        2,
        "push[0].start_s",
        "greater than or equal to 0",
    ),
    "wrong_type": (
        '[[push]]\nstart_s = "soon"\nduration_s = 1.0\nbody = "hand"\nforce_N = [0, 1, 0]\n',
        2,
        "push[0].start_s",
        "valid number",
    ),
    "two_components": (
        '[[push]]\nstart_s = 1\nduration_s = 1\nbody = "hand"\nforce_N = [0, 1]\n',
        5,
        "push[0].force_N",
        "three numbers",
    ),
    "not_finite": (
        '[[push]]\nstart_s = 1\nduration_s = 1\nbody = "hand"\nforce_N = [0, nan, 1]\n',
        5,
        "push[0].force_N",
        "finite",
    ),
    "ramps_too_long_in_second_push": (
        '[[push]]\nstart_s = 0\nduration_s = 1\nbody = "hand"\nforce_N = [0, 1, 0]\n\n'
        '[[push]]\nstart_s = 2\nduration_s = 1\nramp_s = 0.8\nbody = "hand"\n'
        "force_N = [0, 1, 0]\n",
        10,
        "push[1].ramp_s",
        "at most half of duration_s",
    ),
    "missing_field": (
        '[[push]]\nstart_s = 1.0\nbody = "hand"\nforce_N = [0, 1, 0]\n',
        1,
        "push[0].duration_s",
        "Field required",
    ),
    "unknown_top_level": ('nam = "x"\n', 1, "nam", "Extra inputs"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_file_names_field_and_line(case: str, tmp_path: Path) -> None:
    text, line, field, why = BAD[case]
    f = tmp_path / f"{case}.toml"
    f.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(f)
    msg = str(info.value)
    assert msg.startswith(f"{f}:{line}: field '{field}': "), msg
    assert why in msg
    assert "Traceback" not in msg


def test_toml_syntax_error_names_line_and_column(tmp_path: Path) -> None:
    f = tmp_path / "syntax.toml"
    f.write_text("[[push]]\nstart_s = 1.0\nduration_s = = 1.0\n")
    with pytest.raises(ScenarioError, match=rf"^{re.escape(str(f))}:3:14: invalid TOML: "):
        load_scenario(f)


def test_unknown_body_is_reported_by_the_sim_with_field_and_line(tmp_path: Path) -> None:
    f = tmp_path / "body.toml"
    f.write_text('[[push]]\nstart_s = 1\nduration_s = 1\nbody = "hnd"\nforce_N = [0, 1, 0]\n')
    sc = load_scenario(f)  # valid as a file: bodies are the scene's business
    with pytest.raises(ScenarioError) as info:
        Sim(scenario=sc)
    msg = str(info.value)
    assert msg.startswith(f"{f}:4: field 'push[0].body': the scene has no body 'hnd'"), msg
    assert "hand" in msg  # lists what exists


def test_scenarios_are_frozen() -> None:
    sc = Scenario(push=(Push(start_s=0, duration_s=1, body="hand", force_N=(0, 0, 1)),))
    with pytest.raises(ValueError):
        sc.push[0].start_s = 3.0  # type: ignore[misc]
