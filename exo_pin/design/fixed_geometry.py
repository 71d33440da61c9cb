"""Spring design at fixed geometry: the stiffness ``k`` and preload ``F0`` that make the wearer's
torques least over a gait cycle.

For fixed geometry the torques are affine in ``(k, F0)``: ``u(t) = u0(t) − (F0 + k·x(t))·c(t)``
with ``x = L_ref − L`` and ``c = ∂L/∂θ`` (:func:`exo_pin.dynamics.inverse.spring_lever`). Objectives
over the cycle's uniform samples (joint weights ``w_i``, default 1):

- ``rms``  = sqrt(mean_t Σ_i w_i·u_i²)  — a bounded linear least-squares problem;
- ``peak`` = max_{t,i} |u_i| (epigraph form: min s, −s ≤ u_i(t) ≤ s);
- ``work`` = the wearer's positive mechanical work per cycle, Σ_t Σ_i max(0, u_i·θ̇_i)·Δt,
  with ``max(0, p)`` smoothed as ``½·(p + sqrt(p² + ε²))``, ``ε`` = :data:`WORK_SMOOTHING_W`.

Constraints: ``|F0 + k·x(t)| ≤ F_max`` at every sample, ``0 ≤ k ≤ k_max``,
``F0_min ≤ F0 ≤ F0_max`` (the parameter file); the CS stroke is a property of the gait and the
geometry (checked when the motion is closed). A compression-only spring uses
``F = ½·(f + sqrt(f² + ε_F²))``, ``ε_F`` = :data:`FORCE_SMOOTHING_N`, in the optimisation.
Problems are solved with IPOPT (``casadi.nlpsol``); :func:`rms_closed_form` solves the ``rms``
problem exactly (2-variable QP by enumerating its active sets), which the tests compare to IPOPT.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import math
import os
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal, TypeVar

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ..dynamics.inverse import TorqueResult, spring_lever
from ..errors import OptimisationError, ParameterError
from ..mechanism.model import Mechanism
from ..mechanism.params import LegParams

__all__ = [
    "FORCE_SMOOTHING_N",
    "OBJECTIVES",
    "WORK_SMOOTHING_W",
    "DesignBounds",
    "DesignProblem",
    "DesignResult",
    "design_problem",
    "objective_value",
    "optimise_spring",
    "rms_closed_form",
]

T = TypeVar("T")
Objective = Literal["rms", "peak", "work"]
OBJECTIVES: tuple[str, ...] = ("rms", "peak", "work")
WORK_SMOOTHING_W = 1.0
"""``ε`` of the smoothed ``max(0, p)`` in the ``work`` objective [W]."""
FORCE_SMOOTHING_N = 1.0
"""``ε_F`` of the smoothed compression-only law in the optimisation [N]."""


@dataclass(frozen=True)
class DesignBounds:
    """Bounds of the design variables and the spring force limit (SI: N/m, N)."""

    k_min_N_per_m: float = 0.0
    k_max_N_per_m: float = 20_000.0
    F0_min_N: float = -200.0
    F0_max_N: float = 200.0
    F_max_N: float = 1000.0

    def __post_init__(self) -> None:
        if not (0 <= self.k_min_N_per_m <= self.k_max_N_per_m):
            raise ParameterError(
                f"stiffness bounds must satisfy 0 <= k_min <= k_max, however they are "
                f"[{self.k_min_N_per_m / 1000:g}, {self.k_max_N_per_m / 1000:g}] N/mm"
            )
        if not self.F0_min_N <= self.F0_max_N:
            raise ParameterError(
                f"preload bounds must satisfy F0_min <= F0_max, however they are "
                f"[{self.F0_min_N:g}, {self.F0_max_N:g}] N"
            )
        if not self.F_max_N > 0:
            raise ParameterError(f"F_max must be > 0 N, however it is {self.F_max_N:g} N")

    @classmethod
    def from_params(cls, p: LegParams) -> DesignBounds:
        return cls(0.0, p.k_max_N_per_mm * 1000.0, p.F0_min_N, p.F0_max_N, p.F_max_N)


@dataclass(frozen=True)
class DesignProblem:
    """The data of the fixed-geometry problem, from one torque computation.

    Attributes:
        time_s: uniform samples over one period ``[0, T)`` [s].
        period_s: the cycle's period [s].
        u0_Nm: torques without the spring ``(N, 4)``.
        lever_m: ``c = ∂L/∂θ`` ``(N, 4)`` [m/rad].
        compression_m: ``x = L_ref − L`` ``(N,)``.
        dtheta_rad_s: joint velocities ``(N, 4)`` (for the work objective).
        weights: joint weights ``w_i`` ``(4,)``.
        bounds: variable bounds and the force limit.
        compression_only: whether the spring cannot pull.
    """

    time_s: NDArray[np.float64]
    period_s: float
    u0_Nm: NDArray[np.float64]
    lever_m: NDArray[np.float64]
    compression_m: NDArray[np.float64]
    dtheta_rad_s: NDArray[np.float64]
    weights: NDArray[np.float64]
    bounds: DesignBounds
    compression_only: bool = False

    def torques(self, k_N_per_m: float, F0_N: float) -> NDArray[np.float64]:
        """The wearer's torques for a spring ``(k, F0)`` ``(N, 4)`` (exact law, not smoothed)."""
        f = F0_N + k_N_per_m * self.compression_m
        if self.compression_only:
            f = np.maximum(f, 0.0)
        return self.u0_Nm - f[:, None] * self.lever_m


