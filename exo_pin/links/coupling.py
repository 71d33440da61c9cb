"""The flexible ``l4`` and ``l5`` inside the closed-chain dynamics: the wearer's torque change.

With the modal coordinates ``η`` of :mod:`exo_pin.links.flexible`, the generalized force of a
flexible link on the chain's coordinates is, by d'Alembert's principle with the exact
acceleration of its deflected points (``r = x·e + w·n`` from its first end ``P``)::

    Q = J_Pᵀ·[∫ μ·(a − g) dx ;  ∫ r × μ·(a − g) dx],
    a = a_rigid(x) + (ẅ − ω²·w)·n − (α·w + 2·ω·ẇ)·e

(``J_P``: the body's Jacobian at ``P``, translation and rotation about ``+y``). The integrals
are Gauss–Legendre quadratures. Replacing each link's rigid Newton–Euler wrench (Pinocchio's
``m·(a_G − g)``, ``I_G·α``) by this one in ``[S Jᵀ]·[u; λ] = rnea − τ_p`` gives the wearer's
torques ``u`` and the pin reactions ``λ`` of the flexible chain.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..dynamics.leg_torques import TorqueResult
from ..errors import ExoPinError
from ..mechanism.closure import loop_jacobian
from ..mechanism.leg import Leg
from .flexible import ModalBeam, ModalResponse, modal_forcing, periodic_response
from .loads import LinkLoads
from .sections import TubeSection

__all__ = [
    "FLEXIBLE_LINKS",
    "ChainSystem",
    "FlexibleResult",
    "chain_system",
    "dissipated_power_W",
    "flexible_torques",
]

FLEXIBLE_LINKS = {"l4": "rear_hip", "l5": "rear_knee"}
"""The flexible links and the joint of their body."""

_GAUSS_POINTS = 24


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


@dataclass(frozen=True)
class ChainSystem:
    """Per sample: ``[S Jᵀ]`` ``(N, nv, nv)`` and each flexible body's Jacobian at its first end
    (rows: study ``x``, study ``y``, rotation about ``+y``) ``(N, 3, nv)``."""

    lhs: NDArray[np.float64]
    body_jacobian: dict[str, NDArray[np.float64]]
    n_act: int


def chain_system(mech: Leg, result: TorqueResult) -> ChainSystem:
    """The closed-chain system matrices along a torque study's motion."""
    model, data = mech.model, mech.new_data()
    q_all = result.motion.q
    n, nv = q_all.shape
    aidx = mech.actuated_idx
    lhs = np.zeros((n, nv, nv))
    lhs[:, aidx, np.arange(aidx.size)] = 1.0
    jac = {k: np.empty((n, 3, nv)) for k in FLEXIBLE_LINKS}
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for i in range(n):
        lhs[i, :, aidx.size :] = loop_jacobian(mech, q_all[i], data).T
        pin.computeJointJacobians(model, data, q_all[i])
        for k, joint in FLEXIBLE_LINKS.items():
            j6 = pin.getJointJacobian(model, data, model.getJointId(joint), lwa)
            jac[k][i] = np.stack([j6[0], -j6[2], j6[4]])
    return ChainSystem(lhs, jac, aidx.size)


