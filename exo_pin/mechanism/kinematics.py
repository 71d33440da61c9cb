"""Closed-form kinematics of the leg: the study's closed-vector method, made consistent.

Everything here is in the study's frame (x forward, y down, metres, radians) and follows
``../shared/design/mechanism.md``: a direction angle ``φ`` is measured from the downward
vertical toward +x, ``d(φ) = (sin φ, cos φ)``.

The front chain is explicit in ``θ1…θ4``. The rear chain closes two loops: ``A6`` is the
intersection of the circles ``(O, l4)`` and ``(A3, l5)`` on the assembled branch, and the CS
strut runs from ``A6`` to ``A5 = A3 + a5·d(θ1 + θ2 − θ3)``.

The maths is written once over a small table of operations (:class:`Ops`) so the same code
serves NumPy arrays (:func:`closed_form`) and CasADi symbols (the independent Lagrange model).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ClosureError, ParameterError, StrokeError
from ..vocabulary import HUMAN_JOINTS
from .params import LegParams

__all__ = [
    "ACTUATED",
    "NUMPY_OPS",
    "POINTS",
    "LegPose",
    "Ops",
    "closed_form",
    "pose_expressions",
    "spring_reference_length_m",
]

ACTUATED = HUMAN_JOINTS
"""The four human joints, in the order of ``θ1…θ4``."""

POINTS = ("O", "A1", "A2", "A3", "A4", "A5", "A6", "toe")
"""The named points of the mechanism, in the study's notation."""


@dataclass(frozen=True)
class Ops:
    """The elementary functions the closed form needs, for one array/symbol library."""

    sin: Callable[[Any], Any]
    cos: Callable[[Any], Any]
    atan2: Callable[[Any, Any], Any]
    acos: Callable[[Any], Any]
    sqrt: Callable[[Any], Any]


NUMPY_OPS = Ops(np.sin, np.cos, np.arctan2, np.arccos, np.sqrt)


def pose_expressions(theta: tuple[Any, Any, Any, Any], p: LegParams, ops: Ops) -> dict[str, Any]:
    """The closed-form pose for one backend, without any feasibility check.

    Args:
        theta: ``(θ1, θ2, θ3, θ4)`` [rad], scalars, arrays or symbols.
        p: the leg parameters.
        ops: the elementary functions of the backend.

    Returns:
        A dict with the points ``O, A1 … A6, toe`` as ``(x, y)`` pairs [m], the angles
        ``alpha, beta, beta1`` [rad], the CS length ``L`` [m], the absolute link directions
        ``phi_waist, phi_thigh, phi_shank, phi_foot`` [rad] and ``cos_alpha_arg``, the argument
        of the arccos in ``α`` (the circles meet iff it lies in ``[-1, 1]``).
    """
    t1, t2, t3, t4 = theta
    L_ = p.lengths_m
    sin, cos = ops.sin, ops.cos

    phi_waist = t1
    phi_thigh = t1 + t2
    phi_shank = t1 + t2 - t3
    phi_foot = phi_shank + t4 + math.pi / 2

    a1 = (L_["l_b"], 0.0 * t1)
    a2 = (a1[0] + L_["l1"] * sin(phi_waist), a1[1] + L_["l1"] * cos(phi_waist))
    a3 = (a2[0] + L_["l2"] * sin(phi_thigh), a2[1] + L_["l2"] * cos(phi_thigh))
    a4 = (a3[0] + L_["l3"] * sin(phi_shank), a3[1] + L_["l3"] * cos(phi_shank))
    toe = (a4[0] + L_["l8"] * sin(phi_foot), a4[1] + L_["l8"] * cos(phi_foot))
    a5 = (a3[0] + L_["a5"] * sin(phi_shank), a3[1] + L_["a5"] * cos(phi_shank))

    l4, l5 = L_["l4"], L_["l5"]
    r2 = a3[0] ** 2 + a3[1] ** 2
    r = ops.sqrt(r2)
    cos_arg = (l4**2 + r2 - l5**2) / (2.0 * l4 * r)
    alpha = ops.atan2(a3[1], a3[0]) + ops.acos(cos_arg)
    a6 = (l4 * cos(alpha), l4 * sin(alpha))
    beta = ops.atan2(a3[0] - a6[0], a3[1] - a6[1])
    dx, dy = a5[0] - a6[0], a5[1] - a6[1]
    beta1 = ops.atan2(dx, dy)
    length = ops.sqrt(dx**2 + dy**2)
    return {
        "O": (0.0 * t1, 0.0 * t1),
        "A1": a1,
        "A2": a2,
        "A3": a3,
        "A4": a4,
        "A5": a5,
        "A6": a6,
        "toe": toe,
        "alpha": alpha,
        "beta": beta,
        "beta1": beta1,
        "L": length,
        "phi_waist": phi_waist,
        "phi_thigh": phi_thigh,
        "phi_shank": phi_shank,
        "phi_foot": phi_foot,
        "cos_alpha_arg": cos_arg,
    }


