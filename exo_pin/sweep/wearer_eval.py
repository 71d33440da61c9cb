"""One design of a sweep on the wearer: every trial × load, one exact spring for all of them.

For a geometry (any parameter of the parameter file) and each trial × carried load the wearer
model is rebuilt (:func:`exo_pin.wearer.device.build_wearer`), the device follows the motion
(:func:`exo_pin.wearer.motion.follow`, without the stroke check: leaving the stroke is recorded)
and the affine data of the chosen moments in ``(k, F0)`` are collected
(:func:`exo_pin.wearer.spring_design.design_problem`, hip and knee flexion of both legs by
default). The cases are pooled into one problem whose rms is the mean over the cases of their
mean squares (each case's rows scaled by ``sqrt(N / (C·T_c))``), and its global optimum within
the parameter file's bounds is :func:`exo_pin.wearer.spring_design.exact_optimum`'s (the
compression-only law by default, as ``exo-pin optimise --wearer``). With one case the pooled
problem is that case's problem, so ``(k, F0)`` are those of
:func:`exo_pin.wearer.spring_choice.optimise_for_wearer`.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ExoPinError, WearerError
from ..numbers import fixed
from ..output_folder import OutputFolder
from ..selfcheck import at_most
from ..wearer.spring_design import exact_optimum
from .best import MuscleRanking, SweepBaseline, WearerCases
from .evaluate import with_robust_summary
from .options import SweepOptions
from .outputs import (
    best_designs,
    concat_chunks,
    plot_pareto,
    rows_table,
    summary_columns,
)
from .run import NAMES, SweepResult, compute_chunks
from .space import DesignSpace
from .wearer_cases import (
    DesignCases,
    WearerSetting,
    WearerSweepTrial,
    case_list,
    design_cases,
    pool_problems,
    sweep_coordinates,
    sweep_trial,
)
from .wearer_muscles import (
    MEASURES,
    MUSCLE_COLUMNS,
    MUSCLE_OBJECTIVES,
    MuscleChoice,
    muscle_checks,
    muscle_measures,
    muscle_ranking,
    muscle_spring,
    with_muscle_summary,
)

__all__ = [
    "WearerSetting",
    "WearerSweepTrial",
    "evaluate_wearer_design",
    "pool_problems",
    "row_columns",
    "run_wearer_sweep",
    "sweep_trial",
    "wearer_chunk_table",
]

OBJECTIVE = "rms: sqrt(mean over frames and the chosen coordinates of u^2) [N·m], per case"


def row_columns(coordinates: Sequence[str], objective: str = "rms") -> tuple[str, ...]:
    """The columns of a result row after the swept parameters (one row per design × case);
    the muscle objectives add both muscle measures, per case and the design's mean and worst
    (:data:`~exo_pin.sweep.wearer_muscles.MUSCLE_COLUMNS`)."""
    extra = MUSCLE_COLUMNS if objective in MUSCLE_OBJECTIVES else ()
    return (
        "design", "gait_index", "gait", "trial", "load_kg", "feasible", "reason",
        "k_N_per_mm", "F0_N", "objective_Nm",
        *(f"rms_{c}_Nm" for c in coordinates), *(f"peak_{c}_Nm" for c in coordinates),
        "spring_peak_force_N", "stroke_used_mm", "stroke_use", "in_stroke",
        "objective_mean_Nm", "objective_worst_Nm", *extra,
    )  # fmt: skip


def _failed(
    design: int, values: dict[str, float], setting: WearerSetting,
    trials: Sequence[WearerSweepTrial], reason: str,
) -> list[dict[str, Any]]:  # fmt: skip
    cols = row_columns(sweep_coordinates(setting, trials), setting.objective)
    out = []
    for c, (_, tr, m) in enumerate(case_list(setting, trials)):
        row: dict[str, Any] = {k: float("nan") for k in cols}
        row.update(values)
        row.update(
            design=design, gait_index=c, gait=f"{tr.name}@{m:g}kg", trial=tr.name, load_kg=m,
            feasible=False, reason=reason, in_stroke=False,
        )  # fmt: skip
        out.append(row)
    return out


def evaluate_wearer_design(
    design: int,
    values: dict[str, float],
    setting: WearerSetting,
    trials: Sequence[WearerSweepTrial],
) -> list[dict[str, Any]]:
    """Evaluate one geometry on every trial × load; one row per case (:func:`row_columns`)."""
    return _evaluate(design, values, setting, trials)[0]


def _evaluate(
    design: int,
    values: dict[str, float],
    setting: WearerSetting,
    trials: Sequence[WearerSweepTrial],
) -> tuple[list[dict[str, Any]], DesignCases | None, MuscleChoice | None]:
    """:func:`evaluate_wearer_design`, with the design's cases and the muscles' choice."""
    cases = design_cases(values, setting, trials)
    if isinstance(cases, str):
        return _failed(design, values, setting, trials, cases), None, None
    lo, hi = cases.params.stroke_m
    choice = None
    try:
        if cases.muscles:
            choice = muscle_spring(cases.muscles, setting.objective)
            k, f0 = choice.k_N_per_m, choice.F0_N
        else:
            k, f0 = exact_optimum(pool_problems(cases.problems), "rms")
    except ExoPinError as exc:
        return _failed(design, values, setting, trials, f"no feasible spring: {exc}"), cases, None
    rows: list[dict[str, Any]] = []
    reasons: list[str] = []
    each = zip(cases.problems, cases.lengths, case_list(setting, trials), strict=True)
    for c, (p, length, (_, tr, m)) in enumerate(each):
        u = p.moments(k, f0)
        used = max(float(np.ptp(L)) for L in length.values())
        inside = True
        for side, L in length.items():
            out = np.flatnonzero((L < lo - 1e-12) | (L > hi + 1e-12))
            if out.size and inside:
                inside = False
                i = int(out[0])
                reasons.append(
                    f"the CS ({side}) leaves its stroke [{lo * 1000:.2f}, {hi * 1000:.2f}] mm on "
                    f"{tr.name} with {m:g} kg at t = {fixed(p.time_s[i])} s "
                    f"(L = {L[i] * 1000:.2f} mm)"
                )
        row: dict[str, Any] = dict(values)
        row.update(
            design=design, gait_index=c, gait=f"{tr.name}@{m:g}kg", trial=tr.name, load_kg=m,
            k_N_per_mm=k / 1000.0, F0_N=f0, objective_Nm=float(np.sqrt(np.mean(u**2))),
            spring_peak_force_N=float(np.max(np.abs(p.forces(k, f0)))),
            stroke_used_mm=used * 1000.0, stroke_use=used / (hi - lo), in_stroke=inside,
        )  # fmt: skip
        for j, name in enumerate(p.coordinates):
            row[f"rms_{name}_Nm"] = float(np.sqrt(np.mean(u[:, j] ** 2)))
            row[f"peak_{name}_Nm"] = float(np.max(np.abs(u[:, j])))
        if cases.muscles:
            row.update(muscle_measures(cases.muscles[c], k, f0))
        rows.append(row)
    if cases.muscles:
        with_muscle_summary(rows)
    return with_robust_summary(rows, reasons), cases, choice


def wearer_chunk_table(
    designs: Sequence[tuple[int, dict[str, float]]],
    setting: WearerSetting,
    trials: Sequence[WearerSweepTrial],
    names: Sequence[str],
) -> Any:
    """A chunk's rows as a pyarrow table (the task a worker runs)."""
    rows: list[dict[str, Any]] = []
    for design, values in designs:
        rows += evaluate_wearer_design(design, values, setting, trials)
    return rows_table(
        rows, names, row_columns(sweep_coordinates(setting, trials), setting.objective)
    )


