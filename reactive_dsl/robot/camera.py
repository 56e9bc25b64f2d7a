"""Pinhole intrinsics of the eye-in-hand camera (OpenCV convention, see docs/architecture.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class CameraIntrinsics:
    """Ideal pinhole camera: ``u = f x / z + cu``, ``v = f y / z + cv`` (pixels).

    Pixel centres are at integer coordinates (OpenCV), so the optical axis of a rendered image
    of width ``W`` passes through ``cu = (W - 1) / 2``.

    Attributes:
        width: Image width in pixels.
        height: Image height in pixels.
        fovy_deg: Vertical field of view in degrees.
        focal_px: Focal length in pixels (square pixels), ``(height / 2) / tan(fovy / 2)``.
        cu: Principal point, horizontal, in pixels.
        cv: Principal point, vertical, in pixels.
    """

    width: int
    height: int
    fovy_deg: float
    focal_px: float
    cu: float
    cv: float

    @classmethod
    def from_fovy(cls, width: int, height: int, fovy_deg: float) -> CameraIntrinsics:
        """Intrinsics of a centred pinhole with a vertical field of view ``fovy_deg`` (degrees)."""
        focal = 0.5 * height / math.tan(math.radians(fovy_deg) / 2.0)
        return cls(
            int(width), int(height), float(fovy_deg), focal, (width - 1) / 2, (height - 1) / 2
        )

    def resized(self, width: int, height: int) -> CameraIntrinsics:
        """The same lens (vertical field of view) rendered at another resolution."""
        return CameraIntrinsics.from_fovy(width, height, self.fovy_deg)

    @property
    def fovx_deg(self) -> float:
        """Horizontal field of view in degrees."""
        return math.degrees(2.0 * math.atan(0.5 * self.width / self.focal_px))
