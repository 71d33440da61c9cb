"""What ``exo-pin sweep`` prints of its best designs: by the rms torque (on gaits or the
wearer) or, with a muscle objective, by the wearer's muscles with the self-checks."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..sweep.best import BestDesigns


def print_best(best: BestDesigns) -> None:
    """The feasible count, the best designs by mean and by worst case, the study's geometry."""
    print(f"feasible designs: {best.n_feasible} of {best.n_designs}")
    for d, label in (
        (best.best_by_mean, "best by mean"),
        (best.best_by_worst, "best by worst case"),
    ):
        if d is None:
            print(f"{label}: none feasible")
            continue
        params = ", ".join(f"{k} = {v:g}" for k, v in d.parameters.items())
        print(
            f"{label}: {params}; k = {d.k_N_per_mm:.4g} N/mm, F0 = {d.F0_N:.4g} N; "
            f"rms mean {d.objective_mean_Nm:.3f} N·m, worst {d.objective_worst_Nm:.3f} N·m"
        )
    s = best.baseline
    if s is None:
        return
    print(
        f"the study's geometry: rms mean {s.objective_mean_Nm:.3f} N·m, worst "
        f"{s.objective_worst_Nm:.3f} N·m (k = {s.k_N_per_mm:.4g} N/mm, F0 = "
        f"{s.F0_N:.4g} N)" + ("" if s.feasible else f"; infeasible: {s.reason}")
    )


def print_muscles(best: BestDesigns) -> int:
    """The designs ranked by the muscle measure, the study's geometry and the self-checks; the
    exit status (3 when a self-check failed: the files are written and record it)."""
    import sys

    from ..selfcheck import format_checks

    mus = best.muscles
    if mus is None:
        print_best(best)
        return 0
    unit, mean = mus.unit, mus.ranked_by.split(":")[0]
    print(f"feasible designs: {mus.n_feasible} of {best.n_designs}")
    shown = f"[{unit}]" if unit else "(dimensionless)"
    print(f"objective {mus.objective}: {mus.definition} {shown}; designs ranked by its "
          "mean over the trial × load cases")  # fmt: skip
    act, met = "activation_mean_sum_a2", "metabolic_mean_W_per_kg"
    rank = mus.ranking
    if rank:
        names = list(rank[0].parameters)
        print(f"{'rank':>4}" + "".join(f"{n:>10}" for n in names)
              + f"{'k N/mm':>9}{'F0 N':>8}{'Σa² mean [1]':>14}{'W/kg mean':>11}"
              f"{'rms N·m':>9}")  # fmt: skip
        for i, r in enumerate(rank, 1):
            print(f"{i:>4}" + "".join(f"{r.parameters[n]:>10.4g}" for n in names)
                  + f"{r.k_N_per_mm:>9.3f}{r.F0_N:>8.1f}{r.measures[act]:>14.7g}"
                  f"{r.measures[met]:>11.4f}{r.objective_mean_Nm:>9.3f}")  # fmt: skip
    for d, label in ((mus.best_by_mean, "best by mean"), (mus.best_by_worst, "best by worst case")):
        if d is None:
            print(f"{label}: none feasible")
            continue
        params = ", ".join(f"{k} = {v:g}" for k, v in d.parameters.items())
        print(f"{label}: {params}; k = {d.k_N_per_mm:.4g} N/mm, F0 = {d.F0_N:.4g} N; "
              f"{mean} {d.measures[mean]:.7g}" + (f" {unit}" if unit else ""))  # fmt: skip
    s = best.baseline
    if s is not None:
        print(
            f"the study's geometry: Σa² mean {s.measures[act]:.7g}, {s.measures[met]:.4f} W/kg, "
            f"rms mean {s.objective_mean_Nm:.3f} N·m (k = {s.k_N_per_mm:.4g} N/mm, F0 = "
            f"{s.F0_N:.4g} N)" + ("" if s.feasible else f"; infeasible: {s.reason}")
        )
    checks = mus.self_checks
    if checks:
        print(format_checks(checks))
    failed = [c.name for c in checks if not c.passed]
    if failed:
        print(f"{len(failed)} self-check(s) failed (recorded in best.json): {'; '.join(failed)}",
              file=sys.stderr)  # fmt: skip
        return 3
    return 0
