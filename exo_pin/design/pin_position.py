"""Spring design with the CS pin position ``a5`` free: a nonlinear problem through the mirror.

Moving the CS pin ``A5`` along the shank changes the closure of the CS loop, the CS length
along the gait and its reference length ``L_ref``, so the torques are no longer affine in the
design. The problem is posed on the CasADi mirror of the same ``pin.Model``
(:mod:`exo_pin.symbolic.mirror`) in simultaneous form: at each gait sample the passive positions,
velocities and accelerations, the human torques ``u`` and the loop reactions ``λ`` are
variables, tied by

- the loop residuals ``r(q, a5) = 0``, ``J·v = 0``, ``J·a + γ = 0`` (knee pin from the URDF;
  CS pin at ``knee + R_knee·(0, 0, −a5)``, in-plane rows),
- the equations of motion ``S·u + Jᵀλ = rnea(q, v, a) − F·e_slide``,

plus one neutral-posture closure that defines ``L_ref(a5)``. IPOPT solves it from the
Pinocchio solution at the current ``a5``. A reference length of its own would be redundant with
the preload (``F0 + k·L_ref`` is one constant), so it is not a variable.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ..dynamics.leg_torques import TorqueResult
from ..errors import ParameterError
from ..mechanism.leg import Leg
from ..symbolic.mirror import build_symbolic
from .fixed_geometry import DesignBounds
from .objectives import FORCE_SMOOTHING_N, ObjectiveName, get_objective, smooth_pos
from .solver import active_bounds, solve_opti

__all__ = ["GeometryDesignResult", "optimise_spring_and_pin"]


@dataclass(frozen=True)
class GeometryDesignResult:
    """Optimum of ``(k, F0, a5)``.

    Attributes:
        k_N_per_m, F0_N, a5_m: the optimum.
        reference_length_m: ``L_ref`` at the optimum ``a5`` [m].
        objective_value: the exact (unsmoothed) objective of the mirror's torques there
            [N·m or J].
        solver_status, iterations: IPOPT's report.
        active_constraints: bounds/constraints active at the optimum.
        torques_Nm: the wearer's torques at the optimum ``(N, 4)``.
        spring_length_m: the CS length along the gait at the optimum ``(N,)``.
    """

    k_N_per_m: float
    F0_N: float
    a5_m: float
    reference_length_m: float
    objective_value: float
    solver_status: str
    iterations: int
    active_constraints: tuple[str, ...]
    torques_Nm: NDArray[np.float64]
    spring_length_m: NDArray[np.float64]


def _sample_function(mech: Leg, compression_only: bool) -> ca.Function:
    """Per-sample residuals (20) and outputs, as one SX function."""
    model = mech.model
    nv = model.nv
    sym = build_symbolic(model)
    aidx, pidx = list(mech.actuated_idx), list(mech.passive_idx)
    s_idx = mech.idx_q(mech.names.cs_slide)
    rows = list(mech.plane_rows)
    names = [lp.name for lp in mech.loops]
    knee_cm = mech.constraint_models[names.index(mech.names.knee_pin)]
    knee = sym.closure([knee_cm])

    qa, va, aa = (ca.SX.sym(n, len(aidx)) for n in ("qa", "va", "aa"))
    qp, vp, ap = (ca.SX.sym(n, len(pidx)) for n in ("qp", "vp", "ap"))
    u, lam = ca.SX.sym("u", len(aidx)), ca.SX.sym("lam", 4)
    a5, k, f0, lref = (ca.SX.sym(n) for n in ("a5", "k", "F0", "Lref"))

    def assemble(act: ca.SX, pas: ca.SX) -> ca.SX:
        parts: list[Any] = [None] * nv
        for j, i in enumerate(aidx):
            parts[i] = act[j]
        for j, i in enumerate(pidx):
            parts[i] = pas[j]
        return ca.vertcat(*parts)

    q, v, a = assemble(qa, qp), assemble(va, vp), assemble(aa, ap)
    p_knee, r_knee = sym.frame_placement(mech.names.knee_frame)(q)
    p_rod, _ = sym.frame_placement(mech.names.cs_rod_frame)(q)
    p_a5 = p_knee + r_knee @ ca.vertcat(0, 0, -a5)
    r_cs = (p_a5 - p_rod)[rows]
    j_cs = ca.jacobian(r_cs, q)
    g_cs = ca.jacobian(j_cs @ v, q) @ v
    r = ca.vertcat(knee.residual(q)[rows], r_cs)
    J = ca.vertcat(knee.jacobian(q)[rows, :], j_cs)
    gamma = ca.vertcat(knee.drift(q, v)[rows], g_cs)
    length = q[s_idx]
    force = f0 + k * (lref - length)
    if compression_only:
        force = smooth_pos(force, FORCE_SMOOTHING_N)
    tau = sym.rnea(q, v, a)
    tau[s_idx] = tau[s_idx] - force
    su = ca.SX.zeros(nv, 1)
    for j, i in enumerate(aidx):
        su[i] = u[j]
    eqs = ca.vertcat(r, J @ v, J @ a + gamma, su + J.T @ lam - tau)
    return ca.Function(
        "design_sample",
        [qa, va, aa, qp, vp, ap, u, lam, a5, k, f0, lref],
        [eqs, force, length, r],
        ["qa", "va", "aa", "qp", "vp", "ap", "u", "lam", "a5", "k", "F0", "Lref"],
        ["eqs", "force", "length", "residual"],
    )


def optimise_spring_and_pin(
    mech: Leg,
    result: TorqueResult,
    period_s: float,
    *,
    objective: ObjectiveName = "rms",
    bounds: DesignBounds | None = None,
    a5_bounds_m: tuple[float, float] | None = None,
    weights: NDArray[np.float64] | None = None,
    ipopt_options: dict[str, object] | None = None,
) -> GeometryDesignResult:
    """Optimise ``(k, F0, a5)`` over the gait of ``result`` (computed at the current ``a5``).

    Raises:
        ParameterError: an unknown objective or empty bounds.
        OptimisationError: IPOPT failed (status and iteration log attached).
    """
    obj_def = get_objective(objective)
    p = mech.params
    b = bounds or DesignBounds.from_params(p)
    lo5, hi5 = a5_bounds_m or (p.a5_min_mm / 1000.0, p.a5_max_mm / 1000.0)
    if not lo5 <= hi5:
        raise ParameterError(f"a5 bounds are empty: [{lo5 * 1000:g}, {hi5 * 1000:g}] mm")
    w = np.ones(4) if weights is None else np.asarray(weights, float)
    tr, mo = result.trajectory, result.motion
    n = tr.time_s.size
    pidx = mech.passive_idx
    compression_only = result.spring.compression_only
    f_sample = _sample_function(mech, compression_only)
    f_map = f_sample.map(n)

    opti = ca.Opti()
    k_mm = opti.variable()
    f0 = opti.variable()
    a5_mm = opti.variable()
    QP, VP, AP = opti.variable(4, n), opti.variable(4, n), opti.variable(4, n)
    U, LAM = opti.variable(4, n), opti.variable(4, n)
    qp0 = opti.variable(4)
    a5 = a5_mm / 1000.0
    k = k_mm * 1000.0
    # Neutral posture: closes the loops and defines L_ref.
    zeros = ca.DM.zeros(4)
    _, _, lref, r0 = f_sample(zeros, zeros, zeros, qp0, zeros, zeros, zeros, zeros, a5, 0, 0, 0)
    eqs, force, length, _ = f_map(
        ca.DM(tr.q_act.T),
        ca.DM(tr.v_act.T),
        ca.DM(tr.a_act.T),
        QP,
        VP,
        AP,
        U,
        LAM,
        a5,
        k,
        f0,
        lref,
    )
    opti.subject_to(ca.vec(eqs) == 0)
    opti.subject_to(r0 == 0)
    lo_s, hi_s = p.stroke_m
    opti.subject_to(opti.bounded(lo_s, ca.vec(length), hi_s))
    opti.subject_to(opti.bounded(-b.F_max_N, ca.vec(force), b.F_max_N))
    opti.subject_to(opti.bounded(b.k_min_N_per_m / 1000.0, k_mm, b.k_max_N_per_m / 1000.0))
    opti.subject_to(opti.bounded(b.F0_min_N, f0, b.F0_max_N))
    opti.subject_to(opti.bounded(lo5 * 1000.0, a5_mm, hi5 * 1000.0))
    s = None
    if obj_def.needs_epigraph:
        s = opti.variable()
        opti.set_initial(s, float(np.max(np.abs(result.tau_Nm))))
    obj, extra = obj_def.smooth(U.T, tr.v_act, w, period_s, s)
    for e in extra:
        opti.subject_to(e <= 0)
    opti.minimize(obj)

    # Start from the Pinocchio solution at the current a5 and spring.
    opti.set_initial(k_mm, result.spring.k_N_per_mm)
    opti.set_initial(f0, result.spring.F0_N)
    opti.set_initial(a5_mm, p.a5_mm)
    opti.set_initial(QP, mo.q[:, pidx].T)
    opti.set_initial(VP, mo.v[:, pidx].T)
    opti.set_initial(AP, mo.a[:, pidx].T)
    opti.set_initial(U, result.tau_Nm.T)
    lam0 = np.hstack(
        [
            mech.world_xz(result.knee_pin_force_N),
            mech.world_xz(result.cs_pin_force_N),
        ]
    )
    opti.set_initial(LAM, lam0.T)
    opti.set_initial(qp0, mech.q_reference[pidx])
    problem_options = {
        "ipopt.tol": 1e-9,
        "ipopt.max_iter": 500,
        # Exact Hessians of the mapped mirror are costly (~1.3 s per iteration for 100
        # samples); L-BFGS converges to the same optimum in about as many iterations.
        "ipopt.hessian_approximation": "limited-memory",
        "ipopt.bound_relax_factor": 0.0,
        "expand": True,
    }
    sol, report = solve_opti(
        opti,
        what="the spring + pin design",
        options=ipopt_options,
        problem_options=problem_options,
    )
    k_opt = float(sol.value(k_mm)) * 1000.0
    f0_opt = float(sol.value(f0))
    a5_opt = float(np.clip(sol.value(a5_mm) / 1000.0, lo5, hi5))
    U_opt = np.array(sol.value(U)).T
    L_opt = np.array(sol.value(length)).ravel()
    F_opt = np.array(sol.value(force)).ravel()
    active = active_bounds(
        [
            ("k", k_opt / 1000, b.k_min_N_per_m / 1000, b.k_max_N_per_m / 1000),
            ("F0", f0_opt, b.F0_min_N, b.F0_max_N),
            ("a5", a5_opt * 1000, lo5 * 1000, hi5 * 1000),
        ],
        rel=1e-6,
    )
    if np.any(L_opt >= hi_s - 1e-7) or np.any(L_opt <= lo_s + 1e-7):
        active.append("CS stroke")
    if np.any(np.abs(F_opt) >= b.F_max_N - 1e-6):
        active.append("|F| <= F_max")
    return GeometryDesignResult(
        k_N_per_m=k_opt,
        F0_N=f0_opt,
        a5_m=a5_opt,
        reference_length_m=float(sol.value(lref)),
        objective_value=obj_def.exact(U_opt, tr.v_act, w, period_s),
        solver_status=report.status,
        iterations=report.iterations,
        active_constraints=tuple(active),
        torques_Nm=U_opt,
        spring_length_m=L_opt,
    )