@dataclass(frozen=True)
class LegPose:
    """The closed-form pose of the leg for a batch of configurations (study frame).

    Attributes:
        theta_rad: the actuated angles ``θ1…θ4``, shape ``(..., 4)`` [rad].
        points_m: each point of :data:`POINTS` → its coordinates, shape ``(..., 2)`` [m].
        alpha_rad: rear strut angle from +x toward +y [rad].
        beta_rad: direction of ``A6→A3`` from the down vertical [rad].
        beta1_rad: direction of ``A6→A5`` (the CS) from the down vertical [rad].
        spring_length_m: CS length ``L = |A6A5|`` [m].
        closes: True where the two circles meet (the knee loop can close).
        in_stroke: True where ``l7 ≤ L ≤ l6 + l7``.
    """

    theta_rad: NDArray[np.float64]
    points_m: dict[str, NDArray[np.float64]]
    alpha_rad: NDArray[np.float64]
    beta_rad: NDArray[np.float64]
    beta1_rad: NDArray[np.float64]
    spring_length_m: NDArray[np.float64]
    closes: NDArray[np.bool_]
    in_stroke: NDArray[np.bool_]

    @property
    def feasible(self) -> NDArray[np.bool_]:
        """True where the mechanism can be assembled with the CS inside its stroke."""
        return self.closes & self.in_stroke


def _angles_deg(theta: NDArray[np.float64]) -> dict[str, float]:
    return {
        f"theta{i + 1} ({name})": math.degrees(float(theta[i])) for i, name in enumerate(ACTUATED)
    }


def closed_form(theta_rad: ArrayLike, params: LegParams, *, check: bool = True) -> LegPose:
    """Points and angles of the leg from the four human joint angles, in closed form.

    Args:
        theta_rad: ``(θ1, θ2, θ3, θ4)`` [rad], shape ``(4,)`` or ``(..., 4)``.
        params: the leg parameters.
        check: raise on the first configuration that cannot be assembled; with ``False``
            the infeasible entries are NaN (knee loop) and flagged in ``closes``/``in_stroke``.

    Raises:
        ClosureError: the circles ``(O, l4)`` and ``(A3, l5)`` do not meet (with ``check``).
        StrokeError: the CS length leaves ``[l7, l6 + l7]`` (with ``check``).
    """
    theta = np.asarray(theta_rad, dtype=float)
    if theta.shape[-1:] != (4,):
        raise ParameterError(
            f"theta_rad must have a last axis of 4 angles, however its shape is {theta.shape}"
        )
    t = tuple(theta[..., i] for i in range(4))
    with np.errstate(invalid="ignore"):
        e = pose_expressions(t, params, NUMPY_OPS)  # type: ignore[arg-type]
    cos_arg = np.asarray(e["cos_alpha_arg"])
    closes = np.abs(cos_arg) <= 1.0
    lo, hi = params.stroke_m
    length = np.asarray(e["L"])
    tol = 1e-12
    in_stroke = closes & (length >= lo - tol) & (length <= hi + tol)
    if check:
        bad = np.flatnonzero(~closes.reshape(-1))
        if bad.size:
            i = bad[0]
            th = theta.reshape(-1, 4)[i]
            a3 = np.array(
                [np.asarray(e["A3"][0]).reshape(-1)[i], np.asarray(e["A3"][1]).reshape(-1)[i]]
            )
            r = float(np.hypot(*a3))
            l4, l5 = params.l4_mm / 1000, params.l5_mm / 1000
            raise ClosureError(
                _angles_deg(th),
                f"|OA3| = {r * 1000:.2f} mm must lie in [|l4 - l5|, l4 + l5] = "
                f"[{abs(l4 - l5) * 1000:.2f}, {(l4 + l5) * 1000:.2f}] mm for the rear link "
                "to reach the knee",
            )
        bad = np.flatnonzero(~in_stroke.reshape(-1))
        if bad.size:
            i = bad[0]
            th = theta.reshape(-1, 4)[i]
            val = float(length.reshape(-1)[i])
            raise StrokeError(
                _angles_deg(th),
                f"the CS length L = {val * 1000:.2f} mm is outside its stroke "
                f"[l7, l6 + l7] = [{lo * 1000:.2f}, {hi * 1000:.2f}] mm",
            )
    points = {name: np.stack(np.broadcast_arrays(*e[name]), axis=-1) for name in POINTS}
    return LegPose(
        theta_rad=theta,
        points_m=points,
        alpha_rad=np.asarray(e["alpha"]),
        beta_rad=np.asarray(e["beta"]),
        beta1_rad=np.asarray(e["beta1"]),
        spring_length_m=length,
        closes=closes,
        in_stroke=in_stroke,
    )


def spring_reference_length_m(params: LegParams) -> float:
    """``L_ref``: the CS length in the neutral posture (all ``θ = 0``) [m]."""
    return float(closed_form(np.zeros(4), params, check=False).spring_length_m)
