"""The workspace of the spring's deformation (the study's §5.2, Fig. 8).

The compression ``x = L_ref − L`` of the CS over a grid of the four human joint angles. ``L``
depends on ``θ1, θ2, θ3`` only (the foot does not touch either loop), so the sweep evaluates the
closed form on the 3-D grid and counts each result once per ``θ4`` value; ``brute_force=True``
evaluates every 4-D configuration instead (the tests check both agree).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..errors import ParameterError
from .kinematics import closed_form, spring_reference_length_m
from .params import LegParams

if TYPE_CHECKING:
    from .leg import Leg

__all__ = ["STUDY_RANGES_DEG", "WorkspaceResult", "compression_by_closure", "spring_workspace"]

STUDY_RANGES_DEG: tuple[tuple[float, float], ...] = (
    (-40.0, 40.0),
    (-40.0, 40.0),
    (-50.0, 50.0),
    (-20.0, 20.0),
)
"""The study's §5.2 ranges of ``θ1…θ4`` [deg]."""


@dataclass(frozen=True)
class WorkspaceResult:
    """The spring-deformation workspace over a grid.

    Attributes:
        axes_deg: the grid values of ``θ1…θ4`` [deg].
        compression_m: ``x = L_ref − L`` on the ``θ1 × θ2 × θ3`` grid [m] (NaN where the knee
            loop cannot close); it does not depend on ``θ4``.
        closes: where the knee loop closes, same shape.
        in_stroke: where, besides, ``L`` lies inside the CS stroke ``[l7, l6 + l7]``.
        reference_length_m: ``L_ref`` [m].
        x_min_m, x_max_m: the extremes of ``x`` where the loop closes [m].
        argmin_deg, argmax_deg: ``(θ1, θ2, θ3, θ4)`` there [deg] (``θ4`` is the first grid value:
            every ``θ4`` gives the same ``x``).
        x_min_in_stroke_m, x_max_in_stroke_m: the extremes where the CS stays in its stroke [m].
        n_configurations: number of 4-D grid points.
        infeasible_fraction: fraction of the grid where the knee loop cannot close.
        out_of_stroke_fraction: fraction where it closes but ``L`` leaves the stroke.
    """

    axes_deg: tuple[NDArray[np.float64], ...]
    compression_m: NDArray[np.float64]
    closes: NDArray[np.bool_]
    in_stroke: NDArray[np.bool_]
    reference_length_m: float
    x_min_m: float
    x_max_m: float
    argmin_deg: tuple[float, float, float, float]
    argmax_deg: tuple[float, float, float, float]
    x_min_in_stroke_m: float
    x_max_in_stroke_m: float
    n_configurations: int
    infeasible_fraction: float
    out_of_stroke_fraction: float

    def summary(self) -> dict[str, object]:
        """The scalar results as a JSON-ready dict (SI units, angles in degrees)."""
        return {
            "x_min_m": self.x_min_m,
            "x_max_m": self.x_max_m,
            "argmin_deg": list(self.argmin_deg),
            "argmax_deg": list(self.argmax_deg),
            "x_min_in_stroke_m": self.x_min_in_stroke_m,
            "x_max_in_stroke_m": self.x_max_in_stroke_m,
            "infeasible_fraction": self.infeasible_fraction,
            "out_of_stroke_fraction": self.out_of_stroke_fraction,
            "n_configurations": self.n_configurations,
            "reference_length_m": self.reference_length_m,
            "step_deg": float(self.axes_deg[0][1] - self.axes_deg[0][0])
            if self.axes_deg[0].size > 1
            else None,
            "ranges_deg": [[float(a[0]), float(a[-1])] for a in self.axes_deg],
            "note": "x = L_ref - L (positive = compressed); x does not depend on theta4 (ankle)",
        }


def _axis(lo: float, hi: float, step: float) -> NDArray[np.float64]:
    n = int(np.floor((hi - lo) / step + 1e-9)) + 1
    return np.asarray(lo + step * np.arange(n), dtype=np.float64)