def _wrench_change(
    loads: LinkLoads, resp: ModalResponse | None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Quadrature wrench (with deflection) minus Pinocchio's rigid wrench, about the first end.

    Returns the force ``(N, 2)`` [N] and the moment ``(N,)`` [N·m].
    """
    length, mass = loads.length_m, loads.mass_kg
    mu = mass / length
    g = np.array([0.0, loads.gravity_m_s2])
    xg, wg = np.polynomial.legendre.leggauss(_GAUSS_POINTS)
    x = (xg + 1) * length / 2
    wq = wg * length / 2
    e, nrm = loads.axis[:, None, :], loads.normal[:, None, :]
    a0 = g - loads.load0_N_m / mu
    a1 = -loads.load1_N_m2 / mu
    acc = a0[:, None, :] + x[None, :, None] * a1[:, None, :]
    r = x[None, :, None] * e
    if resp is not None:
        phi = resp.beam.shapes(x)
        w = (resp.eta @ phi)[..., None]
        wd = (resp.eta_dot @ phi)[..., None]
        wdd = (resp.eta_ddot @ phi)[..., None]
        om = loads.angular_vel_rad_s[:, None, None]
        al = loads.angular_acc_rad_s2[:, None, None]
        acc = acc + (wdd - om**2 * w) * nrm - (al * w + 2 * om * wd) * e
        r = r + w * nrm
    load = mu * (acc - g)
    force = np.einsum("x,nxc->nc", wq, load)
    moment = np.einsum("x,nx->n", wq, _cross(r, load))
    f_pin = mass * (loads.com_acc_m_s2 - g)
    m_pin = loads.inertia_com_kg_m2 * loads.angular_acc_rad_s2 + _cross(
        length / 2 * loads.axis, f_pin
    )
    return force - f_pin, moment - m_pin


@dataclass(frozen=True)
class FlexibleResult:
    """The flexible chain against the rigid one over the samples.

    Attributes:
        responses: the modal response of each flexible link.
        tau_rigid_Nm, tau_flexible_Nm: the wearer's torques with the spring, ``(N, 4)``.
        knee_pin_force_change_N, cs_pin_force_change_N: flexible − rigid pin reactions (rear
            chain on front chain, study axes), ``(N, 2)``.
    """

    responses: dict[str, ModalResponse]
    tau_rigid_Nm: NDArray[np.float64]
    tau_flexible_Nm: NDArray[np.float64]
    knee_pin_force_change_N: NDArray[np.float64]
    cs_pin_force_change_N: NDArray[np.float64]

    @property
    def tau_change_Nm(self) -> NDArray[np.float64]:
        return self.tau_flexible_Nm - self.tau_rigid_Nm

    def peak_change_pct(self) -> NDArray[np.float64]:
        """Per joint: ``max |Δτ|`` over the cycle in % of the rigid ``max |τ|``."""
        peak = np.max(np.abs(self.tau_rigid_Nm), axis=0)
        return 100 * np.max(np.abs(self.tau_change_Nm), axis=0) / peak


def flexible_torques(
    mech: Leg,
    result: TorqueResult,
    loads: Mapping[str, LinkLoads],
    section: TubeSection,
    period_s: float,
    *,
    n_modes: int = 3,
    system: ChainSystem | None = None,
    rigid: bool = False,
) -> FlexibleResult:
    """The wearer's torques with ``l4`` and ``l5`` flexible, in the steady gait cycle.

    Args:
        mech, result: the leg and its rigid torque study (uniform samples over one period).
        loads: the links' loads from :func:`exo_pin.links.loads.link_loads`.
        section: the tube (``E·I``, damping).
        period_s: the gait period.
        n_modes: bending modes per link.
        system: :func:`chain_system` of the study, to reuse it across sections.
        rigid: keep ``η = 0`` (the quadrature route of the rigid model, for checks).

    Raises:
        ExoPinError: a mode is at resonance, or the chain is singular.
    """
    system = system if system is not None else chain_system(mech, result)
    t = result.trajectory.time_s
    responses: dict[str, ModalResponse] = {}
    dq = np.zeros(result.motion.q.shape)
    for k in FLEXIBLE_LINKS:
        beam = ModalBeam.of_link(loads[k], section, n_modes)
        force, omega = modal_forcing(beam, loads[k])
        resp = periodic_response(beam, t, period_s, omega, force)
        responses[k] = resp
        df, dm = _wrench_change(loads[k], None if rigid else resp)
        wrench = np.concatenate([df, dm[:, None]], axis=1)
        dq += np.einsum("nrv,nr->nv", system.body_jacobian[k], wrench)
    try:
        sol = np.linalg.solve(system.lhs, dq[..., None])[..., 0]
    except np.linalg.LinAlgError:
        raise ExoPinError("the closed-chain system is singular along the gait") from None
    du, dlam = sol[:, : system.n_act], sol[:, system.n_act :]
    names = [lp.name for lp in mech.loops]
    knee, cs = names.index("knee_pin"), names.index("cs_pin")

    def study(k: int) -> NDArray[np.float64]:
        return np.stack([dlam[:, 2 * k], -dlam[:, 2 * k + 1]], axis=1)

    return FlexibleResult(
        responses=responses,
        tau_rigid_Nm=result.tau_Nm,
        tau_flexible_Nm=result.tau_Nm + du,
        knee_pin_force_change_N=study(knee),
        cs_pin_force_change_N=study(cs),
    )


def dissipated_power_W(resp: ModalResponse) -> NDArray[np.float64]:
    """``Σ c_n·η̇_n²``, the power the modal damping takes out [W], ``(N,)``."""
    return np.sum(resp.beam.modal_damping_N_s_m * resp.eta_dot**2, axis=1)
