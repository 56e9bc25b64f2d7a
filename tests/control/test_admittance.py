"""Admittance filter (13)–(14): closed-form step response, reference shift, anti-windup."""

from __future__ import annotations

import numpy as np
import pytest

from reactive_dsl.control.admittance import Admittance

TS = 0.004


def test_constant_force_gives_the_mass_damper_response() -> None:
    """Δẋ(t) = F/D (1 − exp(−D t / M)) for the continuous filter; (13) is its Euler form."""
    f = np.array([0.0, -40.0, 10.0])
    adm = Admittance(1.0, 20.0, TS)
    steps = 250
    for _ in range(steps):
        adm.update(f, np.zeros(3), np.zeros(3))
    exact = f / 20.0 * (1.0 - np.exp(-20.0 * TS * steps))
    np.testing.assert_allclose(adm.dx, exact, rtol=0.05)
    # discrete closed form of (13): Δẋ_k = F/D (1 − (1 − Ts D / M)^k)
    np.testing.assert_allclose(adm.dx, f / 20.0 * (1 - (1 - TS * 20.0) ** steps), rtol=1e-12)


def test_reference_is_shifted_by_one_cycle_of_the_deviation() -> None:
    adm = Admittance(2.0, 10.0, TS)
    adm.dx[:] = [0.1, 0.0, -0.2]
    x_ref, dx_ref = np.array([0.5, 0.3, 0.2]), np.array([0.01, 0.0, 0.0])
    f = np.array([4.0, 0.0, 0.0])
    acc = (f - 10.0 * np.array([0.1, 0.0, -0.2])) / 2.0
    adm.update(f, x_ref, dx_ref)
    np.testing.assert_allclose(
        x_ref, [0.5, 0.3, 0.2] + TS * np.array([0.1, 0, -0.2]) + 0.5 * TS**2 * acc
    )
    np.testing.assert_allclose(dx_ref, [0.01, 0, 0] + np.array([0.1, 0, -0.2]) + TS * acc)


def test_anti_windup_resets_to_what_the_robot_was_commanded() -> None:
    adm = Admittance(1.0, 20.0, TS)
    for _ in range(100):
        adm.update(np.array([0.0, -40.0, 0.0]), np.zeros(3), np.zeros(3))
    assert adm.dx[1] < -1.0
    # the wall stops the TCP: the QP's next velocity is zero although the plan wanted 0.05
    adm.anti_windup(np.zeros(3), np.array([0.0, 0.05, 0.0]))
    np.testing.assert_allclose(adm.dx, [0.0, -0.05, 0.0])
    # a tracking error in an axis the filter does not drive creates no deviation there
    adm.anti_windup(np.array([0.2, -0.05, 0.0]), np.array([0.1, 0.0, 0.0]))
    np.testing.assert_allclose(adm.dx, [0.0, -0.05, 0.0])
    # and the filter never grows beyond its own state
    adm.anti_windup(np.array([0.0, -1.0, 0.0]), np.zeros(3))
    np.testing.assert_allclose(adm.dx, [0.0, -0.05, 0.0])


def test_free_filter_decays_back_to_rest() -> None:
    adm = Admittance(1.0, 20.0, TS)
    adm.dx[:] = [1.0, 0.0, 0.0]
    for _ in range(500):
        adm.update(np.zeros(3), np.zeros(3), np.zeros(3))
    assert abs(adm.dx[0]) < 1e-8


def test_bad_parameters_are_rejected() -> None:
    with pytest.raises(ValueError):
        Admittance(0.0, 20.0, TS)
    with pytest.raises(ValueError):
        Admittance(1.0, -1.0, TS)
