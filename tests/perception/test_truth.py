"""TruthSource: same detections as the detector's geometry, same rate and latency semantics."""

from __future__ import annotations

import numpy as np
import pytest

from reactive_dsl.perception import PinholeCamera, TruthSource, measure

CAM = PinholeCamera(320, 240, 45.0)
R_DOWN = np.diag([1.0, -1.0, -1.0])
CAM_POS = np.array([0.0, 0.0, 0.6])


def test_noise_free_truth_measures_back_to_the_true_position() -> None:
    src = TruthSource(CAM, 0.04)
    for p in ([0.0, 0.0, 0.04], [0.1, -0.08, 0.04], [0.2, 0.1, 0.2]):
        det = src.detect(p, CAM_POS, R_DOWN)
        assert det is not None
        m = measure(det, CAM, 0.04, CAM_POS, R_DOWN)
        np.testing.assert_allclose(m.p_world, p, atol=1e-9)


def test_visibility_and_border_flags() -> None:
    src = TruthSource(CAM, 0.04)
    assert src.detect([0.0, 0.0, 1.0], CAM_POS, R_DOWN) is None  # behind the camera
    assert src.detect([2.0, 0.0, 0.04], CAM_POS, R_DOWN) is None  # far outside the image
    edge = CAM_POS + R_DOWN @ CAM.back_project(CAM.width - 0.5, CAM.cv, 0.56)
    det = src.detect(edge, CAM_POS, R_DOWN)
    assert det is not None and det.touches_border and 0.3 < det.confidence < 0.7
    assert not src.detect([0.0, 0.0, 0.04], CAM_POS, R_DOWN).touches_border


def test_noise_statistics_and_seed() -> None:
    a = TruthSource(CAM, 0.04, pixel_noise_px=0.5, depth_noise_m=0.003, seed=11)
    b = TruthSource(CAM, 0.04, pixel_noise_px=0.5, depth_noise_m=0.003, seed=11)
    p = np.array([0.02, 0.01, 0.04])
    exact = TruthSource(CAM, 0.04).detect(p, CAM_POS, R_DOWN)
    dets = [a.detect(p, CAM_POS, R_DOWN) for _ in range(2000)]
    assert dets[0] == b.detect(p, CAM_POS, R_DOWN), "same seed, same noise"
    du = np.array([d.u - exact.u for d in dets])
    rng = np.array([np.linalg.norm(measure(d, CAM, 0.04, CAM_POS, R_DOWN).p_cam) for d in dets])
    assert np.std(du) == pytest.approx(0.5, rel=0.1)
    assert np.std(rng) == pytest.approx(0.003, rel=0.1)


def test_rate_and_latency() -> None:
    src = TruthSource(CAM, 0.04, rate_hz=30.0, latency_s=0.05)
    p = np.array([0.0, 0.0, 0.04])
    arrivals = []
    for k in range(250):
        t = k * 0.004
        frame = src.step(t, p, CAM_POS, R_DOWN)
        if frame is not None:
            arrivals.append((t, frame.t_capture))
    arr = np.array(arrivals)
    assert 29 <= len(arr) <= 30  # one second at 30 Hz, minus what is still in flight
    gaps = np.diff(arr[:, 1])
    # Captured on the 30 Hz grid, each at the first 4 ms cycle at or after its due time.
    assert gaps.min() >= 1 / 30 - 0.004 - 1e-9 and gaps.max() <= 1 / 30 + 0.004 + 1e-9
    assert np.mean(gaps) == pytest.approx(1 / 30, abs=2e-4)
    delay = arr[:, 0] - arr[:, 1]
    assert delay.min() >= 0.05 - 1e-9 and delay.max() < 0.05 + 0.004 + 1e-9