def spring_workspace(
    params: LegParams,
    step_deg: float = 1.0,
    ranges_deg: tuple[tuple[float, float], ...] = STUDY_RANGES_DEG,
    *,
    brute_force: bool = False,
) -> WorkspaceResult:
    """Sweep the spring compression over a grid of the human joint angles.

    Args:
        params: the leg parameters.
        step_deg: grid step [deg] (> 0).
        ranges_deg: ``(lo, hi)`` of ``θ1…θ4`` [deg]; default the study's §5.2 ranges.
        brute_force: evaluate every 4-D grid point instead of exploiting ``x ⟂ θ4``.
    """
    if not np.isfinite(step_deg) or step_deg <= 0:
        raise ParameterError(
            f"step_deg must be a positive number of degrees, however it is {step_deg}"
        )
    if len(ranges_deg) != 4 or any(lo > hi for lo, hi in ranges_deg):
        raise ParameterError(
            f"ranges_deg must be four (lo, hi) pairs with lo <= hi, got {ranges_deg}"
        )
    axes = tuple(_axis(lo, hi, step_deg) for lo, hi in ranges_deg)
    n4 = axes[3].size
    L_ref = spring_reference_length_m(params)

    if brute_force:
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
        pose = closed_form(np.radians(grid), params, check=False)
        x4 = L_ref - pose.spring_length_m
        closes4, stroke4 = pose.closes, pose.in_stroke
        # Collapse θ4 only after checking it really does not matter.
        x = x4[..., 0]
        closes, in_stroke = closes4[..., 0], stroke4[..., 0]
        counts_closes = int(closes4.sum())
        counts_stroke = int(stroke4.sum())
        flat_x = np.where(closes4, x4, np.nan)
    else:
        g1, g2, g3 = np.meshgrid(*(np.radians(a) for a in axes[:3]), indexing="ij")
        theta = np.stack([g1, g2, g3, np.zeros_like(g1)], axis=-1)
        pose = closed_form(theta, params, check=False)
        x = L_ref - pose.spring_length_m
        closes, in_stroke = pose.closes, pose.in_stroke
        counts_closes = int(closes.sum()) * n4
        counts_stroke = int(in_stroke.sum()) * n4
        flat_x = np.where(closes, x, np.nan)[..., None]

    x = np.where(closes, x, np.nan)
    n_total = int(np.prod([a.size for a in axes]))

    def at(idx: tuple[int, ...]) -> tuple[float, float, float, float]:
        i1, i2, i3 = idx[:3]
        i4 = idx[3] if len(idx) > 3 else 0
        return (float(axes[0][i1]), float(axes[1][i2]), float(axes[2][i3]), float(axes[3][i4]))

    if not np.any(closes):
        nan = float("nan")
        argn = (nan, nan, nan, nan)
        return WorkspaceResult(
            axes, x, closes, in_stroke, L_ref, nan, nan, argn, argn, nan, nan, n_total, 1.0, 0.0
        )
    i_min = np.unravel_index(np.nanargmin(flat_x), flat_x.shape)
    i_max = np.unravel_index(np.nanargmax(flat_x), flat_x.shape)
    xs = np.where(in_stroke, x, np.nan)
    has_stroke = bool(np.any(in_stroke))
    return WorkspaceResult(
        axes_deg=axes,
        compression_m=x,
        closes=closes,
        in_stroke=in_stroke,
        reference_length_m=L_ref,
        x_min_m=float(np.nanmin(flat_x)),
        x_max_m=float(np.nanmax(flat_x)),
        argmin_deg=at(tuple(int(i) for i in i_min)),
        argmax_deg=at(tuple(int(i) for i in i_max)),
        x_min_in_stroke_m=float(np.nanmin(xs)) if has_stroke else float("nan"),
        x_max_in_stroke_m=float(np.nanmax(xs)) if has_stroke else float("nan"),
        n_configurations=n_total,
        infeasible_fraction=1.0 - counts_closes / n_total,
        out_of_stroke_fraction=(counts_closes - counts_stroke) / n_total,
    )


def compression_by_closure(mech: Leg, theta_deg: tuple[float, ...], steps: int = 20) -> float:
    """The CS compression ``x = L_ref − L`` [m] at ``θ1…θ4`` by Pinocchio's numeric closure.

    An independent route to :func:`spring_workspace`'s closed form: the loops are closed by
    Newton from the reference assembly along ``steps`` equal steps to ``theta_deg`` (staying on
    the assembly branch), and the CS length is read from the closed configuration.
    """
    from .closure import solve_closure

    target = np.radians(np.asarray(theta_deg, dtype=float))
    q = mech.q_reference
    for s in np.linspace(0.0, 1.0, steps + 1)[1:]:
        q = solve_closure(mech, s * target, q_guess=q, check_limits=False).q
    length = float(mech.study_from_q(q[None, :])["spring_length_m"][0])
    return float(mech.reference_length_m - length)
