"""Closed-chain inverse dynamics with passive joints and the CS spring, on Pinocchio.

Pinocchio has no inverse dynamics for a closed chain with passive joints; with the loop
Jacobian ``J`` (in-plane rows, :func:`exo_pin.mechanism.closure.loop_jacobian`) and the
selection ``S`` of the actuated joints, the equations of motion ``M·a + h = S·u + τ_p + Jᵀ·λ``
are solved for the actuated torques ``u`` and the loop reactions ``λ`` together::

    [S  Jᵀ] [u; λ] = rnea(q, v, a) − τ_p

``τ_p`` is the spring's generalized force (``F`` on the CS slide joint). ``λ`` of loop ``k`` is
the force that the body of ``frame_b`` exerts on the body of ``frame_a`` (for the leg: the
rear chain on the front chain), in world axes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..errors import ClosureError, ExoPinError
from ..mechanism.closure import dependent_motion, loop_jacobian, solve_closure
from ..mechanism.leg import study_from_leg_q
from ..mechanism.model import Mechanism
from .spring import SpringLaw

__all__ = [
    "ClosedMotion",
    "TorqueResult",
    "Trajectory",
    "close_trajectory",
    "inverse_dynamics",
    "leg_torques",
    "passive_forces",
    "spring_lever",
    "work_per_joint",
]


@dataclass(frozen=True)
class Trajectory:
    """A motion of the actuated joints (for the leg: ``θ1…θ4`` in the study's conventions).

    Attributes:
        time_s: sample times [s], shape ``(N,)``.
        q_act: positions [rad or m], shape ``(N, n_act)``.
        v_act: velocities, same shape.
        a_act: accelerations, same shape.
        source: where it came from (a file, a fit), for reports.
    """

    time_s: NDArray[np.float64]
    q_act: NDArray[np.float64]
    v_act: NDArray[np.float64]
    a_act: NDArray[np.float64]
    source: str = ""

    def __post_init__(self) -> None:
        n = np.shape(self.time_s)[0]
        for name in ("q_act", "v_act", "a_act"):
            arr = getattr(self, name)
            if np.ndim(arr) != 2 or np.shape(arr)[0] != n:
                raise ValueError(
                    f"{name} must have shape (N, n_act) with N = {n}, got {np.shape(arr)}"
                )
            if not np.all(np.isfinite(arr)):
                raise ExoPinError(f"the trajectory's {name} holds non-finite values")


@dataclass(frozen=True)
class ClosedMotion:
    """The motion of every joint of an assembled mechanism, shape ``(N, nv)`` each."""

    q: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]


def close_trajectory(
    mech: Mechanism, traj: Trajectory, *, check_limits: bool = True, tol_m: float = 1e-12
) -> ClosedMotion:
    """Positions, velocities and accelerations of all joints along an actuated trajectory.

    The closure of each sample is warm-started from the previous one with a first-order
    predictor, so the motion stays on one assembly branch.

    Raises:
        ClosureError: a sample leaves the workspace (the message names its time and angles).
    """
    n, nv = traj.time_s.shape[0], mech.model.nv
    Q, V, A = np.empty((n, nv)), np.empty((n, nv)), np.empty((n, nv))
    data = mech.new_data()
    q_prev = mech.q_reference
    for i in range(n):
        guess = q_prev
        if i > 0:
            guess = Q[i - 1] + V[i - 1] * (traj.time_s[i] - traj.time_s[i - 1])
        try:
            sol = solve_closure(
                mech,
                traj.q_act[i],
                q_guess=guess,
                data=data,
                check_limits=check_limits,
                tol_m=tol_m,
            )
        except ClosureError as exc:
            where = f"at t = {traj.time_s[i]:.4f} s of {traj.source or 'the trajectory'}"
            err = type(exc)(exc.angles_deg, exc.condition, where)
            err.time_s = float(traj.time_s[i])  # type: ignore[attr-defined]
            raise err from None
        motion = dependent_motion(mech, sol.q, traj.v_act[i], traj.a_act[i], data)
        Q[i], V[i], A[i] = sol.q, motion.v, motion.a
        q_prev = sol.q
    return ClosedMotion(Q, V, A)


def passive_forces(mech: Mechanism, spring: SpringLaw | None, q: ArrayLike) -> NDArray[np.float64]:
    """The spring's generalized force ``τ_p`` (``F`` on the spring joint), shape ``q.shape``."""
    q = np.asarray(q, dtype=float)
    tau = np.zeros_like(q)
    if spring is not None and mech.spring_joint is not None:
        j = mech.idx_q(mech.spring_joint)
        tau[..., j] = spring.force(q[..., j])
    return tau


def _system(
    mech: Mechanism,
    Q: NDArray[np.float64],
    V: NDArray[np.float64] | None = None,
    A: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """``[S Jᵀ]`` per sample ``(N, nv, nv)`` and, given ``V`` and ``A``, ``rnea`` ``(N, nv)``."""
    n, nv = Q.shape
    aidx = mech.actuated_idx
    n_act = aidx.size
    lhs = np.zeros((n, nv, nv))
    lhs[:, aidx, np.arange(n_act)] = 1.0
    rnea = None if V is None or A is None else np.empty((n, nv))
    model, data = mech.model, mech.new_data()
    for i in range(n):
        if rnea is not None:
            rnea[i] = pin.rnea(model, data, Q[i], V[i], A[i])  # type: ignore[index]
        lhs[i, :, n_act:] = loop_jacobian(mech, Q[i], data).T
    return lhs, rnea


def _solve(lhs: NDArray[np.float64], rhs: NDArray[np.float64]) -> NDArray[np.float64]:
    """Solve ``lhs·x = rhs`` per sample, ``rhs`` ``(N, nv, k)``."""
    try:
        return np.linalg.solve(lhs, rhs)
    except np.linalg.LinAlgError:
        raise ExoPinError(
            "the closed-chain inverse dynamics is singular (the loop Jacobian and the actuated "
            "joints do not span the motion): the mechanism is at a singular configuration"
        ) from None


def inverse_dynamics(
    mech: Mechanism,
    q: ArrayLike,
    v: ArrayLike,
    a: ArrayLike,
    tau_passive: ArrayLike | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Actuated torques and loop reactions for a batch of assembled states.

    Args:
        mech: the mechanism.
        q, v, a: joint positions, velocities, accelerations, shape ``(N, nv)`` or ``(nv,)``;
            ``v`` and ``a`` must satisfy the loop constraints (see :func:`close_trajectory`).
        tau_passive: generalized forces of passive elements (the spring), same shape.

    Returns:
        ``u`` (``(N, n_act)``: actuated torques [N·m] or forces [N]) and ``λ``
        (``(N, 2·n_loops)``: in-plane loop reactions on ``frame_a``'s body [N], world axes
        ``plane_rows``).
    """
    Q = np.atleast_2d(np.asarray(q, dtype=float))
    V = np.atleast_2d(np.asarray(v, dtype=float))
    A = np.atleast_2d(np.asarray(a, dtype=float))
    lhs, rhs = _system(mech, Q, V, A)
    assert rhs is not None
    if tau_passive is not None:
        rhs = rhs - np.atleast_2d(np.asarray(tau_passive, dtype=float))
    sol = _solve(lhs, rhs[..., None])[..., 0]
    n_act = len(mech.actuated)
    u, lam = sol[:, :n_act], sol[:, n_act:]
    if np.ndim(q) == 1:
        return u[0], lam[0]
    return u, lam


def spring_lever(mech: Mechanism, q: ArrayLike) -> NDArray[np.float64]:
    """The torque each newton of spring force takes off the actuated joints, ``(N, n_act)``.

    ``u = u_nospring − F·c``: ``c`` is the actuated part of the solution of
    ``[S Jᵀ][c; μ] = e_spring``. By virtual work it equals ``∂L/∂θ`` (the CS length's
    sensitivity to the human joints) [m/rad]. Torques are affine in ``(k, F0)`` through it.
    """
    if mech.spring_joint is None:
        raise ExoPinError("the mechanism declares no spring joint")
    Q = np.atleast_2d(np.asarray(q, dtype=float))
    lhs, _ = _system(mech, Q)
    rhs = np.zeros((*Q.shape, 1))
    rhs[:, mech.idx_q(mech.spring_joint), 0] = 1.0
    return _solve(lhs, rhs)[:, : len(mech.actuated), 0]


@dataclass(frozen=True)
class TorqueResult:
    """The driving torques of the leg over a trajectory, in the study's conventions (SI).

    Attributes:
        trajectory: the human-joint motion that was imposed.
        motion: all joints' ``q, v, a`` (URDF coordinates).
        spring: the spring law used.
        alpha_rad, beta_rad, beta1_rad: the rear-chain angles [rad].
        spring_length_m, spring_compression_m: ``L`` and ``x = L_ref − L`` [m].
        spring_force_N: the spring force along the strut (> 0 pushes ``A5`` away from ``A6``).
        spring_slack: where a compression-only spring carries no load.
        spring_speed_m_s: ``dL/dt``, the CS extension rate [m/s].
        tau_Nm, tau_nospring_Nm: human-joint torques with and without the spring, ``(N, 4)``.
        knee_pin_force_N, cs_pin_force_N: force of the rear chain on the front chain at each
            pin, study axes ``(x forward, y down)``, ``(N, 2)``; with the spring.
        knee_pin_force_nospring_N, cs_pin_force_nospring_N: the same without the spring.
    """

    trajectory: Trajectory
    motion: ClosedMotion
    spring: SpringLaw
    alpha_rad: NDArray[np.float64]
    beta_rad: NDArray[np.float64]
    beta1_rad: NDArray[np.float64]
    spring_length_m: NDArray[np.float64]
    spring_compression_m: NDArray[np.float64]
    spring_force_N: NDArray[np.float64]
    spring_slack: NDArray[np.bool_]
    spring_speed_m_s: NDArray[np.float64]
    tau_Nm: NDArray[np.float64]
    tau_nospring_Nm: NDArray[np.float64]
    knee_pin_force_N: NDArray[np.float64]
    cs_pin_force_N: NDArray[np.float64]
    knee_pin_force_nospring_N: NDArray[np.float64]
    cs_pin_force_nospring_N: NDArray[np.float64]

    @property
    def power_W(self) -> NDArray[np.float64]:
        """Joint powers ``τ_i·θ̇_i`` with the spring [W], ``(N, 4)``."""
        return self.tau_Nm * self.trajectory.v_act

    @property
    def power_nospring_W(self) -> NDArray[np.float64]:
        """Joint powers without the spring [W], ``(N, 4)``."""
        return self.tau_nospring_Nm * self.trajectory.v_act

    @property
    def spring_power_W(self) -> NDArray[np.float64]:
        """Power the spring delivers to the mechanism, ``F·dL/dt`` [W]."""
        return self.spring_force_N * self.spring_speed_m_s


def _cycle_weights(time_s: NDArray[np.float64], period_s: float | None) -> NDArray[np.float64]:
    """Quadrature weights: rectangle rule on a uniform periodic grid, else trapezoid."""
    if period_s is not None:
        return np.full(time_s.shape, period_s / time_s.size)
    w = np.zeros_like(time_s)
    dt = np.diff(time_s)
    w[:-1] += dt / 2
    w[1:] += dt / 2
    return w


def work_per_joint(
    power_W: NDArray[np.float64], time_s: NDArray[np.float64], period_s: float | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Positive and negative work per joint over the samples [J] (negative ≤ 0).

    With ``period_s`` the samples are taken as a uniform periodic grid (no repeated end point)
    and integrated by the rectangle rule, which is spectrally accurate for periodic data.
    """
    w = _cycle_weights(time_s, period_s)[:, None]
    return (np.maximum(power_W, 0) * w).sum(axis=0), (np.minimum(power_W, 0) * w).sum(axis=0)


def leg_torques(
    mech: Mechanism, traj: Trajectory, spring: SpringLaw, *, check_limits: bool = True
) -> TorqueResult:
    """The human-joint torques of the leg over a trajectory, with and without the spring.

    Args:
        mech: the leg (from :func:`exo_pin.mechanism.model.load_leg`).
        traj: ``θ1…θ4`` and their derivatives (study conventions; the leg's URDF coordinates of
            the human joints are the study's angles).
        spring: the CS spring law.
        check_limits: stop when the CS leaves its stroke.

    Raises:
        ClosureError: the gait leaves the workspace (names the time and the angles).
    """
    if mech.spring_joint is None:
        raise ExoPinError("the mechanism declares no spring joint; leg_torques needs the leg")
    motion = close_trajectory(mech, traj, check_limits=check_limits)
    # One system for both: [S Jᵀ][u0; λ0] = rnea and [S Jᵀ][c; μ] = e_spring, then
    # with the spring (u; λ) = (u0; λ0) − F·(c; μ), exactly (the system is linear).
    lhs, rnea = _system(mech, motion.q, motion.v, motion.a)
    assert rnea is not None
    e_spring = np.zeros_like(rnea)
    e_spring[:, mech.idx_q(mech.spring_joint)] = 1.0
    sol = _solve(lhs, np.stack([rnea, e_spring], axis=-1))
    n_act = len(mech.actuated)
    force = spring.force(motion.q[:, mech.idx_q(mech.spring_joint)])
    with_spring = sol[..., 0] - force[:, None] * sol[..., 1]
    u0, lam0 = sol[:, :n_act, 0], sol[:, n_act:, 0]
    u, lam = with_spring[:, :n_act], with_spring[:, n_act:]
    study = study_from_leg_q(motion.q, mech)
    length = study["spring_length_m"]

    if mech.plane_rows != (0, 2):
        raise ExoPinError("the leg's loops must lie in the x-z plane")

    def pin_force(lam_: NDArray[np.float64], k: int) -> NDArray[np.float64]:
        # (x, z) world components → the study's (x, y) = (x, −z).
        return np.stack([lam_[:, 2 * k], -lam_[:, 2 * k + 1]], axis=1)

    names = [lp.name for lp in mech.loops]
    knee, cs = names.index("knee_pin"), names.index("cs_pin")
    return TorqueResult(
        trajectory=traj,
        motion=motion,
        spring=spring,
        alpha_rad=study["alpha_rad"],
        beta_rad=study["beta_rad"],
        beta1_rad=study["beta1_rad"],
        spring_length_m=length,
        spring_compression_m=spring.reference_length_m - length,
        spring_force_N=force,
        spring_slack=spring.slack(length),
        spring_speed_m_s=motion.v[:, mech.idx_q(mech.spring_joint)],
        tau_Nm=u,
        tau_nospring_Nm=u0,
        knee_pin_force_N=pin_force(lam, knee),
        cs_pin_force_N=pin_force(lam, cs),
        knee_pin_force_nospring_N=pin_force(lam0, knee),
        cs_pin_force_nospring_N=pin_force(lam0, cs),
    )
