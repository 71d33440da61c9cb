"""The camera of the viewer: a side view of the sagittal x-z plane."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["SideCamera"]


@dataclass(frozen=True)
class SideCamera:
    """A perspective camera on the ``−y`` side of the sagittal x-z plane, looking along ``+y``.

    On screen ``x`` (forward) points right and ``z`` up. The viewer aims at the scene origin,
    so the drawing is shifted by ``−centre``: world point ``centre`` appears mid-screen.

    Attributes:
        centre_xz_m: the world point ``(x, z)`` at the middle of the view [m].
        distance_m: camera to the x-z plane [m].
        fov_deg: vertical field of view [deg].
    """

    centre_xz_m: tuple[float, float]
    distance_m: float
    fov_deg: float = 30.0

    @classmethod
    def fit(
        cls,
        lo_xz_m: ArrayLike,
        hi_xz_m: ArrayLike,
        *,
        aspect: float = 4 / 3,
        fov_deg: float = 30.0,
        margin: float = 1.12,
    ) -> SideCamera:
        """The camera that shows the box ``[lo, hi]`` of the x-z plane whole at ``aspect``."""
        lo, hi = np.asarray(lo_xz_m, float), np.asarray(hi_xz_m, float)
        half = 0.5 * (hi - lo) * margin
        tan = math.tan(math.radians(fov_deg) / 2)
        distance = max(half[1] / tan, half[0] / (tan * aspect))
        centre = 0.5 * (hi + lo)
        return cls((float(centre[0]), float(centre[1])), float(distance), fov_deg)

    @property
    def scene_offset(self) -> NDArray[np.float64]:
        """The 4×4 transform of the drawing: a translation by ``−centre``."""
        m = np.eye(4)
        m[0, 3], m[2, 3] = -self.centre_xz_m[0], -self.centre_xz_m[1]
        return m

    @property
    def viewer_position(self) -> list[float]:
        """The camera's ``position`` in meshcat's ``/Cameras/default/rotated`` frame.

        That frame is the world turned by +90° about ``x`` (three.js is y-up), so its ``z``
        axis is the world's ``−y``.
        """
        return [0.0, 0.0, float(self.distance_m)]

    def project(
        self, points_m: ArrayLike, width_px: int = 1024, height_px: int = 768
    ) -> NDArray[np.float64]:
        """Pixel coordinates ``(column, row)`` of world points ``(..., 3)`` in a screenshot."""
        p = np.asarray(points_m, dtype=float)
        depth = p[..., 1] + self.distance_m
        f = 0.5 * height_px / math.tan(math.radians(self.fov_deg) / 2)
        col = 0.5 * width_px + f * (p[..., 0] - self.centre_xz_m[0]) / depth
        row = 0.5 * height_px - f * (p[..., 2] - self.centre_xz_m[1]) / depth
        return np.stack([col, row], axis=-1)
