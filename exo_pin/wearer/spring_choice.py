"""The spring chosen for walking (the wearer variant of ``exo-pin optimise``).

Per geometry (CS pin ``a5``) the wearer's moments are affine in ``(k, F0)`` and
:func:`exo_pin.wearer.spring_design.exact_optimum` gives the global optimum exactly; with ``a5``
free the wearer model is rebuilt per ``a5`` and a bounded 1-D search (a 10 mm grid, then
bisection of the CS stroke limit and Brent's method on the best bracket) runs on that exact inner
optimum. The optimum is reported with and without the carried load, with its bounds, the values
at the study's two stiffnesses, the sensitivity to ``k`` and IPOPT's cross-check.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..design.fixed_geometry import DesignBounds
from ..errors import ParameterError
from ..links.sections import TubeSection
from ..mechanism.params import LegParams
from .compiled_route import RouteInput, prepared_route
from .device import build_wearer
from .mount import Mount
from .parts import DeviceParts
from .spring_design import WearerDesignProblem, design_problem, exact_optimum, on_bounds
from .spring_ipopt import ipopt_optimum
from .spring_limits import LinearLimit
from .trial import WearerTrial

__all__ = [
    "LITERATURE_K_N_PER_MM",
    "STUDY_K_N_PER_MM",
    "SpringOptimum",
    "optimise_for_wearer",
    "strap_limits",
    "wearer_bounds",
]

STUDY_K_N_PER_MM = (2.0, 5.7995)
LITERATURE_K_N_PER_MM = (4.0, 8.0)
"""Linear springs of passive lower-limb exoskeletons in the literature: about 4–8 kN/m."""
_UNITS = {"rms": "N·m", "peak": "N·m", "work": "J"}


@dataclass(frozen=True)
class Sensitivity:
    """How the objective changes with ``k`` about the optimum, at its ``F0`` and ``a5``:
    ``dJ/dk`` [unit per N/mm], the ``k`` range [N/mm] whose objective stays within 1 % of the
    optimum's, and the objective 1 N/mm below and above."""

    d_objective_dk_per_N_per_mm: float
    k_within_1pct_N_per_mm: tuple[float, float]
    at_k_minus_1_N_per_mm: float
    at_k_plus_1_N_per_mm: float

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (``optimise.json``'s ``sensitivity``)."""
        return {
            "d_objective_dk_per_N_per_mm": self.d_objective_dk_per_N_per_mm,
            "k_within_1pct_N_per_mm": list(self.k_within_1pct_N_per_mm),
            "at_k_minus_1_N_per_mm": self.at_k_minus_1_N_per_mm,
            "at_k_plus_1_N_per_mm": self.at_k_plus_1_N_per_mm,
            "note": "at the optimum's F0 and a5",
        }


@dataclass(frozen=True)
class SpringOptimum:
    """The optimum for one load.

    Attributes:
        objective: ``rms``, ``peak`` or ``work`` (unit in :attr:`unit`).
        load_kg: the carried load.
        k_N_per_m, F0_N, a5_mm: the optimum.
        value: the exact objective there; ``value_no_spring`` the device without a spring.
        at_study_k: the objective at the study's stiffnesses (F0 = 0, the optimum's ``a5``).
        on_bounds: the bounds the optimum sits on (``k_min`` … ``F_max``, ``a5_min``,
            ``a5_max``, ``CS stroke``).
        ipopt_value, ipopt_k_N_per_m, ipopt_F0_N: IPOPT's (smoothed) solution, exact value.
        sensitivity: ``dJ/dk`` [unit per N/mm] at fixed ``F0`` and ``a5``, and the ``k`` range
            whose objective stays within 1 % of the optimum.
        a5_search: ``(a5 [mm], value or None when the CS leaves its stroke)`` evaluated.
        stroke_limit_a5_mm: the ``a5`` beyond which the CS leaves its stroke (None: never).
        problem: the problem at the optimum's geometry.
    """

    objective: str
    load_kg: float
    k_N_per_m: float
    F0_N: float
    a5_mm: float
    value: float
    value_no_spring: float
    at_study_k: dict[float, float]
    on_bounds: tuple[str, ...]
    ipopt_value: float
    ipopt_k_N_per_m: float
    ipopt_F0_N: float
    sensitivity: Sensitivity
    a5_search: tuple[tuple[float, float | None], ...]
    stroke_limit_a5_mm: float | None
    problem: WearerDesignProblem

    @property
    def unit(self) -> str:
        return _UNITS[self.objective]

    @property
    def ipopt_relative_difference(self) -> float:
        """IPOPT's exact objective against the optimum's, relative."""
        return (self.ipopt_value - self.value) / abs(self.value)

    def record(self) -> dict[str, Any]:
        """The JSON record (the issue's keys; k in N/mm)."""
        lo, hi = LITERATURE_K_N_PER_MM
        k_mm = self.k_N_per_m / 1000.0
        return {
            "objective": self.objective,
            "objective_unit": self.unit,
            "coordinates": list(self.problem.coordinates),
            "load_kg": self.load_kg,
            "k_N_per_mm": k_mm,
            "F0_N": self.F0_N,
            "a5_mm": self.a5_mm,
            "objective_value": self.value,
            "objective_no_spring": self.value_no_spring,
            "change_vs_no_spring_pct": _pct(self.value, self.value_no_spring),
            "on_bounds": list(self.on_bounds),
            "objective_at_study_k": {
                f"{k:g}_N_per_mm": {"k_N_per_mm": k, "F0_N": 0.0, "value": v}
                for k, v in self.at_study_k.items()
            },
            "compression_only": self.problem.compression_only,
            "ipopt": {
                "k_N_per_mm": self.ipopt_k_N_per_m / 1000.0,
                "F0_N": self.ipopt_F0_N,
                "objective_value": self.ipopt_value,
                "relative_difference": self.ipopt_relative_difference,
                "note": "IPOPT on the smoothed problem (compression-only law and the positive "
                "part of the work smoothed with 1 N and 1 W); value = the exact objective at "
                "IPOPT's point",
            },
            "sensitivity": self.sensitivity.record(),
            "literature": {
                "k_range_N_per_mm": [lo, hi],
                "optimum_within": bool(lo <= k_mm <= hi),
                "note": "linear springs of passive lower-limb exoskeletons: about 4-8 kN/m",
            },
            "a5_search": [{"a5_mm": a, "value": v} for a, v in self.a5_search],
            "stroke_limit_a5_mm": self.stroke_limit_a5_mm,
        }


def _pct(new: float, old: float) -> float | None:
    return None if old == 0 else 100.0 * (new - old) / old


def _sensitivity(p: WearerDesignProblem, objective: str, k: float, f0: float) -> Sensitivity:
    b = p.bounds
    h = 10.0  # N/m = 0.01 N/mm
    lo, hi = max(k - h, b.k_min_N_per_m), min(k + h, b.k_max_N_per_m)
    d = (p.value(objective, hi, f0) - p.value(objective, lo, f0)) / ((hi - lo) / 1000.0)
    ks = np.linspace(b.k_min_N_per_m, b.k_max_N_per_m, 601)
    vals = np.array([p.value(objective, kk, f0) for kk in ks])
    ok = ks[vals <= 1.01 * p.value(objective, k, f0)]
    return Sensitivity(
        d_objective_dk_per_N_per_mm=d,
        k_within_1pct_N_per_mm=(float(ok.min()) / 1000.0, float(ok.max()) / 1000.0),
        at_k_minus_1_N_per_mm=p.value(objective, max(k - 1000.0, 0.0), f0),
        at_k_plus_1_N_per_mm=p.value(objective, k + 1000.0, f0),
    )


def optimise_for_wearer(
    trial: WearerTrial,
    mount: Mount,
    params: LegParams,
    *,
    load_kg: float,
    objective: str = "rms",
    columns: tuple[int, ...],
    vary: tuple[str, ...] = ("k", "F0"),
    bounds: DesignBounds | None = None,
    compression_only: bool = True,
    stroke_check: bool = True,
    a5_bounds_mm: tuple[float, float] | None = None,
    progress: Callable[[str], None] | None = None,
    parts: DeviceParts | None = None,
    section: TubeSection | None = None,
    cuff_limits: bool = True,
    pressure_limit_kPa: float | None = None,
) -> SpringOptimum:
    """The spring (``k``, ``F0`` and, with ``"a5" in vary``, the CS pin) for one load on
    ``trial``'s frames and ground loads;
    ``parts`` and ``section`` as for :func:`~exo_pin.wearer.device.build_wearer`; with
    ``cuff_limits`` every strap's axial and pressure limit (``pressure_limit_kPa`` replacing
    each strap's) constrains the spring (:mod:`exo_pin.wearer.cuff_limits`)."""
    human, loads = trial.human, trial.loads
    time_s, q, v, a = trial.time_s, trial.q, trial.v, trial.a
    source = trial.source
    say = progress or (lambda _m: None)
    b = bounds or wearer_bounds(params)
    if "F0" not in vary:
        b = replace(b, F0_min_N=params.F0_N, F0_max_N=params.F0_N)
    cache: dict[float, tuple[WearerDesignProblem, float, float, float]] = {}
    prepared: dict[str, RouteInput] = {}  # the trial, made ready for the compiled route

    def solve(a5: float, check: bool) -> tuple[WearerDesignProblem, float, float, float]:
        a5 = round(float(a5), 6)
        if a5 not in cache:
            wm = build_wearer(
                human, mount, params.replace(a5_mm=a5), device=True, load_kg=load_kg,
                parts=parts, section=section,
            )  # fmt: skip
            route, inp = prepared_route(wm, time_s, q, v, a, loads, prepared, source=source,
                                        progress=say)  # fmt: skip
            res = route.run(inp, stroke_check=check)
            mo = res.motion
            p = design_problem(wm, mo, None, v, columns, b, compression_only=compression_only,
                               moments=(res.u_base, res.u_slope))  # fmt: skip
            if cuff_limits:
                lim = strap_limits(wm, mo, None, pressure_limit_kPa, res.moments(wm), res.pin_slope)
                p = replace(p, limits=lim)
            k, f0 = exact_optimum(p, objective)
            cache[a5] = (p, k, f0, p.value(objective, k, f0))
        return cache[a5]

    search: list[tuple[float, float | None]] = []
    stroke_limit = None
    if "a5" not in vary:
        best_a5 = float(params.a5_mm)
        solve(best_a5, stroke_check)
        extra: list[str] = []
    else:
        lo5, hi5 = a5_bounds_mm or (params.a5_min_mm, params.a5_max_mm)
        if not params.a5_min_mm <= lo5 <= hi5 <= params.a5_max_mm:
            raise ParameterError(
                f"--a5-bounds [{lo5:g}, {hi5:g}] mm must lie in the parameter file's "
                f"[{params.a5_min_mm:g}, {params.a5_max_mm:g}] mm"
            )
        best_a5, stroke_limit, extra = _search_a5(solve, lo5, hi5, stroke_check, say)
        search = [
            (a5, None if (stroke_check and not c[0].stroke_ok) else c[3])
            for a5, c in sorted(cache.items())
        ]
    p, k, f0, val = solve(best_a5, stroke_check)
    say(f"optimum at a5 = {best_a5:.2f} mm: checking with IPOPT")
    ip = ipopt_optimum(p, objective)
    return SpringOptimum(
        objective=objective,
        load_kg=load_kg,
        k_N_per_m=k,
        F0_N=f0,
        a5_mm=best_a5,
        value=val,
        value_no_spring=p.value(objective, 0.0, 0.0),
        at_study_k={kk: p.value(objective, kk * 1000.0, 0.0) for kk in STUDY_K_N_PER_MM},
        on_bounds=tuple(on_bounds(p, k, f0) + extra),
        ipopt_value=ip.value,
        ipopt_k_N_per_m=ip.k_N_per_m,
        ipopt_F0_N=ip.F0_N,
        sensitivity=_sensitivity(p, objective, k, f0),
        a5_search=tuple(search),
        stroke_limit_a5_mm=stroke_limit,
        problem=p,
    )


def wearer_bounds(params: LegParams) -> DesignBounds:
    """The spring design's limits on the wearer, not a preload box: ``k`` within the parameter
    file's search range, ``|F| ≤ F_max`` (the CS's rating) and the preload within the rating
    (``F0 < 0`` with a compression-only spring is a gap before it engages)."""
    F = params.F_max_N
    return DesignBounds(0.0, params.k_max_N_per_mm * 1000.0, -F, F, F)


def strap_limits(
    wm: Any,
    motion: Any,
    loads: Any,
    pressure_limit_kPa: float | None,
    moments: Any = None,
    pin_slope: Any = None,
) -> tuple[LinearLimit, ...]:
    """Every strap's axial and pressure limit as constraints of the spring design; the moments
    without spring are :func:`~exo_pin.wearer.inverse.wearer_moments` on ``loads`` (the feet's
    loads with the added bodies carried) unless given (the compiled route's, ``loads`` then
    unused, with its pin reactions' slope ``pin_slope``)."""
    from .cuff_limits import cuff_limits
    from .cuff_straps import default_attachments, device_straps
    from .inverse import wearer_moments

    straps = default_attachments(wm, device_straps(wm))
    if pressure_limit_kPa is not None:
        straps = tuple(replace(a, pressure_limit_kPa=pressure_limit_kPa) for a in straps)
    if moments is None:
        moments = wearer_moments(wm, motion, loads)
    return cuff_limits(wm, motion, moments, straps, pin_slope=pin_slope)


def _search_a5(
    solve: Callable[[float, bool], tuple[WearerDesignProblem, float, float, float]],
    lo: float,
    hi: float,
    stroke_check: bool,
    say: Callable[[str], None],
) -> tuple[float, float | None, list[str]]:
    """Bounded 1-D search of ``a5`` on the exact inner optimum: best a5, stroke limit, bounds."""
    from scipy.optimize import minimize_scalar

    def ok(a5: float) -> bool:
        return (not stroke_check) or solve(a5, False)[0].stroke_ok

    def f(a5: float) -> float:
        return solve(a5, False)[3]

    n = max(2, int(np.ceil((hi - lo) / 10.0)) + 1)
    grid = [float(g) for g in np.linspace(lo, hi, n)]
    say(f"a5 search: {n} geometries from {lo:g} to {hi:g} mm")
    flags = [ok(g) for g in grid]
    if not any(flags):
        raise _no_a5(lo, hi)

    def edge(good: float, bad: float) -> float:
        """Bisect the a5 where the CS leaves its stroke, to 0.05 mm (the feasible end)."""
        while abs(bad - good) > 0.05:
            mid = 0.5 * (good + bad)
            good, bad = (mid, bad) if ok(mid) else (good, mid)
        return good

    limit = None
    for i in range(n - 1):  # the first feasible → infeasible step (increasing a5)
        if flags[i] and not flags[i + 1]:
            limit = edge(grid[i], grid[i + 1])
            break
    i_best = min((i for i in range(n) if flags[i]), key=lambda i: f(grid[i]))
    left = grid[i_best - 1] if i_best > 0 else grid[i_best]
    right = grid[i_best + 1] if i_best + 1 < n else grid[i_best]
    if i_best > 0 and not flags[i_best - 1]:
        left = edge(grid[i_best], grid[i_best - 1])
    if i_best + 1 < n and not flags[i_best + 1]:
        right = edge(grid[i_best], grid[i_best + 1])
    say(f"a5 search: Brent on [{left:.2f}, {right:.2f}] mm")
    if right > left:
        r = minimize_scalar(f, bounds=(left, right), method="bounded", options={"xatol": 0.05})
        cands = [float(r.x), float(left), float(right)]
    else:
        cands = [float(left)]
    best = min(cands, key=f)
    extra = []
    if abs(best - lo) <= 0.051:
        extra.append("a5_min")
    if abs(best - hi) <= 0.051:
        extra.append("a5_max")
    if limit is not None and abs(best - limit) <= 0.051:
        extra.append("CS stroke")
    return best, limit, extra


def _no_a5(lo: float, hi: float) -> ParameterError:
    return ParameterError(
        f"the CS leaves its stroke for every a5 in [{lo:g}, {hi:g}] mm on this motion",
        hint="compute through it without the stroke check, or change l6_mm/l7_mm",
        options=("check_stroke",),
    )
