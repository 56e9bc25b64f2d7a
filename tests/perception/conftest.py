"""Shared geometry helpers for the perception tests."""

from __future__ import annotations

import numpy as np


def look_rotation(cam_pos: np.ndarray, target: np.ndarray, u: float, v: float, cam) -> np.ndarray:
    """World-from-camera rotation (OpenCV) that images ``target``'s centre ray at pixel (u, v).

    Args:
        cam_pos: Camera origin, shape (3,), m.
        target: Point to image, shape (3,), m.
        u: Desired column of the point's pinhole projection, px.
        v: Desired row, px.
        cam: A PinholeCamera.

    Returns:
        Rotation, shape (3, 3).
    """
    z = target - cam_pos
    z = z / np.linalg.norm(z)
    up = np.array([0.0, 0.0, 1.0])
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-6:
        x = np.array([1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R_look = np.column_stack([x, y, z])  # optical axis through the target
    d = np.array([(u - cam.cu) / cam.f, (v - cam.cv) / cam.f, 1.0])
    d /= np.linalg.norm(d)
    # R_off maps e_z to d (rotation about e_z x d); then R = R_look R_off^T.
    axis = np.cross([0.0, 0.0, 1.0], d)
    s, c = np.linalg.norm(axis), d[2]
    if s < 1e-12:
        return R_look
    k = axis / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    R_off = np.eye(3) + s * K + (1 - c) * K @ K
    return R_look @ R_off.T
