"""The world's error model: presets, TOML, and what the simulator does with a draw."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from reactive_dsl.errors import ScenarioError
from reactive_dsl.sim import Sim, load_scenario, parse_scenario
from reactive_dsl.sim.errors import (
    BEYOND,
    WITHIN,
    ErrorModel,
    ErrorSpec,
    arm_bodies,
    load_errors,
    spec_from_table,
)


def test_within_is_at_least_the_design_envelope() -> None:
    w = WITHIN
    assert w.encoder_bias_rad >= 1e-3 and w.encoder_noise_rad >= 1e-4
    assert w.velocity_noise_rad_s >= 3e-4
    assert w.pixel_bias_px >= 5 and w.pixel_noise_px >= 2 and w.pixel_rate_bias_px_s >= 3
    assert w.latency_jitter_s >= 0.01 and w.mass_scale >= 0.1 and w.inertia_scale >= 0.1
    assert w.friction_scale >= 0.3 and w.payload_kg >= 0.2
    for k, v in w.model_dump().items():
        if v > 0 and k != "frame_drop":
            assert 2.0 <= getattr(BEYOND, k) / v <= 3.0, k


def test_builtin_scenarios_have_no_errors() -> None:
    assert load_scenario("nominal").errors is None
    assert load_scenario("push").errors is None
    assert not ErrorSpec().any


def test_table_preset_override_and_scale() -> None:
    s = spec_from_table({"preset": "within", "payload_kg": 0.5, "scale": 2.0})
    assert s.payload_kg == pytest.approx(1.0)
    assert s.encoder_bias_rad == pytest.approx(2e-3)
    with pytest.raises(ScenarioError, match="preset"):
        spec_from_table({"preset": "wild"})
    with pytest.raises(ScenarioError, match="payload_kg"):
        spec_from_table({"payload_kg": -1})
    with pytest.raises(ScenarioError, match="encoder_bais"):
        spec_from_table({"encoder_bais_rad": 1e-3})


def test_scenario_errors_table_and_its_line() -> None:
    text = 'name = "x"\n\n[errors]\npreset = "within"\nmass_scale = 0.2\n'
    sc = parse_scenario(text, "s.toml")
    assert sc.errors is not None and sc.errors.mass_scale == 0.2
    with pytest.raises(ScenarioError, match=r"s\.toml:3"):
        parse_scenario('name = "x"\n\n[errors]\nmass_scale = 5\n', "s.toml")


def test_error_file(tmp_path: Path) -> None:
    f = tmp_path / "mine.toml"
    f.write_text("[errors]\npixel_bias_px = 7.0\n")
    assert load_errors(str(f)).pixel_bias_px == 7.0
    f.write_text("pixel_noise_px = 1.5\n")
    assert load_errors(str(f)).pixel_noise_px == 1.5
    with pytest.raises(ScenarioError, match="not a file and not a preset"):
        load_errors("wthin")


def test_plant_is_perturbed_within_the_bounds_and_seeded() -> None:
    ref = Sim()
    a, b, c = Sim(errors=WITHIN, seed=5), Sim(errors=WITHIN, seed=5), Sim(errors=WITHIN, seed=6)
    bodies = arm_bodies(a.model, a._servos.joints)
    dofs, last = a._dofadr, int(a.model.jnt_bodyid[a._servos.joints[-1]])
    m0, m1 = ref.model.body_mass[bodies], a.model.body_mass[bodies]
    ratio = m1 / np.where(m0 > 0, m0, 1.0)
    without_payload = ratio.copy()
    i_last = list(bodies).index(last)
    without_payload[i_last] = (m1[i_last] - WITHIN.payload_kg) / m0[i_last]
    assert np.all(np.abs(without_payload[m0 > 0] - 1.0) <= 0.1 + 1e-12)
    assert np.any(np.abs(without_payload[m0 > 0] - 1.0) > 0.01)  # not all exact
    assert m1.sum() - m0.sum() == pytest.approx(WITHIN.payload_kg, abs=0.1 * m0.sum())
    f = a.model.dof_damping[dofs] / ref.model.dof_damping[dofs]
    assert np.all(np.abs(f - 1.0) <= 0.3 + 1e-12)
    np.testing.assert_array_equal(a.model.body_mass, b.model.body_mass)
    assert not np.array_equal(a.model.body_mass, c.model.body_mass)
    # the servo still holds the (heavier) arm at reset
    a.reset()
    for _ in range(50):
        a.step(a.data.qpos[a._qadr], np.zeros(7), np.zeros(7), 0.0)
    assert np.all(np.abs(a.data.qvel[a._dofadr]) < 0.5)


def test_encoders_carry_bias_and_bounded_noise() -> None:
    sim = Sim(errors=WITHIN, seed=2)
    m = sim.reset()
    bias = sim.errors.q_bias
    assert np.all(np.abs(bias) <= 1e-3) and np.any(np.abs(bias) > 1e-4)
    errs, derrs = [], []
    for _ in range(100):
        errs.append(m.q - sim.data.qpos[sim._qadr])
        derrs.append(m.dq - sim.data.qvel[sim._dofadr])
        m = sim.step(sim.data.qpos[sim._qadr].copy(), np.zeros(7), np.zeros(7), 0.0)
    e = np.array(errs) - bias
    assert np.all(np.abs(e) <= 1e-4 + 1e-12) and e.std() > 2e-5
    assert np.all(np.abs(np.array(derrs)) <= 3e-4 + 1e-12)


def test_encoder_bias_moves_the_links_not_the_servos() -> None:
    """An arm told to stay where its (biased) encoders say it is stays: the servo closes its
    loop on the same encoder, so the bias is a kinematic error only. (Before, the servo
    tracked the biased reference with the true angle and pulled every joint by its bias.)"""
    sim = Sim(errors=ErrorSpec(encoder_bias_rad=1e-3), seed=5)
    m = sim.reset()
    q_true0 = sim.data.qpos[sim._qadr].copy()
    assert np.abs(m.q - q_true0).max() > 3e-4  # the reading is off by the bias
    q_hold = m.q.copy()
    for _ in range(250):
        m = sim.step(q_hold, np.zeros(7), sim.data.qfrc_bias[sim._dofadr].copy(), 0.0)
    moved = np.abs(sim.data.qpos[sim._qadr] - q_true0).max()
    assert moved < 3e-5, f"the arm moved {moved * 1e3:.3f} mrad towards its encoders' bias"


def test_pixel_bias_drifts_at_the_rate_inside_the_bound() -> None:
    model = ErrorModel(WITHIN, 3, 7)
    t = np.arange(0.0, 20.0, 0.01)
    b = np.array([model.pixel_bias(ti) for ti in t])
    assert np.all(np.abs(b) <= 5.0 + 1e-9)
    rate = np.abs(np.diff(b, axis=0)) / 0.01
    assert rate.max() <= 3.0 + 1e-6 and np.median(rate) == pytest.approx(3.0)
    noisy = np.array([model.corrupt_pixel(1.0, 100.0, 100.0) for _ in range(500)])
    assert np.all(np.abs(noisy - 100.0 - np.array(model.pixel_bias(1.0))) <= 2.0 + 1e-9)


def test_frame_timing_jitter_and_drops() -> None:
    model = ErrorModel(WITHIN, 1, 7)
    ft = [model.frame_timing(0.05) for _ in range(2000)]
    lat = np.array([f.latency_s for f in ft])
    assert np.all(np.abs(lat - 0.05) <= 0.01 + 1e-12) and lat.std() > 0.003
    drops = np.mean([f.dropped for f in ft])
    assert 0.02 < drops < 0.09
    assert max(abs(f.stamp_error_s) for f in ft) <= WITHIN.timestamp_error_s


def test_demanded_torque_and_saturation_are_seen() -> None:
    sim = Sim()
    m = sim.reset()
    m = sim.step(m.q.copy(), np.zeros(7), np.zeros(7), 0.0)
    assert sim.torque_excess < 0 and not sim.torque_saturated
    big = np.zeros(7)
    big[1] = 10.0 * sim.tau_max[1]
    sim.step(m.q.copy(), np.zeros(7), big, 0.0)
    assert sim.torque_excess == pytest.approx(9.0 * sim.tau_max[1], rel=0.05)
    assert sim.torque_saturated
