"""The wearer's joint moments with the device on: closed-chain inverse dynamics on a moving base.

With ``τ = rnea(q, v, a, f_ext)`` on the combined model (ground loads applied), the passive rows
give the pin reactions and the wearer's coordinates take the rest:

    τ_p − τ_spring,p = C_pᵀ·λ,         u = Jᵀ·(τ_h − C_hᵀ·λ),

where ``C`` is the in-plane pin Jacobian (:mod:`exo_pin.wearer.motion`), ``J`` the human model's
coupling Jacobian (``v_pin = J·v``) and ``τ_spring`` the CS force on its slide. Every human
coordinate is actuated, the pelvis's included: its generalized forces are the residuals, as
OpenSim reports them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..dynamics.spring import SpringLaw
from ..human.osim import PointLoad
from .device import WearerModel
from .motion import WearerMotion, cross3

__all__ = ["WearerMoments", "external_forces", "wearer_moments"]


@dataclass(frozen=True)
class WearerMoments:
    """The wearer's generalized forces over a motion, for one condition.

    Attributes:
        u: ``(T, n)`` generalized forces of the wearer's coordinates (OpenSim order) [N·m or N].
        pin_forces: ``(T, 4·sides)`` the in-plane pin reactions λ (device plane axes, on the
            device side) [N].
        spring_force_N: ``{side: (T,)}`` the CS force (0 without a spring).
    """

    u: NDArray[np.float64]
    pin_forces: NDArray[np.float64]
    spring_force_N: dict[str, NDArray[np.float64]]


def external_forces(
    model: pin.Model, data: pin.Data, body_frame: dict[str, int], loads: Sequence[PointLoad]
) -> pin.StdVec_Force:
    """Point loads (force, point and torque in ground) as per-joint forces in joint frames.

    Needs ``data.oMi`` at the current configuration.
    """
    fext = pin.StdVec_Force()
    for _ in range(model.njoints):
        fext.append(pin.Force.Zero())
    for load in loads:
        f = np.asarray(load.force, float)
        p = np.asarray(load.point, float)
        m = np.asarray(load.torque, float) + cross3(p, f)
        j = model.frames[body_frame[load.body]].parentJoint
        fext[j] = fext[j] + data.oMi[j].actInv(pin.Force(f, m))
    return fext


def wearer_moments(
    wm: WearerModel,
    motion: WearerMotion,
    loads: Sequence[Sequence[PointLoad]],
    spring: dict[str, SpringLaw] | None = None,
) -> WearerMoments:
    """The wearer's generalized forces for every frame of ``motion``.

    Args:
        wm: the combined model.
        motion: its motion (:func:`exo_pin.wearer.motion.follow`).
        loads: per frame, the ground loads (PointLoads in ground) applied to the wearer.
        spring: the CS spring law per side (``None``: no spring).
    """
    model = wm.model
    data = model.createData()
    T = len(motion.time_s)
    tau = np.empty((T, model.nv))
    for i in range(T):
        q, v, a = motion.q[i], motion.v[i], motion.a[i]
        pin.forwardKinematics(model, data, q)
        fext = external_forces(model, data, wm.human.body_frame, loads[i])
        tau[i] = pin.rnea(model, data, q, v, a, fext)
    pas = wm.passive_idx
    lam = np.zeros((T, len(pas)))
    F = {s: np.zeros(T) for s in wm.legs}
    if len(pas):
        for s, leg in wm.legs.items():
            if spring is not None and s in spring:
                F[s] = np.asarray(spring[s].force(motion.q[:, leg.q_idx[3]]), dtype=float)
                tau[:, leg.v_idx[3]] -= F[s]
        C = motion.constraint_jacobians
        lam = np.linalg.solve(np.transpose(C[:, :, pas], (0, 2, 1)), tau[:, pas, None])[..., 0]
        tau -= np.einsum("tki,tk->ti", C, lam)
    u = np.einsum("tij,ti->tj", motion.coupling, tau)  # Jᵀ·τ, frame by frame
    return WearerMoments(u=u, pin_forces=lam, spring_force_N=F)