def _fingerprint(
    space: DesignSpace, setting: WearerSetting, trials: Sequence[WearerSweepTrial]
) -> str:
    h = hashlib.sha256()
    doc = [space.names, asdict(setting.params), repr(setting.mount), setting.loads_kg,
           setting.coordinates, setting.compression_only, "wearer"]  # fmt: skip
    if setting.objective != "rms":
        doc.append(setting.objective)
    h.update(json.dumps(doc, sort_keys=True, default=str).encode())
    h.update(np.ascontiguousarray(space.values).tobytes())
    for tr in trials:
        h.update(f"{tr.name}|{tr.human.path}".encode())
        for arr in (tr.time_s, tr.q, tr.v, tr.a):
            h.update(np.ascontiguousarray(arr).tobytes())
        for frame in tr.loads:
            for ld in frame:
                h.update(ld.body.encode())
                h.update(np.concatenate([ld.force, ld.point, ld.torque]).tobytes())
    return h.hexdigest()


def run_wearer_sweep(
    space: DesignSpace,
    setting: WearerSetting,
    trials: Sequence[WearerSweepTrial],
    out: str | Path,
    options: SweepOptions | None = None,
    *,
    folder: OutputFolder | None = None,
) -> SweepResult:
    """Evaluate every design on every trial × load and write ``sweep.parquet``, ``best.json``
    and ``pareto.png`` (chunks, scatter, resume as :func:`exo_pin.sweep.run.run_sweep`), the
    final files through ``folder`` (an entered :class:`OutputFolder` on ``out``, by default one
    is opened here).

    Returns:
        what was done (``n_gaits`` counts the trial × load cases).
    """
    if len(space) == 0 or not trials or not setting.loads_kg:
        raise ExoPinError("a wearer sweep needs at least one design, one trial and one load")
    options = SweepOptions() if options is None else options
    options.check()
    out = Path(out)
    if folder is None:
        with OutputFolder(out, "sweep", force=options.force) as opened:
            return run_wearer_sweep(space, setting, trials, out, options, folder=opened)
    folder.check_free(*NAMES)  # before the work
    coords = sweep_coordinates(setting, trials)
    if setting.objective in MUSCLE_OBJECTIVES:
        missing = [tr.name for tr in trials if tr.muscles is None]
        if missing:
            raise WearerError(
                f"the {setting.objective} objective needs the wearer's muscles: the model of "
                f"{', '.join(missing)} has none",
                hint="sweep a model with muscles, or the rms objective",
            )

    if options.chunk_size is None and setting.objective in MUSCLE_OBJECTIVES:
        # a design takes seconds (activation) to minutes (metabolic): not timed
        options = replace(options, chunk_size=1)
    chunks = compute_chunks(
        space, out, _fingerprint(space, setting, trials), wearer_chunk_table, setting,
        list(trials), lambda: evaluate_wearer_design(0, space.design(0), setting, trials),
        folder, options,
    )  # fmt: skip
    paths = chunks.paths
    columns = row_columns(coords, setting.objective)
    final = folder.write_with(
        "sweep.parquet", lambda tmp: concat_chunks(paths, tmp, space.names, columns)
    )
    table = summary_columns(final, space.names, columns)
    values = {n: float(getattr(setting.params, n)) for n in space.names}
    rows = evaluate_wearer_design(-1, values, setting, trials)
    r = rows[0]
    by_muscles = setting.objective in MUSCLE_OBJECTIVES
    baseline = SweepBaseline(
        parameters=values, feasible=r["feasible"], reason=r["reason"],
        k_N_per_mm=float(r["k_N_per_mm"]), F0_N=float(r["F0_N"]),
        objective_mean_Nm=float(r["objective_mean_Nm"]),
        objective_worst_Nm=float(r["objective_worst_Nm"]),
        measures={k: float(r[k]) for k in MUSCLE_COLUMNS[1::3]} if by_muscles else {},
    )  # fmt: skip
    best = replace(
        best_designs(table, space.names, baseline),
        objective=OBJECTIVE,
        wearer=WearerCases(
            coordinates=tuple(coords), loads_kg=tuple(setting.loads_kg),
            trials=tuple(tr.name for tr in trials), compression_only=setting.compression_only,
        ),
        muscles=_muscles_entry(final, space, setting, trials) if by_muscles else None,
    )  # fmt: skip
    folder.write_text("best.json", json.dumps(best.record(), indent=2) + "\n")
    folder.write_with("pareto.png", lambda tmp: plot_pareto(table, space.names, tmp))
    return chunks.result(out, len(space), len(trials) * len(setting.loads_kg), best)


