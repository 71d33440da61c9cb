"""The wearer's joint moments with the device on: closed-chain inverse dynamics on a moving base.

With ``τ = rnea(q, v, a, f_ext)`` on the combined model (ground loads applied), the passive rows
give the pin reactions and the wearer's coordinates take the rest:

    τ_p − τ_spring,p = C_pᵀ·λ,         u = Jᵀ·(τ_h − C_hᵀ·λ),

where ``C`` is the in-plane pin Jacobian (:mod:`exo_pin.wearer.motion`), ``J`` the human model's
coupling Jacobian (``v_pin = J·v``) and ``τ_spring`` the CS force on its slide. Every human
coordinate is actuated, the pelvis's included: its generalized forces are the residuals, as
OpenSim reports them.

All frames at once: ``rnea(q, v, a, f_ext)`` by
:meth:`~exo_pin.dynamics.tree_batch.TreeBatch.rnea` on the kinematics :func:`follow` already
made (equal to Pinocchio's frame by frame, tested), the pin reactions by one batched solve.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..dynamics.spring import SpringLaw
from ..dynamics.tree_batch import TreeBatch
from ..human.osim import PointLoad
from .device import WearerModel
from .motion import WearerMotion

__all__ = [
    "WearerMoments",
    "end_stop_forces",
    "external_wrenches",
    "pin_force_response",
    "spring_response",
    "wearer_moments",
]


@dataclass(frozen=True)
class WearerMoments:
    """The wearer's generalized forces over a motion, for one condition.

    Attributes:
        u: ``(T, n)`` generalized forces of the wearer's coordinates (OpenSim order) [N·m or N].
        pin_forces: ``(T, 4·sides)`` the in-plane pin reactions λ (device plane axes, on the
            device side) [N].
        spring_force_N: ``{side: (T,)}`` the CS force (0 without a spring).
        stop_force_N: ``{side: (T,)}`` the CS's end stops' force (empty without stops).
    """

    u: NDArray[np.float64]
    pin_forces: NDArray[np.float64]
    spring_force_N: dict[str, NDArray[np.float64]]
    stop_force_N: dict[str, NDArray[np.float64]] = field(default_factory=dict)


def end_stop_forces(wm: WearerModel, motion: WearerMotion) -> dict[str, NDArray[np.float64]]:
    """The CS's end stops, elastic and stiff: beyond full extension ``l6 + l7`` the stop pulls
    the rod back, below ``l7`` (the rod bottomed out) it pushes: ``F = −k_s·(L − (l6 + l7))``
    or ``k_s·(l7 − L)`` [N] (> 0 pushes ``A5`` away from ``A6``, as the spring)."""
    k = wm.end_stop_N_per_m
    out: dict[str, NDArray[np.float64]] = {}
    if k is None:
        return out
    for s, leg in wm.legs.items():
        L = motion.cs_length_m[s]
        lo, hi = leg.lengths["l7"], leg.lengths["l6"] + leg.lengths["l7"]
        out[s] = -k * np.maximum(L - hi, 0.0) + k * np.maximum(lo - L, 0.0)
    return out


def external_wrenches(
    model: pin.Model, body_frame: dict[str, int], loads: Sequence[Sequence[PointLoad]]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per frame, point loads (force, point and torque in ground) as the force and the moment
    about the ground origin on each joint's body, ``(T, njoints, 3)`` each."""
    F = np.zeros((len(loads), model.njoints, 3))
    M = np.zeros_like(F)
    joint = {b: int(model.frames[f].parentJoint) for b, f in body_frame.items()}
    rows = [(i, joint[ld.body], ld) for i, frame in enumerate(loads) for ld in frame]
    if rows:
        at = (np.array([r[0] for r in rows]), np.array([r[1] for r in rows]))
        f = np.array([r[2].force for r in rows], dtype=float)
        p = np.array([r[2].point for r in rows], dtype=float)
        np.add.at(F, at, f)
        np.add.at(M, at, np.array([r[2].torque for r in rows], dtype=float) + np.cross(p, f))
    return F, M


