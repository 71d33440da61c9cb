"""A wearer sweep judged by the muscles: each design's spring chosen by the activations or the
metabolic rate, the designs ranked by it, and the self-checks of the best one.

With the ``activation`` objective each design's always-engaged spring is the exact minimiser of
the sum over the trial × load cases of their activation objectives (Σ a² over the frames,
:func:`~exo_pin.wearer.spring_muscles.pooled_activation_optimum`); with ``metabolic`` IPOPT
lowers the mean over the cases of their Umberger 2010 mean rate from there
(:func:`~exo_pin.wearer.spring_metabolic.pooled_metabolic_optimum`), as ``optimise`` on the
wearer does for one case. Every row gets both measures at that spring (a fresh static
optimization each) and the design's mean and worst over its cases; the designs are ranked by
the mean of the chosen measure.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..selfcheck import Check, at_least, at_most
from ..wearer.muscle_judge import activation_objective
from ..wearer.spring_muscle_compare import FRESH_REL_TOL
from ..wearer.spring_muscles import (
    MuscleSpringProblem,
    design_polygon,
    pooled_activation_optimum,
)
from .best import MuscleRanking, RankedDesign

__all__ = [
    "MEASURES",
    "MUSCLE_COLUMNS",
    "MUSCLE_OBJECTIVES",
    "MuscleChoice",
    "muscle_checks",
    "muscle_measures",
    "muscle_ranking",
    "muscle_spring",
    "with_muscle_summary",
]

MUSCLE_OBJECTIVES = ("activation", "metabolic")


@dataclass(frozen=True)
class Measure:
    """One muscle measure: its row column, its design-level columns, its words and unit."""

    column: str
    mean: str
    worst: str
    definition: str
    unit: str  # "" : dimensionless


MEASURES = {
    "activation": Measure(
        "activation_sum_a2", "activation_mean_sum_a2", "activation_worst_sum_a2",
        "Σ a² over the frames of the muscles' activations and the counted reserves' controls "
        "(static optimization at the spring)", "",
    ),
    "metabolic": Measure(
        "metabolic_W_per_kg", "metabolic_mean_W_per_kg", "metabolic_worst_W_per_kg",
        "Umberger 2010 whole-body mean metabolic rate over the gait window", "W/kg",
    ),
}  # fmt: skip
"""The two measures every row of a muscle-judged sweep carries."""

MUSCLE_COLUMNS = tuple(c for m in MEASURES.values() for c in (m.column, m.mean, m.worst))
"""The columns a muscle objective adds to each row."""


@dataclass(frozen=True)
class MuscleChoice:
    """The spring the muscles chose over a design's cases.

    Attributes:
        k_N_per_m, F0_N: the spring.
        value: the optimiser's objective there (the sum over the cases of Σ a², or the mean
            over the cases of the rate [W/kg]).
        activation_optimum: ``(k [N/m], F0 [N])`` of the activation optimum (the metabolic
            search's start; the spring itself for ``activation``).
    """

    objective: str
    k_N_per_m: float
    F0_N: float
    value: float
    activation_optimum: tuple[float, float]


def muscle_spring(problems: Sequence[MuscleSpringProblem], objective: str) -> MuscleChoice:
    """The spring the muscles choose over the cases (see the module docstring)."""
    k, f0, value, _ = pooled_activation_optimum(problems)
    start = (k, f0)
    if objective == "metabolic":
        from ..wearer.spring_metabolic import pooled_metabolic_optimum

        k, f0, value, _ = pooled_metabolic_optimum(problems, start)
    return MuscleChoice(objective, k, f0, value, start)


def pooled(objective: str, per_case: Sequence[float]) -> float:
    """The optimiser's objective from the cases' measures: their sum (activation), their mean
    (metabolic)."""
    return float(np.sum(per_case) if objective == "activation" else np.mean(per_case))


def muscle_measures(mp: MuscleSpringProblem, k: float, f0: float) -> dict[str, float]:
    """Both measures of one case at the spring, from a fresh static optimization."""
    j = mp.judge(k, f0)
    return {
        MEASURES["activation"].column: activation_objective(j.so),
        MEASURES["metabolic"].column: j.mean_rate_W_per_kg("Umberger2010"),
    }


def with_muscle_summary(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Add each measure's mean and worst over the design's cases to its rows."""
    for m in MEASURES.values():
        v = np.array([r[m.column] for r in rows], dtype=float)
        for r in rows:
            r[m.mean], r[m.worst] = float(np.mean(v)), float(np.max(v))
    return rows


def muscle_ranking(
    path: Path, names: Sequence[str], objective: str, top: int = 10
) -> MuscleRanking:
    """``best.json``'s ``muscles`` entry (without its self-checks): the feasible designs with
    the lowest mean (and worst) of the measure, and the first ``top`` of them in order."""
    import pyarrow.parquet as pq

    m = MEASURES[objective]
    other = [x for x in MEASURES.values() if x is not m]
    measures = [m.mean, m.worst, *(x.mean for x in other)]
    keep = [*names, "design", "gait_index", "feasible", "k_N_per_mm", "F0_N",
            "objective_mean_Nm", *measures]  # fmt: skip
    cols = pq.read_table(path, columns=keep).to_pydict()
    first = np.asarray(cols["gait_index"]) == 0
    d = {c: np.asarray(cols[c])[first] for c in keep}
    ok = np.flatnonzero(d["feasible"].astype(bool) & np.isfinite(d[m.mean].astype(float)))

    def ranked(i: int) -> RankedDesign:
        return RankedDesign(
            design=int(d["design"][i]),
            parameters={n: float(d[n][i]) for n in names},
            k_N_per_mm=float(d["k_N_per_mm"][i]),
            F0_N=float(d["F0_N"][i]),
            objective_mean_Nm=float(d["objective_mean_Nm"][i]),
            measures={c: float(d[c][i]) for c in measures},
        )

    order = ok[np.argsort(d[m.mean][ok], kind="stable")]
    return MuscleRanking(
        objective=objective,
        measure=m.column,
        definition=m.definition,
        unit=m.unit,
        ranked_by=f"{m.mean}: the mean over the trial × load cases",
        n_feasible=int(ok.size),
        best_by_mean=ranked(int(order[0])) if ok.size else None,
        best_by_worst=ranked(int(ok[np.argmin(d[m.worst][ok])])) if ok.size else None,
        ranking=tuple(ranked(int(i)) for i in order[:top]),
    )


def muscle_checks(
    objective: str,
    swept: Sequence[dict[str, Any]],
    fresh: Sequence[dict[str, Any]],
    choice: MuscleChoice,
    problems: Sequence[MuscleSpringProblem],
) -> list[Check]:
    """The best design's self-checks: ``fresh`` (its rows evaluated again in this process)
    reproduce ``swept`` (its rows from the sweep's workers); the optimiser's objective equals
    fresh static optimizations' at its spring; the muscles balance the moments there; the
    spring is no worse than no spring (activation) or than the activation optimum
    (metabolic)."""
    m = MEASURES[objective]
    k, f0 = choice.k_N_per_m, choice.F0_N

    def rel(a: float, b: float) -> float:
        return abs(a - b) / max(abs(b), 1e-300)

    worst = max(
        max(rel(f[m.column], s[m.column]) for f, s in zip(fresh, swept, strict=True)),
        max(rel(f["k_N_per_mm"], s["k_N_per_mm"]) for f, s in zip(fresh, swept, strict=True)),
        max(rel(f["F0_N"], s["F0_N"]) for f, s in zip(fresh, swept, strict=True)),
    )
    judged = [mp.judge(k, f0) for mp in problems]
    values = [
        activation_objective(j.so) if objective == "activation"
        else j.mean_rate_W_per_kg("Umberger2010")
        for j in judged
    ]  # fmt: skip
    residual = max(
        float(np.max(np.abs(j.so.muscle_moments + j.so.actuator_moments - j.so.moments)
                     [:, j.so.constrained]))
        for j in judged
    )  # fmt: skip
    out = [
        at_most(
            f"the best design evaluated afresh in this process reproduces the sweep's "
            f"{m.column}, k and F0 (every case)",
            worst, FRESH_REL_TOL, detail=f"largest relative difference over {len(swept)} case(s)",
            hint="the workers' result differs from this process's: report this with the inputs",
        ),
        at_most(
            f"the {objective} optimiser's objective at its spring equals fresh static "
            "optimizations'",
            rel(choice.value, pooled(objective, values)), FRESH_REL_TOL,
            detail=f"optimiser {choice.value:.10g}, fresh {pooled(objective, values):.10g} "
            "(relative)",
            hint="the optimiser stopped short of its own objective: report this with the inputs",
        ),
        at_most(
            "muscles + actuators = the wearer's moments at the best design's spring",
            residual, 1e-6, "N·m", detail="every frame and case",
            hint="static optimization did not meet the balance: report this with the inputs",
        ),
    ]  # fmt: skip
    if objective == "activation":
        d = np.concatenate([design_polygon(mp)[1] for mp in problems])
        if np.all(d >= 0):  # no spring (k = 0, F0 = 0) is an allowed always-engaged spring
            zero = pooled(objective, [activation_objective(mp.judge(0.0, 0.0).so)
                                      for mp in problems])  # fmt: skip
            out.append(
                at_least(
                    "the best design's activation optimum no worse than no spring",
                    zero - choice.value, -FRESH_REL_TOL * max(1.0, zero), detail=(
                        f"Σ a² summed over the cases: no spring {zero:.6g}, optimum "
                        f"{choice.value:.6g}"
                    ),
                    hint="the QP missed the optimum: report this with the inputs",
                )
            )  # fmt: skip
    else:
        ka, fa = choice.activation_optimum
        start = pooled(objective, [mp.judge(ka, fa).mean_rate_W_per_kg("Umberger2010")
                                   for mp in problems])  # fmt: skip
        out.append(
            at_least(
                "the best design's metabolic optimum no worse than its activation optimum",
                start - choice.value, 0.0, "W/kg",
                detail=f"activation optimum {start:.6g} W/kg, metabolic {choice.value:.6g} W/kg",
                hint="IPOPT went uphill: report this with the inputs",
            )
        )  # fmt: skip
    return out