def _muscles_entry(
    path: Path, space: DesignSpace, setting: WearerSetting, trials: Sequence[WearerSweepTrial]
) -> MuscleRanking:
    """The ranking by the muscle measure and the best design's self-checks (it is evaluated
    again here, and its rows compared with the sweep's)."""
    import pyarrow.parquet as pq

    entry = muscle_ranking(path, space.names, setting.objective)
    best = entry.best_by_mean
    checks = []
    if best is not None:
        i = best.design
        measure = MEASURES[setting.objective].column
        cols = pq.read_table(path, columns=["design", "k_N_per_mm", "F0_N", measure])
        t = cols.to_pydict()
        swept = [{c: t[c][r] for c in t} for r in range(len(t["design"])) if t["design"][r] == i]
        fresh, cases, choice = _evaluate(i, space.design(i), setting, trials)
        if cases is None or choice is None:  # feasible on the workers, not here
            checks = [
                at_most(
                    "the best design evaluated afresh in this process has a spring",
                    float("inf"), 0.0, detail=str(fresh[0]["reason"]),
                    hint="the workers' result differs from this process's: report this",
                )
            ]  # fmt: skip
        else:
            checks = muscle_checks(setting.objective, swept, fresh, choice, cases.muscles)
    return replace(entry, self_checks=tuple(checks))
