"""What ``exo-pin wearer`` prints and writes for the muscles: a table, columns, a record, checks.

* the table: per condition the activation objective, the reserves' peak on coordinates the
  muscles span, and the mean metabolic rate over the work window in W/kg for Umberger 2010,
  Bhargava 2004 and the joint-work proxy, each with its change against (a) no device and (b) the
  device without spring (the same load);
* ``wearer.sto`` columns ``<muscle>_activation_<C>`` and ``metabolic_W_<C>`` (Umberger 2010,
  whole body);
* self-checks: muscle + actuator moments = the wearer's moments at every frame of every
  condition (≤ 1e-6 N·m), the KKT conditions of every frame's problem (≤ 1e-8), the metabolic
  energy over the window = the integral of the rate (trapezoid against Simpson, ≤ 1 %: the
  frames resolve the rate), the probes' own checks and the proxy's work sum.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..muscles.metabolic_checks import metabolic_checks, work_proxy_check
from ..muscles.so_report import BALANCE_TOL, KKT_TOL
from ..selfcheck import Check, at_most
from .muscle_judge import (
    ConditionMuscles,
    WearerMuscles,
    activation_objective,
    judge_study,
    muscle_states,
    wearer_muscles,
)
from .muscle_summary import ConditionLevel, MetabolicRate, MuscleSummary, RateChange

if TYPE_CHECKING:
    from ..human.osim import HumanModel
    from .study import WearerStudy

__all__ = [
    "MODELS",
    "MuscleLevel",
    "muscle_checks",
    "muscle_level",
    "muscle_summary",
    "muscle_table",
    "read_wearer_muscles",
    "sto_columns",
]

MODELS = ("Umberger2010", "Bhargava2004", "proxy")
ENERGY_REL_LIMIT = 0.01
"""Largest admissible relative difference of the trapezoid and Simpson integrals of the rate."""


def _bases(c: str) -> tuple[str, str]:
    suffix = "_load" if c.endswith("_load") else ""
    return "noexo" + suffix, "exo_nospring" + suffix


def _reserve_peak(cm: ConditionMuscles) -> float:
    """The largest |reserve generalized force| on a coordinate a muscle spans [N·m or N]."""
    so = cm.so
    spanned = np.any(np.abs(so.moment_arms) > 1e-12, axis=(0, 2)) & so.constrained
    return float(np.abs(so.actuator_moments[:, spanned]).max(initial=0.0))


def muscle_summary(
    judged: dict[str, ConditionMuscles], wm: WearerMuscles, seconds: float = 0.0
) -> MuscleSummary:
    """Per condition the objective, the reserves and the mean rates with their changes
    (``seconds``: the wall time the level took, as recorded)."""
    rates = {c: {m: cm.mean_rate_W_per_kg(m) for m in MODELS} for c, cm in judged.items()}
    conds: dict[str, ConditionLevel] = {}
    for c, cm in judged.items():
        metabolic: dict[str, MetabolicRate] = {}
        for m in MODELS:
            r = rates[c][m]
            changes: dict[str, RateChange] = {}
            for tag, base in zip(("vs_a", "vs_b"), _bases(c), strict=True):
                if base in rates and base != c:
                    old = rates[base][m]
                    pct = None if old == 0 else 100.0 * (r - old) / old
                    changes[f"change_{tag}"] = RateChange(r - old, pct)
            metabolic[m] = MetabolicRate(r, r * cm.body_mass, **changes)
        conds[c] = ConditionLevel(
            activation_objective=activation_objective(cm.so),
            activation_objective_per_frame=activation_objective(cm.so) / cm.so.times.size,
            reserve_peak_on_muscle_coordinates=_reserve_peak(cm),
            metabolic=metabolic,
        )
    first = next(iter(judged.values()))
    return MuscleSummary(
        model=str(wm.model_file),
        muscles=tuple(first.so.muscles),
        actuators=tuple(first.so.actuators),
        actuator_source=wm.actuator_source,
        metabolic_probes="the model's" if wm.metabolics.from_model else "OpenSim's defaults",
        window_s=(first.window[0], first.window[1]),
        body_mass_kg=first.body_mass,
        proxy_coordinates=tuple(first.proxy.coordinates),
        assumptions=tuple(wm.assumptions),
        conditions=conds,
        seconds=seconds,
    )


def muscle_table(summary: MuscleSummary) -> str:
    """The printed table (see the module docstring)."""
    w0, w1 = summary.window_s
    lines = [
        f"The device judged by the muscles ({len(summary.muscles)} muscles, actuators: "
        f"{summary.actuator_source}); mean metabolic rate over {w0:.3f}–{w1:.3f} s in W/kg of "
        f"the wearer's {summary.body_mass_kg:.2f} kg, change against (a) no device and (b) the "
        "device without spring in %.",
        f"{'condition':<19}{'Σa²/frame':>10}{'reserve':>9}"
        + "".join(f"{m[:9]:>11}{'Δa %':>7}{'Δb %':>7}" for m in MODELS),
    ]

    def pct(v: RateChange | None) -> str:
        return "—" if v is None or v.pct is None else f"{v.pct:+.1f}"

    for c, row in summary.conditions.items():
        cells = "".join(
            f"{row.metabolic[m].W_per_kg:>11.3f}"
            f"{pct(row.metabolic[m].change_vs_a):>7}"
            f"{pct(row.metabolic[m].change_vs_b):>7}"
            for m in MODELS
        )
        lines.append(
            f"{c:<19}{row.activation_objective_per_frame:>10.4f}"
            f"{row.reserve_peak_on_muscle_coordinates:>9.3f}{cells}"
        )
    lines.append(
        "Σa²/frame: the activation objective per frame (muscles and the reserves on coordinates "
        "muscles span); reserve: their peak |moment| [N·m]; proxy: joint work / (25 %, −120 %) "
        f"over {', '.join(summary.proxy_coordinates)}"
    )
    return "\n".join(lines)


def sto_columns(judged: dict[str, ConditionMuscles]) -> tuple[list[str], NDArray[np.float64]]:
    """``<muscle>_activation_<C>`` per condition, then ``metabolic_W_<C>`` (Umberger 2010)."""
    labels: list[str] = []
    cols: list[NDArray[np.float64]] = []
    for c, cm in judged.items():
        labels += [f"{m}_activation_{c}" for m in cm.so.muscles]
        cols.append(cm.so.activations)
    for c, cm in judged.items():
        labels.append(f"metabolic_W_{c}")
        cols.append(cm.umberger.total[:, None])
    return labels, np.hstack(cols)


def _simpson_gap(cm: ConditionMuscles) -> float:
    from scipy.integrate import simpson

    from ..muscles.metabolic_cost import metabolic_energy

    t = cm.so.times
    sel = (t >= cm.window[0] - 1e-9) & (t <= cm.window[1] + 1e-9)
    rate = cm.umberger.total[sel]
    trap = float(metabolic_energy(t[sel], rate))
    simp = float(simpson(rate, x=t[sel]))
    return abs(trap - simp) / max(abs(simp), 1e-300)


def muscle_checks(judged: dict[str, ConditionMuscles], wm: WearerMuscles) -> list[Check]:
    """The self-checks of the muscle level (see the module docstring)."""
    bal_worst, bal_where = 0.0, "-"
    kkt_worst, kkt_where = 0.0, "-"
    gap_worst, gap_where = 0.0, "-"
    for c, cm in judged.items():
        so = cm.so
        bal = np.abs(so.muscle_moments + so.actuator_moments - so.moments)[:, so.constrained]
        if bal.size and bal.max() >= bal_worst:
            t, j = np.unravel_index(int(np.argmax(bal)), bal.shape)
            coords = [n for n, k in zip(so.coordinates, so.constrained, strict=True) if k]
            bal_worst, bal_where = float(bal.max()), f"{c}, t = {so.times[t]:.4f} s, {coords[j]}"
        k = float(so.stationarity.max(initial=0.0))
        if k >= kkt_worst:
            kt = int(np.argmax(so.stationarity))
            kkt_worst, kkt_where = k, f"{c}, t = {so.times[kt]:.4f} s"
        g = _simpson_gap(cm)
        if g >= gap_worst:
            gap_worst, gap_where = g, c
    n = sum(cm.so.times.size for cm in judged.values())
    out = [
        at_most(
            "muscle + actuator moments − the wearer's moments, every frame and condition",
            bal_worst,
            BALANCE_TOL,
            "N·m",
            detail=f"worst at {bal_where}; {n} frames",
            hint="the solver did not meet the balance: report the inputs",
        ),
        at_most(
            "KKT residual of every frame's static optimization",
            kkt_worst,
            KKT_TOL,
            detail=f"worst at {kkt_where}",
            hint="the solver stopped short of the optimum: report the inputs",
        ),
        at_most(
            "metabolic energy over the window = ∫ rate dt (trapezoid vs Simpson)",
            gap_worst,
            ENERGY_REL_LIMIT,
            detail=f"worst relative difference, condition {gap_where} (Umberger 2010)",
            hint="the frames are too coarse for the metabolic rate: use a finer motion",
        ),
    ]
    ref = judged.get("exo_load", next(iter(judged.values())))
    states = muscle_states(ref.so, wm.muscles)
    for model, rate in (("Umberger2010", ref.umberger), ("Bhargava2004", ref.bhargava)):
        for chk in metabolic_checks(wm.metabolics.first(model), states, rate):
            out.append(dataclasses.replace(chk, detail=f"{chk.detail}; condition {ref.name}"))
    out.append(work_proxy_check(ref.proxy))
    return out


@dataclass(frozen=True)
class MuscleLevel:
    """What ``exo-pin wearer`` adds for the muscles: the summary (``summary.json``'s
    ``muscles`` is its ``record()``), its checks, its ``wearer.sto`` columns, the judged
    conditions."""

    summary: MuscleSummary
    checks: list[Check]
    columns: tuple[list[str], NDArray[np.float64]]
    judged: dict[str, ConditionMuscles]


def muscle_level(
    study: WearerStudy,
    events: tuple[Any, ...],
    wm: WearerMuscles,
    progress: Callable[[str], None] = lambda _: None,
) -> MuscleLevel:
    """Judge every condition of ``study`` by the muscles ``wm`` (:func:`wearer_muscles`)."""
    import time

    from .report_figures import cycle_window

    t0 = time.perf_counter()
    progress(
        f"      the muscles: static optimization of {len(study.conditions)} conditions, "
        f"{len(wm.muscles)} muscles, {len(wm.actuators)} actuators; metabolic rates"
    )
    w = cycle_window(study, events)
    judged = judge_study(study, wm, (w[0], w[1]))
    summary = muscle_summary(judged, wm, seconds=time.perf_counter() - t0)
    return MuscleLevel(summary, muscle_checks(judged, wm), sto_columns(judged), judged)


def read_wearer_muscles(
    model_file: str | Path, hm: HumanModel, actuator_files: Sequence[str | Path] = ()
) -> WearerMuscles | None:
    """:func:`wearer_muscles`, with a printed note when the model has no muscles."""
    wm = wearer_muscles(model_file, hm, actuator_files)
    if wm is None:
        print(
            f"note: {Path(model_file).name} has no muscles: the muscle level (static "
            "optimization, metabolic rate) is skipped"
        )
    return wm