def wearer_moments(
    wm: WearerModel,
    motion: WearerMotion,
    loads: Sequence[Sequence[PointLoad]],
    spring: dict[str, SpringLaw] | None = None,
    *,
    forces: dict[str, NDArray[np.float64]] | None = None,
) -> WearerMoments:
    """The wearer's generalized forces for every frame of ``motion``.

    Args:
        wm: the combined model.
        motion: its motion (:func:`exo_pin.wearer.motion.follow`).
        loads: per frame, the ground loads (PointLoads in ground) applied to the wearer.
        spring: the CS spring law per side (``None``: no spring).
        forces: instead of ``spring``, each side's CS force at every frame ``(T,)`` [N] (a
            clutched spring, whose force depends on more than the CS length).
    """
    model = wm.model
    T = len(motion.time_s)
    tb = TreeBatch.of(model)
    kin = motion.kinematics
    if kin is None:
        kin = tb.kinematics(motion.q, motion.v, motion.a)
    tau = tb.rnea(kin, external_wrenches(model, wm.human.body_frame, loads))
    pas = wm.passive_idx
    lam: NDArray[np.float64] = np.zeros((T, len(pas)))
    F = {s: np.zeros(T) for s in wm.legs}
    stops = end_stop_forces(wm, motion)
    for s, f in stops.items():
        tau[:, wm.legs[s].v_idx[3]] -= f
    if len(pas):
        for s, leg in wm.legs.items():
            if forces is not None and s in forces:
                F[s] = np.asarray(forces[s], dtype=float).reshape(T)
                tau[:, leg.v_idx[3]] -= F[s]
            elif spring is not None and s in spring:
                F[s] = np.asarray(spring[s].force(motion.q[:, leg.q_idx[3]]), dtype=float)
                tau[:, leg.v_idx[3]] -= F[s]
        tau, lam = _through_the_pins(wm, motion, tau)
    u = np.einsum("tij,ti->tj", motion.coupling, tau)  # Jᵀ·τ, frame by frame
    if wm.human.passive:  # the model's own passive elements act on the wearer, as in its ID
        from ..human.passive_forces import passive_generalized_forces

        u = u - passive_generalized_forces(wm.human, motion.coords_q, motion.coords_v)
    return WearerMoments(u=u, pin_forces=lam, spring_force_N=F, stop_force_N=stops)


def _through_the_pins(
    wm: WearerModel, motion: WearerMotion, tau: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``τ − Cᵀ·λ`` with the pin reactions ``λ`` that hold the passive rows, and ``λ``."""
    pas = wm.passive_idx
    C = motion.constraint_jacobians
    Ct = np.transpose(C[:, :, pas], (0, 2, 1))
    lam = np.asarray(np.linalg.solve(Ct, tau[:, pas, None])[..., 0], dtype=np.float64)
    return tau - np.einsum("tki,tk->ti", C, lam), lam


def pin_force_response(wm: WearerModel, motion: WearerMotion) -> dict[str, NDArray[np.float64]]:
    """Per side, the change of the pin reactions λ per newton of that side's CS force,
    ``(T, 4·sides)``: λ is affine in the CS forces and this is its slope (the unit force on the
    slide, through the pins)."""
    return {s: lam for s, (_, lam) in _unit_force_through_the_pins(wm, motion).items()}


def spring_response(wm: WearerModel, motion: WearerMotion) -> dict[str, NDArray[np.float64]]:
    """Per side, the change of the wearer's generalized forces per newton of CS force on that
    side, ``(T, n)``: :func:`wearer_moments` is affine in the spring forces, and this is its
    slope (no inverse dynamics needed: the unit force on the slide, through the pins)."""
    return {
        s: np.einsum("tij,ti->tj", motion.coupling, tau)
        for s, (tau, _) in _unit_force_through_the_pins(wm, motion).items()
    }


def _unit_force_through_the_pins(
    wm: WearerModel, motion: WearerMotion
) -> dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Per side, a unit CS force on that side's slide through the pins: ``(τ − Cᵀ·λ, λ)``."""
    out = {}
    for s, leg in wm.legs.items():
        tau = np.zeros((len(motion.time_s), wm.model.nv))
        tau[:, leg.v_idx[3]] = -1.0
        out[s] = _through_the_pins(wm, motion, tau)
    return out
