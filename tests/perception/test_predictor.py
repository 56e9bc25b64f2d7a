"""TargetEstimator: latency compensation, loss after the grace period, no invented positions."""

from __future__ import annotations

import numpy as np
import pytest

from reactive_dsl.perception import PinholeCamera, TargetEstimator, TruthSource

CAM = PinholeCamera(320, 240, 45.0)
R_DOWN = np.diag([1.0, -1.0, -1.0])  # camera looking straight down, image x along world x
CAM_POS = np.array([0.0, 0.0, 0.6])
TS = 0.004


def _run(latency: float, noise_px: float, noise_m: float, vel: np.ndarray, t_end: float = 3.0):
    """Constant-velocity target seen by a 30 Hz camera; returns (t, error (m)) per 250 Hz cycle."""
    src = TruthSource(
        CAM, 0.04, latency_s=latency, pixel_noise_px=noise_px, depth_noise_m=noise_m, seed=4
    )
    est = TargetEstimator(CAM, 0.04)
    p0 = np.array([-0.12, 0.06, 0.04])
    out = []
    for k in range(round(t_end / TS)):
        t = k * TS
        p = p0 + vel * t
        frame = src.step(t, p, CAM_POS, R_DOWN)
        if frame is not None:
            est.add_frame(*frame)
        e = est.estimate(t)
        out.append((t, np.linalg.norm(e.position - p) if e.valid else np.nan, e.valid, e.lost))
    return np.array(out, dtype=float), est


def test_latency_is_compensated_for_a_constant_velocity_target() -> None:
    vel = np.array([0.08, -0.04, 0.0])
    rows, _ = _run(latency=0.05, noise_px=0.0, noise_m=0.0, vel=vel)
    settled = rows[rows[:, 0] > 1.0, 1]
    lag_error = np.linalg.norm(vel) * (0.05 + 1 / 30)  # a filter that ignored the delay
    msg = (
        f"noise-free: max err {1e3 * settled.max():.3f} mm "
        f"(no compensation: ~{1e3 * lag_error:.1f} mm)"
    )
    assert settled.max() < 0.5e-3, msg

    rows, _ = _run(latency=0.05, noise_px=0.3, noise_m=0.002, vel=vel)
    settled = rows[rows[:, 0] > 1.0, 1]
    msg = (
        f"0.3 px / 2 mm noise: mean err {1e3 * settled.mean():.2f} mm, "
        f"max {1e3 * settled.max():.2f} mm (no compensation: ~{1e3 * lag_error:.1f} mm)"
    )
    assert settled.mean() < 2e-3 and settled.max() < 5e-3, msg


def test_no_position_before_first_detection() -> None:
    est = TargetEstimator(CAM, 0.04, grace_s=0.3)
    e = est.estimate(0.0)
    assert not e.valid and not e.lost and np.isnan(e.position).all() and e.age_s == np.inf
    for k in range(1, 10):  # frames without the target
        est.add_frame(k / 30, None, CAM_POS, R_DOWN)
    e = est.estimate(10 / 30)
    assert not e.valid and e.lost, "never seen for longer than the grace period: lost"
    assert np.isnan(e.position).all(), "no position may be invented"


def test_lost_after_grace_period_and_recovery() -> None:
    grace = 0.3
    src = TruthSource(CAM, 0.04, latency_s=0.05)
    est = TargetEstimator(CAM, 0.04, grace_s=grace)
    p = np.array([0.05, 0.0, 0.04])
    hidden_from = 1.0
    t_lost = None
    for k in range(round(2.0 / TS)):
        t = k * TS
        visible = t < hidden_from
        frame = src.step(
            t, p if visible else p + np.array([0.0, 0.0, 5.0]), CAM_POS, R_DOWN
        )  # 5 m up: unseen
        if frame is not None:
            est.add_frame(*frame)
        e = est.estimate(t)
        if e.lost and t_lost is None:
            t_lost = t
        if t_lost is None and t > 0.1:
            assert e.valid, f"valid expected at t={t:.3f} s"
    assert t_lost is not None
    last_capture = est.last_detection_time
    assert last_capture < hidden_from
    assert t_lost == pytest.approx(last_capture + grace, abs=TS + 1e-9), (
        f"lost at {t_lost:.3f} s, last detection captured at {last_capture:.3f} s, grace {grace} s"
    )
    e = est.estimate(2.0)
    assert e.lost and not e.valid and np.allclose(e.velocity, 0.0)
    # A detection after the loss restarts the track (old velocity forgotten).
    moved = np.array([-0.05, 0.02, 0.04])
    det = src.detect(moved, CAM_POS, R_DOWN)
    assert est.add_frame(2.1, det, CAM_POS, R_DOWN)
    e = est.estimate(2.1)
    assert e.valid and not e.lost
    np.testing.assert_allclose(e.position, moved, atol=1e-9)


def test_outlier_is_rejected_then_accepted_if_persistent() -> None:
    src = TruthSource(CAM, 0.04)
    est = TargetEstimator(CAM, 0.04, max_rejections=3)
    p = np.array([0.0, 0.0, 0.04])
    for k in range(10):
        assert est.add_frame(k / 30, src.detect(p, CAM_POS, R_DOWN), CAM_POS, R_DOWN)
    jumped = p + np.array([0.15, 0.0, 0.0])
    det = src.detect(jumped, CAM_POS, R_DOWN)
    assert not est.add_frame(10 / 30, det, CAM_POS, R_DOWN), "a 15 cm jump is gated out once"
    assert np.linalg.norm(est.estimate(10 / 30).position - p) < 1e-3
    assert not est.add_frame(11 / 30, det, CAM_POS, R_DOWN)
    assert est.add_frame(12 / 30, det, CAM_POS, R_DOWN), "a persistent jump restarts the track"
    np.testing.assert_allclose(est.estimate(12 / 30).position, jumped, atol=1e-9)
    assert not est.add_frame(12 / 30, det, CAM_POS, R_DOWN), "stale frames are ignored"


def test_a_resting_target_gets_no_velocity_made_of_noise() -> None:
    """Noise on a resting object makes the filter's velocity wander; it is reported (and
    extrapolated with) only once significant, so the resting object stays put. A moving one
    still gets its velocity (the latency test above)."""
    p = np.array([-0.12, 0.06, 0.04])

    def run(motion_chi2: float) -> tuple[np.ndarray, np.ndarray]:
        src = TruthSource(CAM, 0.04, latency_s=0.05, pixel_noise_px=1.0, depth_noise_m=0.005,
                          seed=11)  # fmt: skip
        est = TargetEstimator(CAM, 0.04, motion_chi2=motion_chi2)
        speeds, errs = [], []
        for k in range(round(3.0 / TS)):
            t = k * TS
            frame = src.step(t, p, CAM_POS, R_DOWN)
            if frame is not None:
                est.add_frame(*frame)
            e = est.estimate(t)
            if e.valid and t > 0.5:
                speeds.append(np.linalg.norm(e.velocity))
                errs.append(np.linalg.norm(e.position - p))
        return np.array(speeds), np.array(errs)

    gated, gated_err = run(11.34)
    raw, raw_err = run(0.0)
    assert (gated == 0.0).mean() > 0.95, f"moving in {(gated > 0).mean():.0%} of cycles"
    assert raw.max() > 5e-3  # without the gate the noise is a velocity of several mm/s
    assert gated_err.max() < raw_err.max()