def design_problem(
    mech: Mechanism,
    result: TorqueResult,
    period_s: float,
    *,
    weights: NDArray[np.float64] | None = None,
    bounds: DesignBounds | None = None,
) -> DesignProblem:
    """Collect the affine data of the torques from one torque computation."""
    assert mech.params is not None
    w = np.ones(4) if weights is None else np.asarray(weights, dtype=float)
    if w.shape != (4,) or np.any(w < 0) or not np.any(w > 0):
        raise ParameterError(f"weights must be 4 numbers >= 0, not all 0; got {weights!r}")
    return DesignProblem(
        time_s=result.trajectory.time_s,
        period_s=float(period_s),
        u0_Nm=result.tau_nospring_Nm,
        lever_m=spring_lever(mech, result.motion.q),
        compression_m=result.spring_compression_m,
        dtheta_rad_s=result.trajectory.v_act,
        weights=w,
        bounds=bounds if bounds is not None else DesignBounds.from_params(mech.params),
        compression_only=result.spring.compression_only,
    )


def objective_value(
    problem: DesignProblem, objective: Objective, k_N_per_m: float, F0_N: float
) -> float:
    """The exact (unsmoothed) objective for a spring ``(k, F0)``.

    ``rms`` [N·m], ``peak`` [N·m], ``work`` [J per cycle].
    """
    u = problem.torques(k_N_per_m, F0_N)
    if objective == "rms":
        return float(np.sqrt(np.mean((u**2) @ problem.weights)))
    if objective == "peak":
        return float(np.max(np.abs(u) * (problem.weights > 0)))
    if objective == "work":
        dt = problem.period_s / problem.time_s.size
        p = u * problem.dtheta_rad_s * problem.weights
        return float(np.sum(np.maximum(p, 0.0)) * dt)
    raise ParameterError(f"objective must be one of {OBJECTIVES}, however it is {objective!r}")


# --- the exact rms optimum --------------------------------------------------------------------


