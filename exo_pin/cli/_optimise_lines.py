"""What ``exo-pin optimise`` prints of its result: the spring designed over a gait, and the
spring for walking on the wearer (``--wearer``), one line per load, its sensitivity and the
comparisons."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..design.study import SpringDesignStudy
    from ..wearer.spring_choice import SpringOptimum
    from ..wearer.spring_compare import SpringComparison
    from ..wearer.spring_muscle_compare import Comparison


def print_design(study: SpringDesignStudy, source: str, n: int, vary: tuple[str, ...]) -> None:
    """The design over a gait: the optimum, the objective there and at the study's springs, the
    per-joint change, the sensitivity and IPOPT's status."""
    from ..numbers import fixed

    u = study.unit
    print()
    print(f"objective: {study.objective} [{u}] over {source} ({n} samples)")
    if not study.spring_helps:
        print("no spring lowers the objective on this gait: the optimum is k = 0 (no spring)")
    print(
        f"optimum:   k = {study.k_N_per_m / 1000:.4f} N/mm, F0 = {fixed(study.F0_N, 2)} N"
        + (
            f", a5 = {study.a5_m * 1000:.2f} mm"
            if "a5" in vary
            else f" (a5 = {study.a5_m * 1000:g} mm fixed)"
        )
        + ("" if "F0" in vary else " (F0 fixed)")
    )
    print(f"  objective at the optimum     {study.objective_value:10.4f} {u}")
    for label, value, better in (
        (
            f"k = {study.nominal_k_N_per_mm:g} N/mm",
            study.objective_at_nominal_k,
            study.improvement_over_nominal_k_pct,
        ),
        (
            f"k = {study.study_k_N_per_mm:g}",
            study.objective_at_study_k,
            study.improvement_over_study_k_pct,
        ),
    ):
        print(
            f"  at the study's {label:<14}{value:10.4f} {u} "
            f"({better:+.2f}% better at the optimum)"
        )
    print(f"  with no spring               {study.objective_no_spring:10.4f} {u}")
    if study.mirror_objective_value is not None:
        print(
            f"  checked with Pinocchio on the rebuilt leg: {study.objective_value:.6f} "
            f"(CasADi mirror: {study.mirror_objective_value:.6f})"
        )
    print(
        "  RMS torque change against no spring: "
        + ", ".join(
            f"{j} {v:+.1f}%" if v is not None else f"{j} n/a"
            for j, v in study.per_joint_change_pct.items()
        )
    )
    print(
        f"  d objective / dk at the optimum: {study.d_objective_dk_per_N_per_mm:.4g} {u} per N/mm"
    )
    print(
        f"  active: {', '.join(study.active_constraints) or 'none (interior optimum)'}; "
        f"IPOPT: {study.solver_status} in {study.iterations} iterations"
    )


def _table(rows: Sequence[SpringOptimum], unit: str) -> str:
    """One line per load: the optimum, its value and the comparisons."""
    head = (
        f"{'load':>6} {'k N/mm':>8} {'F0 N':>7} {'a5 mm':>7} {'optimum':>9} {'no spring':>9} "
        f"{'k=2':>9} {'k=5.7995':>9} {'IPOPT rel':>9}  on bounds"
    )
    lines = [f"objective in {unit}", head]
    for o in rows:
        lines.append(
            f"{o.load_kg:>4g}kg {o.k_N_per_m / 1000:8.3f} {o.F0_N:7.1f} {o.a5_mm:7.2f} "
            f"{o.value:9.4f} {o.value_no_spring:9.4f} {o.at_study_k[2.0]:9.4f} "
            f"{o.at_study_k[5.7995]:9.4f} {o.ipopt_relative_difference:9.1e}  "
            f"{', '.join(o.on_bounds) or 'none (interior)'}"
        )
    return "\n".join(lines)


def print_wearer(
    source: str,
    results: Sequence[SpringOptimum],
    comparisons: Sequence[SpringComparison],
    muscles: Comparison | None,
) -> None:
    """The spring for walking: one line per load, the sensitivity and where ``k`` lies against
    the literature, the stroke, the comparisons and (with a muscle objective) the muscles'."""
    from ..wearer.spring_choice import LITERATURE_K_N_PER_MM

    main = results[0]
    muscle_lines = [] if muscles is None else muscles.lines()
    print()
    print(f"the spring for walking on {source}: {', '.join(main.problem.coordinates)}")
    print(_table(results, main.unit))
    lo, hi = LITERATURE_K_N_PER_MM
    for o in results:
        s = o.sensitivity
        k = o.k_N_per_m / 1000
        where = "inside" if lo <= k <= hi else "outside"
        print(
            f"  {o.load_kg:g} kg: dJ/dk = {s.d_objective_dk_per_N_per_mm:.4g} {o.unit} per N/mm;"
            f" within 1 % of the optimum for k in [{s.k_within_1pct_N_per_mm[0]:.2f}, "
            f"{s.k_within_1pct_N_per_mm[1]:.2f}] N/mm; k = {k:.3f} N/mm is {where} the "
            f"{lo:g}-{hi:g} kN/m of passive-exoskeleton studies"
        )
        if o.stroke_limit_a5_mm is not None:
            print(
                f"  {o.load_kg:g} kg: the CS leaves its stroke for "
                f"a5 > {o.stroke_limit_a5_mm:.2f} mm"
            )
    print()
    for c in comparisons:
        print("\n".join(c.lines()))
        print()
    if muscle_lines:
        print("\n".join(muscle_lines))
        print()
