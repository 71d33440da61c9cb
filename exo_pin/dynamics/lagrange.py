"""An independent Lagrange model of the leg in the four minimal coordinates ``θ1…θ4``.

This is the study's §5.1 (its eqs. 15–20) with the corrections of ``../shared/design/mechanism.md``:
the kinetic and potential energy of every moving body are written from the closed-form kinematics
(:func:`~exo_pin.mechanism.kinematics.pose_expressions`, evaluated on CasADi ``SX`` symbols) and the
equations of motion follow by automatic differentiation. It never uses Pinocchio, so it can verify
the closed-chain inverse dynamics built on it.

Study frame: x forward, y **down**, gravity ``g`` along +y, SI units ([m], [rad], [kg], [N],
[N·m], [J]). The stiffness is in [N/m] here (the parameter file holds ``k_N_per_mm``).

Everything is built explicitly by :func:`build_lagrange`; nothing is computed at import time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ParameterError
from ..mechanism.kinematics import Ops, pose_expressions, spring_reference_length_m
from ..mechanism.params import LegParams

__all__ = ["BODIES", "CASADI_OPS", "Body", "LagrangeModel", "body_expressions", "build_lagrange"]

CASADI_OPS = Ops(ca.sin, ca.cos, ca.atan2, ca.acos, ca.sqrt)
"""The elementary functions of :class:`exo_pin.mechanism.kinematics.Ops` for CasADi symbols."""

BODIES = (
    "waist",
    "thigh",
    "shank",
    "foot",
    "rear_strut",
    "rear_link",
    "cs_cylinder",
    "cs_rod",
)
"""The eight moving bodies, in the order of :func:`body_expressions`."""


@dataclass(frozen=True)
class Body:
    """One moving body, a uniform slender rod, as expressions of ``θ``.

    Attributes:
        name: one of :data:`BODIES`.
        mass_kg: its mass [kg].
        length_m: its length [m]; its inertia about the centre of mass is ``m·L²/12``.
        com: the centre of mass ``(x, y)`` in the study frame [m] (expressions).
        angle: an absolute orientation angle of its axis [rad] (expression); only its time
            derivative, the body's angular velocity, enters the energy.
    """

    name: str
    mass_kg: float
    length_m: float
    com: tuple[Any, Any]
    angle: Any

    @property
    def inertia_kg_m2(self) -> float:
        """The moment of inertia about the centre of mass, ``m·L²/12`` [kg·m²]."""
        return self.mass_kg * self.length_m**2 / 12.0


def _mid(a: tuple[Any, Any], b: tuple[Any, Any]) -> tuple[Any, Any]:
    return (0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]))


def body_expressions(pose: dict[str, Any], params: LegParams, ops: Ops) -> tuple[Body, ...]:
    """The eight moving bodies from a closed-form pose (any backend).

    Args:
        pose: the output of :func:`exo_pin.mechanism.kinematics.pose_expressions`.
        params: the leg parameters (masses [kg], lengths [mm]).
        ops: the elementary functions of the pose's backend.

    Returns:
        The bodies in the order of :data:`BODIES`. Orientation angles: the front links and
        the foot use their direction angles ``φ`` (from the down vertical toward +x); the rear
        strut uses ``α`` (from +x toward +y), the rear link ``β``, both CS bodies ``β1``.
    """
    L = params.lengths_m
    p = params
    sin, cos = ops.sin, ops.cos
    a6, a5, b1 = pose["A6"], pose["A5"], pose["beta1"]
    half6, half7 = 0.5 * L["l6"], 0.5 * L["l7"]
    cyl_com = (a6[0] + half6 * sin(b1), a6[1] + half6 * cos(b1))
    rod_com = (a5[0] - half7 * sin(b1), a5[1] - half7 * cos(b1))
    return (
        Body("waist", p.m2_kg, L["l1"], _mid(pose["A1"], pose["A2"]), pose["phi_waist"]),
        Body("thigh", p.m3_kg, L["l2"], _mid(pose["A2"], pose["A3"]), pose["phi_thigh"]),
        Body("shank", p.m4_kg, L["l3"], _mid(pose["A3"], pose["A4"]), pose["phi_shank"]),
        Body("foot", p.m8_kg, L["l8"], _mid(pose["A4"], pose["toe"]), pose["phi_foot"]),
        Body("rear_strut", p.m5_kg, L["l4"], _mid(pose["O"], a6), pose["alpha"]),
        Body("rear_link", p.m6_kg, L["l5"], _mid(a6, pose["A3"]), pose["beta"]),
        Body("cs_cylinder", p.m7_cylinder_kg, L["l6"], cyl_com, b1),
        Body("cs_rod", p.m7_rod_kg, L["l7"], rod_com, b1),
    )


@dataclass(frozen=True)
class LagrangeModel:
    r"""The leg's minimal-coordinate Lagrange model (study frame, SI units).

    Coordinates ``θ = (θ1, θ2, θ3, θ4)`` (waist, hip, knee, ankle) [rad]. Each moving body
    ``b`` (waist link, thigh, shank, foot, rear strut ``OA6``, rear link ``A6A3``, CS cylinder,
    CS rod) is a uniform slender rod of mass ``m_b`` and length ``l_b`` with centre of mass
    ``c_b(θ)`` and absolute angle ``φ_b(θ)`` from the closed form::

        v_b = ∂c_b/∂θ · θ̇,   ω_b = ∂φ_b/∂θ · θ̇,   I_b = m_b l_b² / 12
        T(θ, θ̇) = Σ_b ½ m_b |v_b|² + ½ I_b ω_b² = ½ θ̇ᵀ M(θ) θ̇
        V(θ)    = − Σ_b m_b g y_b                 (y down, gravity along +y)

    The CS spring, of length ``L(θ) = |A6A5|`` and reference ``L_ref = L(0)``, pushes ``A5``
    away from ``A6`` with ``F = F0 + k (L_ref − L)``; its energy and generalized force are::

        U_s(θ) = − ∫_{L_ref}^{L} F dL = − F0 (L − L_ref) + ½ k (L − L_ref)²
        Q_s(θ) = F · ∂L/∂θ = − ∂U_s/∂θ

    (compression-only: ``F = max(0, F0 + k (L_ref − L))``, not smoothed, and no ``U_s``).
    The torques at the human joints, positive along positive ``θ_i`` [N·m], are::

        τ = d/dt(∂T/∂θ̇) − ∂T/∂θ + ∂V/∂θ − Q_s
          = M(θ) θ̈ + (∂(∂T/∂θ̇)/∂θ) θ̇ − ∂T/∂θ + ∂V/∂θ − Q_s

    so that ``τ·θ̇ = d(T + V + U_s)/dt``.

    Attributes:
        params: the leg parameters the model was built from.
        L_ref_m: the CS reference length ``L_ref`` [m].
        torques: ``(theta[4], dtheta[4], ddtheta[4], k_N_per_m, F0_N) -> tau[4]`` [N·m].
        torques_compression_only: the same with ``F = max(0, F0 + k (L_ref − L))``.
        mass_matrix: ``theta -> M`` (4×4) [kg·m²].
        kinetic_energy: ``(theta, dtheta) -> T`` [J].
        potential_energy: ``theta -> V`` (gravity only, zero at ``y = 0``) [J].
        spring_energy: ``(theta, k_N_per_m, F0_N) -> U_s`` [J].
        spring_length: ``theta -> L`` [m].
        spring_force: ``(theta, k_N_per_m, F0_N) -> F`` [N] (linear law).
        spring_generalized_force: ``(theta, k_N_per_m, F0_N) -> Q_s[4]`` [N·m] (linear law).
    """

    params: LegParams
    L_ref_m: float
    torques: ca.Function
    torques_compression_only: ca.Function
    mass_matrix: ca.Function
    kinetic_energy: ca.Function
    potential_energy: ca.Function
    spring_energy: ca.Function
    spring_length: ca.Function
    spring_force: ca.Function
    spring_generalized_force: ca.Function

    def torques_batch(
        self,
        theta_rad: ArrayLike,
        dtheta_rad_s: ArrayLike,
        ddtheta_rad_s2: ArrayLike,
        *,
        k_N_per_m: float | None = None,
        F0_N: float | None = None,
        compression_only: bool = False,
    ) -> NDArray[np.float64]:
        """The joint torques for N samples at once (``Function.map``).

        Args:
            theta_rad: joint angles ``θ``, shape ``(N, 4)`` [rad].
            dtheta_rad_s: joint velocities ``θ̇``, shape ``(N, 4)`` [rad/s].
            ddtheta_rad_s2: joint accelerations ``θ̈``, shape ``(N, 4)`` [rad/s²].
            k_N_per_m: spring stiffness [N/m]; ``None`` takes ``params.k_N_per_mm``.
            F0_N: spring preload [N]; ``None`` takes ``params.F0_N``.
            compression_only: use ``F = max(0, F0 + k (L_ref − L))``.

        Returns:
            ``τ``, shape ``(N, 4)`` [N·m].

        Raises:
            ValueError: the arrays do not have the same shape ``(N, 4)``.
            ParameterError: the stiffness is negative or either spring value is not finite.
        """
        k = self.params.k_N_per_mm * 1000.0 if k_N_per_m is None else k_N_per_m
        f0 = self.params.F0_N if F0_N is None else F0_N
        for name, value in (("k_N_per_m", k), ("F0_N", f0)):
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ParameterError(f"{name} must be a number, however it is {value!r}")
            if not math.isfinite(value):
                raise ParameterError(f"{name} must be finite, however it is {value!r}")
        if k < 0:
            raise ParameterError(f"k_N_per_m must be >= 0, however it is {k}")
        arrays = _as_samples(
            theta_rad=theta_rad, dtheta_rad_s=dtheta_rad_s, ddtheta_rad_s2=ddtheta_rad_s2
        )
        n = arrays[0].shape[0]
        fun = self.torques_compression_only if compression_only else self.torques
        out = fun.map(n, "serial")(
            *(a.T for a in arrays), np.full((1, n), float(k)), np.full((1, n), float(f0))
        )
        return np.asarray(out, dtype=float).T


def _as_samples(**arrays: ArrayLike) -> list[NDArray[np.float64]]:
    out = []
    shape = None
    for name, value in arrays.items():
        a = np.asarray(value, dtype=float)
        if a.ndim == 1:
            a = a.reshape(1, -1)
        if a.ndim != 2 or a.shape[1] != 4 or a.shape[0] < 1:
            raise ParameterError(f"{name} must have shape (N, 4), however its shape is {a.shape}")
        if shape is not None and a.shape != shape:
            raise ParameterError(
                f"{name} must have the shape of theta_rad {shape}, however it is {a.shape}"
            )
        shape = a.shape
        out.append(a)
    return out


def build_lagrange(params: LegParams) -> LagrangeModel:
    """Build the Lagrange model of the leg for one set of parameters.

    Args:
        params: the leg parameters (lengths [mm], masses [kg], ``g_m_s2``).

    Returns:
        The model, its CasADi ``SX`` functions ready to evaluate (see :class:`LagrangeModel`).
    """
    th = ca.SX.sym("theta", 4)
    dth = ca.SX.sym("dtheta", 4)
    ddth = ca.SX.sym("ddtheta", 4)
    k = ca.SX.sym("k_N_per_m")
    f0 = ca.SX.sym("F0_N")
    g = params.g_m_s2
    l_ref = spring_reference_length_m(params)

    pose = pose_expressions((th[0], th[1], th[2], th[3]), params, CASADI_OPS)
    T = ca.SX(0.0)
    V = ca.SX(0.0)
    for body in body_expressions(pose, params, CASADI_OPS):
        com = ca.vertcat(*body.com)
        v = ca.jtimes(com, th, dth)
        w = ca.jtimes(body.angle, th, dth)
        T += 0.5 * body.mass_kg * ca.dot(v, v) + 0.5 * body.inertia_kg_m2 * w**2
        V += -body.mass_kg * g * com[1]

    length = pose["L"]
    dL = ca.gradient(length, th)
    force = f0 + k * (l_ref - length)
    force_c = ca.fmax(0.0, force)
    U_s = -f0 * (length - l_ref) + 0.5 * k * (length - l_ref) ** 2

    p = ca.gradient(T, dth)
    # T is a quadratic form in θ̇, so its Hessian does not depend on θ̇: drop the zeros.
    M = ca.substitute(ca.jacobian(p, dth), dth, ca.SX.zeros(4))
    M = 0.5 * (M + M.T)
    tau_free = M @ ddth + ca.jtimes(p, th, dth) - ca.gradient(T, th) + ca.gradient(V, th)
    tau = tau_free - force * dL
    tau_c = tau_free - force_c * dL

    opts = {"cse": True}
    spring_in, spring_names = [th, k, f0], ["theta", "k_N_per_m", "F0_N"]
    dyn_in = [th, dth, ddth, k, f0]
    dyn_names = ["theta", "dtheta", "ddtheta", "k_N_per_m", "F0_N"]
    return LagrangeModel(
        params=params,
        L_ref_m=l_ref,
        torques=ca.Function("lagrange_torques", dyn_in, [tau], dyn_names, ["tau"], opts),
        torques_compression_only=ca.Function(
            "lagrange_torques_compression_only", dyn_in, [tau_c], dyn_names, ["tau"], opts
        ),
        mass_matrix=ca.Function("lagrange_mass_matrix", [th], [M], ["theta"], ["M"], opts),
        kinetic_energy=ca.Function(
            "lagrange_kinetic_energy", [th, dth], [T], ["theta", "dtheta"], ["T"], opts
        ),
        potential_energy=ca.Function(
            "lagrange_potential_energy", [th], [V], ["theta"], ["V"], opts
        ),
        spring_energy=ca.Function(
            "lagrange_spring_energy", spring_in, [U_s], spring_names, ["U_s"], opts
        ),
        spring_length=ca.Function("lagrange_spring_length", [th], [length], ["theta"], ["L"]),
        spring_force=ca.Function(
            "lagrange_spring_force", spring_in, [force], spring_names, ["F"], opts
        ),
        spring_generalized_force=ca.Function(
            "lagrange_spring_generalized_force",
            spring_in,
            [force * dL],
            spring_names,
            ["Q_s"],
            opts,
        ),
    )