def _linear_constraints(problem: DesignProblem) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``A·[k, F0] ≤ b`` for the bounds and the force limit at every sample."""
    b = problem.bounds
    x = problem.compression_m
    rows = [[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]]
    rhs = [-b.k_min_N_per_m, b.k_max_N_per_m, -b.F0_min_N, b.F0_max_N]
    for xi in (x.min(), x.max()):  # |F0 + k·x| ≤ F_max is tightest at the extremes of x
        rows += [[xi, 1.0], [-xi, -1.0]]
        rhs += [b.F_max_N, b.F_max_N]
    return np.array(rows), np.array(rhs)


def rms_closed_form(problem: DesignProblem) -> tuple[float, float]:
    """The exact ``rms`` optimum ``(k [N/m], F0 [N])`` of a linear spring at fixed geometry.

    The objective is a convex quadratic in ``(k, F0)`` over a polygon (bounds and force
    limits), so the optimum is the unconstrained minimiser, or the minimiser on an edge, or a
    vertex: each candidate is computed exactly and the best feasible one is returned.

    Raises:
        ParameterError: a compression-only spring (not affine), or no feasible design.
    """
    if problem.compression_only:
        raise ParameterError("the closed form is for a linear spring (not compression-only)")
    w = np.sqrt(problem.weights)
    # Residual r = u0 − k·(x·c) − F0·c, stacked over samples and joints (weighted).
    a_k = (problem.compression_m[:, None] * problem.lever_m * w).ravel()
    a_f = (problem.lever_m * w).ravel()
    y = (problem.u0_Nm * w).ravel()
    A = np.stack([a_k, a_f], axis=1)
    H = A.T @ A
    g = A.T @ y
    _check_feasible(problem)
    C, d = _linear_constraints(problem)

    def feasible(z: NDArray[np.float64]) -> bool:
        return bool(np.all(C @ z <= d + 1e-9 * (1 + np.abs(d))))

    candidates = []
    try:
        candidates.append(np.linalg.solve(H, g))
    except np.linalg.LinAlgError:
        pass
    for i in range(len(d)):  # minimiser on the line C_i·z = d_i
        n_ = C[i]
        t = np.array([-n_[1], n_[0]])
        z0 = n_ * d[i] / (n_ @ n_)
        denom = t @ H @ t
        if denom > 0:
            candidates.append(z0 + t * ((t @ (g - H @ z0)) / denom))
    for i, j in itertools.combinations(range(len(d)), 2):
        M = C[[i, j]]
        if abs(np.linalg.det(M)) > 1e-12 * np.linalg.norm(M) ** 2:
            candidates.append(np.linalg.solve(M, d[[i, j]]))
    best, best_val = None, math.inf
    for z in candidates:
        if not feasible(z):
            continue
        val = float(z @ H @ z - 2 * g @ z)
        if best is None or val < best_val:
            best, best_val = z, val
    if best is None:  # _check_feasible found a feasible vertex, which is a candidate
        raise ParameterError("no feasible spring design was found")
    return float(best[0]), float(best[1])


# --- IPOPT -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DesignResult:
    """The optimum of a spring design problem.

    Attributes:
        objective: ``rms``, ``peak`` or ``work``.
        k_N_per_m, F0_N: the optimum.
        objective_value: the exact objective there (unsmoothed) [N·m or J].
        solver_status: IPOPT's return status.
        iterations: IPOPT iterations.
        active_constraints: names of the bounds/constraints active at the optimum.
        d_objective_dk_per_N_per_mm: sensitivity of the objective to ``k`` at the optimum,
            per N/mm (the bound multiplier when ``k`` sits on a bound).
        no_spring_helps: ``False`` when no spring lowers the objective (then ``k = 0``).
    """

    objective: str
    k_N_per_m: float
    F0_N: float
    objective_value: float
    solver_status: str
    iterations: int
    active_constraints: tuple[str, ...]
    d_objective_dk_per_N_per_mm: float
    no_spring_helps: bool = True
    extras: dict[str, float] = field(default_factory=dict)


def _smooth_pos(p: ca.SX, eps: float) -> ca.SX:
    return 0.5 * (p + ca.sqrt(p * p + eps * eps))


def _symbolic_objective(
    problem: DesignProblem, objective: str, k: ca.SX, f0: ca.SX, s: ca.SX | None
) -> tuple[ca.SX, list[ca.SX]]:
    """The smoothed objective expression and its extra constraints (``≤ 0``)."""
    x = ca.DM(problem.compression_m)
    c = ca.DM(problem.lever_m)
    u0 = ca.DM(problem.u0_Nm)
    f = f0 + k * x
    if problem.compression_only:
        f = _smooth_pos(f, FORCE_SMOOTHING_N)
    u = u0 - ca.repmat(f, 1, 4) * c
    w = ca.DM(problem.weights).T
    n = problem.time_s.size
    if objective == "rms":
        return ca.sqrt(ca.sum1(ca.sum2(ca.repmat(w, n, 1) * u * u)) / n), []
    if objective == "peak":
        assert s is not None
        active = [i for i in range(4) if problem.weights[i] > 0]
        g = [ca.vec(u[:, i]) - s for i in active] + [-ca.vec(u[:, i]) - s for i in active]
        return s, g
    if objective == "work":
        dt = problem.period_s / n
        p = u * ca.DM(problem.dtheta_rad_s) * ca.repmat(w, n, 1)
        return ca.sum1(ca.sum2(_smooth_pos(p, WORK_SMOOTHING_W))) * dt, []
    raise ParameterError(f"objective must be one of {OBJECTIVES}, however it is {objective!r}")


def optimise_spring(
    problem: DesignProblem,
    objective: Objective = "rms",
    *,
    ipopt_options: dict[str, object] | None = None,
) -> DesignResult:
    """Optimise ``(k, F0)`` with IPOPT.

    Raises:
        ParameterError: unknown objective, or bounds that admit no feasible design.
        OptimisationError: IPOPT failed (carries its status and iteration log).
    """
    if objective not in OBJECTIVES:
        raise ParameterError(f"objective must be one of {OBJECTIVES}, however it is {objective!r}")
    b = problem.bounds
    k_scale = 1000.0  # optimise k in N/mm so both variables are O(1)–O(100)
    k_mm, f0 = ca.SX.sym("k_N_per_mm"), ca.SX.sym("F0_N")
    s = ca.SX.sym("s") if objective == "peak" else None
    obj, extra = _symbolic_objective(problem, objective, k_mm * k_scale, f0, s)
    x = problem.compression_m
    f_lin = f0 + k_mm * k_scale * ca.DM(np.array([x.min(), x.max()]))
    g_list = [f_lin - b.F_max_N, -f_lin - b.F_max_N, *extra]
    z = ca.vertcat(k_mm, f0, *([s] if s is not None else []))
    g = ca.vertcat(*g_list)
    lbx = [b.k_min_N_per_m / k_scale, b.F0_min_N] + ([0.0] if s is not None else [])
    ubx = [b.k_max_N_per_m / k_scale, b.F0_max_N] + ([ca.inf] if s is not None else [])
    if not lbx[0] <= ubx[0] or not lbx[1] <= ubx[1]:
        raise ParameterError("the design bounds are empty")
    # Feasibility of the force limit for some (k, F0) in the box: checked by the exact LP below.
    _check_feasible(problem)
    opts = {
        "ipopt.print_level": 5,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.tol": 1e-10,
        "ipopt.max_iter": 300,
    }
    opts.update(ipopt_options or {})
    solver = ca.nlpsol("spring_design", "ipopt", {"x": z, "f": obj, "g": g}, opts)
    z0 = [0.5 * (lbx[0] + ubx[0]), float(np.clip(0.0, b.F0_min_N, b.F0_max_N))]
    if s is not None:
        z0.append(float(np.max(np.abs(problem.u0_Nm))))
    sol, log = _captured_solve(lambda: solver(x0=z0, lbx=lbx, ubx=ubx, lbg=-ca.inf, ubg=0.0))
    stats = solver.stats()
    status = str(stats.get("return_status", "unknown"))
    if not stats.get("success", False):
        raise OptimisationError(f"IPOPT did not solve the {objective} spring design", status, log)
    zopt = np.array(sol["x"]).ravel()
    k_opt, f0_opt = float(zopt[0]) * k_scale, float(zopt[1])
    lam_x = np.array(sol["lam_x"]).ravel()
    lam_g = np.array(sol["lam_g"]).ravel()
    active = []
    tol_b = 1e-7
    for i, name in ((0, "k"), (1, "F0")):
        if lbx[i] == ubx[i]:
            continue  # a fixed variable, not an active bound
        if abs(zopt[i] - lbx[i]) < tol_b * (1 + abs(lbx[i])):
            active.append(f"{name} >= {name}_min")
        if abs(zopt[i] - ubx[i]) < tol_b * (1 + abs(ubx[i])):
            active.append(f"{name} <= {name}_max")
    g_val = np.array(sol["g"]).ravel()
    if np.any(np.abs(g_val[:4]) < 1e-6 * b.F_max_N):
        active.append("|F| <= F_max")
    # d objective / dk at the optimum (per N/mm): the gradient of the exact objective.
    grad = ca.Function("grad", [z], [ca.gradient(obj, z)])
    dobj_dk = float(np.array(grad(zopt)).ravel()[0])
    if objective == "peak":
        # The epigraph objective's gradient is the multiplier-weighted sensitivity.
        dobj_dk = float(-lam_x[0])
    value = objective_value(problem, objective, k_opt, f0_opt)
    helps = value < objective_value(problem, objective, 0.0, 0.0) - 1e-9
    if not helps:
        k_opt, f0_opt = 0.0, 0.0
        value = objective_value(problem, objective, 0.0, 0.0)
    _ = lam_g
    return DesignResult(
        objective=objective,
        k_N_per_m=k_opt,
        F0_N=f0_opt,
        objective_value=value,
        solver_status=status,
        iterations=int(stats.get("iter_count", -1)),
        active_constraints=tuple(active),
        d_objective_dk_per_N_per_mm=dobj_dk,
        no_spring_helps=helps,
    )


def _captured_solve(solve: Callable[[], T]) -> tuple[T, str]:
    """Run a CasADi solve with IPOPT's output captured (returned as the log).

    CasADi routes IPOPT's printing through Python's ``sys.stdout``; anything printed by C
    code directly to file descriptor 1 is caught too.
    """
    sys.stdout.flush()
    buffer = io.StringIO()
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        saved = os.dup(1)
        try:
            os.dup2(tmp.fileno(), 1)
            try:
                with contextlib.redirect_stdout(buffer):
                    result = solve()
            finally:
                sys.stdout.flush()
                os.dup2(saved, 1)
                os.close(saved)
        finally:
            tmp.seek(0)
            log = buffer.getvalue() + tmp.read().decode(errors="replace")
    return result, log


def _check_feasible(problem: DesignProblem) -> None:
    """Raise when no ``(k, F0)`` in the box satisfies the force limit (exact, vertex test)."""
    C, d = _linear_constraints(problem)
    for i, j in itertools.combinations(range(len(d)), 2):
        M = C[[i, j]]
        if abs(np.linalg.det(M)) < 1e-12:
            continue
        z = np.linalg.solve(M, d[[i, j]])
        if np.all(C @ z <= d + 1e-9 * (1 + np.abs(d))):
            return
    b = problem.bounds
    raise ParameterError(
        "no spring satisfies the bounds and the force limit: "
        f"k in [{b.k_min_N_per_m / 1000:g}, {b.k_max_N_per_m / 1000:g}] N/mm, "
        f"F0 in [{b.F0_min_N:g}, {b.F0_max_N:g}] N, |F0 + k·x| <= {b.F_max_N:g} N with the "
        f"gait's compression x in [{problem.compression_m.min() * 1000:.1f}, "
        f"{problem.compression_m.max() * 1000:.1f}] mm"
    )
