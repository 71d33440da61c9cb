"""The spring-design study behind ``exo-pin optimise``: optimum, comparisons, sensitivity.

It samples the gait exactly as ``exo-pin torques`` does (same
:func:`~exo_pin.study.torques.sample_cycle` and number of samples), so the two commands agree.
With ``a5`` fixed the problem is the affine one of :mod:`exo_pin.design.fixed_geometry`; with
``a5`` varied it goes through the CasADi mirror
(:mod:`exo_pin.design.pin_position`) and the optimum is then re-evaluated with Pinocchio on a leg
rebuilt with the new ``a5`` (the two must agree).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..dynamics.spring import SpringLaw
from ..errors import ParameterError
from ..gait.gait_input import GaitInput
from ..mechanism.leg import Leg, load_leg
from ..study.torques import DEFAULT_SAMPLES, run_torque_study
from ..vocabulary import HUMAN_JOINTS
from .fixed_geometry import (
    DesignBounds,
    DesignProblem,
    design_problem,
    objective_value,
    optimise_spring,
)
from .objectives import ObjectiveName, get_objective
from .pin_position import optimise_spring_and_pin

__all__ = ["VARIABLES", "SpringDesignStudy", "objective_curve", "parse_vary", "run_spring_design"]

VARIABLES = ("k", "F0", "a5")


def parse_vary(text: str) -> tuple[str, ...]:
    """``"k,F0"`` → ``("k", "F0")``; refuses unknown names and a set without ``k``."""
    names = tuple(v.strip() for v in text.split(",") if v.strip())
    unknown = [v for v in names if v not in VARIABLES]
    if unknown or not names:
        raise ParameterError(
            f"the design variables must be a comma-separated subset of {VARIABLES}, got {text!r}"
        )
    if "k" not in names:
        raise ParameterError(f"the design variables must include the stiffness k, got {text!r}")
    return tuple(v for v in VARIABLES if v in names)


@dataclass(frozen=True)
class SpringDesignStudy:
    """What ``exo-pin optimise`` reports (SI inside; the JSON record uses the study's units)."""

    objective: str
    vary: tuple[str, ...]
    k_N_per_m: float
    F0_N: float
    a5_m: float
    objective_value: float
    nominal_k_N_per_mm: float
    objective_at_nominal_k: float
    study_k_N_per_mm: float
    objective_at_study_k: float
    objective_no_spring: float
    per_joint_change_pct: dict[str, float | None]
    d_objective_dk_per_N_per_mm: float
    active_constraints: tuple[str, ...]
    solver_status: str
    iterations: int
    spring_helps: bool
    mirror_objective_value: float | None
    problem: DesignProblem
    unit: str

    @property
    def improvement_over_nominal_k_pct(self) -> float:
        """How much lower the optimum is than the parameter file's ``k`` (F0 = 0) [%]."""
        return (
            100 * (self.objective_at_nominal_k - self.objective_value) / self.objective_at_nominal_k
        )

    @property
    def improvement_over_study_k_pct(self) -> float:
        """How much lower the optimum is than the study's optimum ``k`` (F0 = 0) [%]."""
        gain = self.objective_at_study_k - self.objective_value
        return 100 * gain / self.objective_at_study_k

    def record(self) -> dict[str, Any]:
        """The ``optimise.json`` record."""
        out: dict[str, Any] = {
            "objective": self.objective,
            "objective_unit": self.unit,
            "vary": list(self.vary),
            "k_N_per_mm": self.k_N_per_m / 1000.0,
            "F0_N": self.F0_N,
            "objective_value": self.objective_value,
            "nominal_k_N_per_mm": self.nominal_k_N_per_mm,
            "objective_at_nominal_k": self.objective_at_nominal_k,
            "study_k_N_per_mm": self.study_k_N_per_mm,
            "objective_at_study_k": self.objective_at_study_k,
            "objective_no_spring": self.objective_no_spring,
            "improvement_over_nominal_k_pct": self.improvement_over_nominal_k_pct,
            "improvement_over_study_k_pct": self.improvement_over_study_k_pct,
            "per_joint_rms_change_vs_no_spring_pct": self.per_joint_change_pct,
            "d_objective_dk_per_N_per_mm": self.d_objective_dk_per_N_per_mm,
            "active_constraints": list(self.active_constraints),
            "solver_status": self.solver_status,
            "iterations": self.iterations,
            "a_spring_helps": self.spring_helps,
            "study_values_note": "objective_at_nominal_k (k_N_per_mm of the parameter file) and "
            "objective_at_study_k (k_study_opt_N_per_mm) use F0 = 0 and the nominal a5, as in "
            "the study",
        }
        if "a5" in self.vary:
            out["a5_mm"] = self.a5_m * 1000.0
            out["mirror_objective_value"] = self.mirror_objective_value
        return out


def run_spring_design(
    gait: GaitInput,
    *,
    objective: ObjectiveName = "rms",
    vary: tuple[str, ...] = ("k", "F0"),
    compression_only: bool = False,
    n_samples: int = DEFAULT_SAMPLES,
    weights: NDArray[np.float64] | None = None,
    bounds: DesignBounds | None = None,
    a5_bounds_m: tuple[float, float] | None = None,
    mech: Leg | None = None,
    check_stroke: bool = True,
) -> SpringDesignStudy:
    """Optimise the spring over a gait and compare with the study's stiffnesses.

    Args:
        gait: the fitted gait.
        objective: ``rms``, ``peak`` or ``work``.
        vary: the design variables (``k`` always; ``F0`` and ``a5`` optional). A fixed ``F0``
            stays at the parameter file's value.
        compression_only: the spring cannot pull (smoothed in the optimisation).
        n_samples: samples of the cycle (as ``exo-pin torques``).
        weights: joint weights ``w_i`` (default 1).
        bounds: variable bounds (default the parameter file's).
        a5_bounds_m: bounds of ``a5`` [m] (default the parameter file's).
        mech: the leg (default the committed one).
        check_stroke: stop if the gait takes the CS outside its stroke.
    """
    mech = mech if mech is not None else load_leg()
    p = mech.params
    b = bounds or DesignBounds.from_params(p)
    if "F0" not in vary:
        b = replace(b, F0_min_N=p.F0_N, F0_max_N=p.F0_N)
    L_ref = mech.reference_length_m
    spring = SpringLaw.from_user(p.k_N_per_mm, p.F0_N, L_ref, compression_only=compression_only)
    study = run_torque_study(
        gait, spring, n_samples=n_samples, mech=mech, check_stroke=check_stroke
    )
    problem = design_problem(mech, study.result, gait.fit.period_s, weights=weights, bounds=b)
    k_nominal, k_study = p.k_N_per_mm, p.k_study_opt_N_per_mm
    at_nominal = objective_value(problem, objective, k_nominal * 1000.0, 0.0)
    at_study = objective_value(problem, objective, k_study * 1000.0, 0.0)
    none = objective_value(problem, objective, 0.0, 0.0)

    mirror_value = None
    if "a5" in vary:
        geo = optimise_spring_and_pin(
            mech,
            study.result,
            gait.fit.period_s,
            objective=objective,
            bounds=b,
            a5_bounds_m=a5_bounds_m,
            weights=weights,
        )
        k_opt, f0_opt, a5_opt = geo.k_N_per_m, geo.F0_N, geo.a5_m
        status, iters, active = geo.solver_status, geo.iterations, geo.active_constraints
        mirror_value = geo.objective_value
        # Re-evaluate with Pinocchio on the leg rebuilt with the optimum a5.
        mech_opt = load_leg(p.replace(a5_mm=a5_opt * 1000.0))
        spring_opt = SpringLaw.from_user(
            k_opt / 1000,
            f0_opt,
            mech_opt.reference_length_m,
            compression_only=compression_only,
        )
        study_opt = run_torque_study(
            gait, spring_opt, n_samples=n_samples, mech=mech_opt, check_stroke=check_stroke
        )
        problem_opt = design_problem(
            mech_opt, study_opt.result, gait.fit.period_s, weights=weights, bounds=b
        )
        value = objective_value(problem_opt, objective, k_opt, f0_opt)
        sens = _dk(problem_opt, objective, k_opt, f0_opt)
        helps = value < none - 1e-9
        curve_problem = problem_opt
    else:
        res = optimise_spring(problem, objective)
        k_opt, f0_opt, a5_opt = res.k_N_per_m, res.F0_N, p.a5_mm / 1000.0
        status, iters, active = res.solver_status, res.iterations, res.active_constraints
        value, sens, helps = (
            res.objective_value,
            res.d_objective_dk_per_N_per_mm,
            res.spring_helps,
        )
        curve_problem = problem
    u_opt = curve_problem.torques(k_opt, f0_opt)
    u0 = problem.u0_Nm
    change = {}
    for i, name in enumerate(HUMAN_JOINTS):
        r0 = float(np.sqrt(np.mean(u0[:, i] ** 2)))
        r1 = float(np.sqrt(np.mean(u_opt[:, i] ** 2)))
        change[name] = None if r0 == 0 else 100.0 * (r1 - r0) / r0
    return SpringDesignStudy(
        objective=objective,
        vary=vary,
        k_N_per_m=k_opt,
        F0_N=f0_opt,
        a5_m=a5_opt,
        objective_value=value,
        nominal_k_N_per_mm=k_nominal,
        objective_at_nominal_k=at_nominal,
        study_k_N_per_mm=k_study,
        objective_at_study_k=at_study,
        objective_no_spring=none,
        per_joint_change_pct=change,
        d_objective_dk_per_N_per_mm=sens,
        active_constraints=tuple(active),
        solver_status=status,
        iterations=iters,
        spring_helps=helps,
        mirror_objective_value=mirror_value,
        problem=curve_problem,
        unit=get_objective(objective).unit,
    )


def _dk(problem: DesignProblem, objective: ObjectiveName, k: float, f0: float) -> float:
    """Central difference of the exact objective in ``k`` [per N/mm] (one-sided at k = 0)."""
    h = 1.0  # N/m
    lo = max(k - h, 0.0)
    return (
        objective_value(problem, objective, k + h, f0) - objective_value(problem, objective, lo, f0)
    ) / ((k + h - lo) / 1000.0)


def objective_curve(
    study: SpringDesignStudy, F0_N: float | None = None, n: int = 201
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The objective against ``k`` [N/mm] at a preload (default the optimum's), optimum ``a5``."""
    f0 = study.F0_N if F0_N is None else F0_N
    k_max = max(study.problem.bounds.k_max_N_per_m, 1.2 * study.k_N_per_m, 6500.0)
    ks = np.linspace(0.0, k_max, n)
    objective = study.objective
    vals = np.array([objective_value(study.problem, objective, k, f0) for k in ks])  # type: ignore[arg-type]
    return ks / 1000.0, vals
