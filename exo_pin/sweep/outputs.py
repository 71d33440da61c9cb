"""What a sweep writes: per-chunk and final parquet tables, ``best.json`` and the Pareto PNG.

The chunks are written here (:func:`write_table`, atomic); the final files go through the run's
:class:`~exo_pin.output_folder.OutputFolder`.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .best import GAIT_OBJECTIVE, BestDesigns, SweepBaseline, SweepDesign
from .evaluate import ROW_COLUMNS

__all__ = [
    "ROW_GROUP",
    "best_designs",
    "concat_chunks",
    "design_table",
    "plot_pareto",
    "rows_table",
    "schema",
    "summary_columns",
    "write_table",
]

_INT = ("design", "gait_index")
_STR = ("gait", "reason", "trial")
_BOOL = ("feasible", "in_stroke")


def schema(names: Sequence[str], columns: Sequence[str] = ROW_COLUMNS) -> Any:
    """The pyarrow schema of a sweep table: the swept parameters, then ``columns`` (by default
    :data:`ROW_COLUMNS`; the wearer sweep's are :func:`exo_pin.sweep.wearer_eval.row_columns`)."""
    import pyarrow as pa

    fields = [pa.field(n, pa.float64()) for n in names]
    for c in columns:
        kind = pa.int64() if c in _INT else pa.string() if c in _STR else pa.float64()
        fields.append(pa.field(c, pa.bool_() if c in _BOOL else kind))
    return pa.schema(fields)


def rows_table(
    rows: list[dict[str, Any]], names: Sequence[str], columns: Sequence[str] = ROW_COLUMNS
) -> Any:
    """The rows as a pyarrow table of :func:`schema` (built where the rows were computed)."""
    import pyarrow as pa

    return pa.Table.from_pylist(rows, schema=schema(names, columns))


def write_table(path: Path, table: Any) -> None:
    """Write a table as parquet, atomically (a reader sees all of the file or none of it)."""
    import pyarrow.parquet as pq

    tmp = path.with_name(f".{path.name}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


ROW_GROUP = 65_536
"""Rows per row group of ``sweep.parquet``, whatever the chunk size (so the file's bytes do not
depend on how the designs were split into tasks)."""


def concat_chunks(
    paths: Sequence[Path], out: Path, names: Sequence[str], columns: Sequence[str] = ROW_COLUMNS
) -> None:
    """Stream the chunk files, in order, into ``out`` (memory bounded by one row group).

    ``out`` is written in place: the caller gives a temporary path and renames it (see
    :meth:`exo_pin.output_folder.OutputFolder.write_with`).
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    sch = schema(names, columns)
    pending: list[Any] = []
    rows = 0
    with pq.ParquetWriter(out, sch) as writer:
        for p in paths:
            pending.append(pq.read_table(p, schema=sch))
            rows += pending[-1].num_rows
            while rows >= ROW_GROUP:
                table = pa.concat_tables(pending)
                writer.write_table(table.slice(0, ROW_GROUP), row_group_size=ROW_GROUP)
                pending, rows = [table.slice(ROW_GROUP)], table.num_rows - ROW_GROUP
        if rows:
            writer.write_table(pa.concat_tables(pending), row_group_size=ROW_GROUP)


def summary_columns(path: Path, names: Sequence[str], columns: Sequence[str] = ROW_COLUMNS) -> Any:
    """The columns of ``sweep.parquet`` the summaries need (see :func:`design_table`)."""
    import pyarrow.parquet as pq

    keep = [*names, *columns]
    return pq.read_table(path, columns=[c for c in keep if c not in _STR] + ["reason"])


def design_table(table: Any, names: Sequence[str]) -> dict[str, np.ndarray]:
    """One entry per design (its first gait's row holds the design-level columns)."""
    cols = table.to_pydict()
    first = np.asarray(cols["gait_index"]) == 0
    out = {c: np.asarray(cols[c])[first] for c in (*names, *ROW_COLUMNS) if c in cols}
    design = np.asarray(cols["design"])
    peak = np.asarray(cols["spring_peak_force_N"], dtype=float)
    use = np.asarray(cols["stroke_use"], dtype=float)
    ids = out["design"]
    order = np.searchsorted(ids, design)
    out["spring_peak_force_max_N"] = np.full(ids.size, np.nan)
    out["stroke_use_max"] = np.full(ids.size, np.nan)
    with np.errstate(invalid="ignore"):
        np.fmax.at(out["spring_peak_force_max_N"], order, peak)
        np.fmax.at(out["stroke_use_max"], order, use)
    return out


def _design(d: dict[str, np.ndarray], i: int, names: Sequence[str]) -> SweepDesign:
    return SweepDesign(
        design=int(d["design"][i]),
        parameters={n: float(d[n][i]) for n in names},
        k_N_per_mm=float(d["k_N_per_mm"][i]),
        F0_N=float(d["F0_N"][i]),
        objective_mean_Nm=float(d["objective_mean_Nm"][i]),
        objective_worst_Nm=float(d["objective_worst_Nm"][i]),
        spring_peak_force_N=float(d["spring_peak_force_max_N"][i]),
        stroke_use_max=float(d["stroke_use_max"][i]),
    )


def best_designs(table: Any, names: Sequence[str], baseline: SweepBaseline | None) -> BestDesigns:
    """The best feasible design by the mean and by the worst case over the gaits
    (``best.json``: :meth:`~exo_pin.sweep.best.BestDesigns.record`)."""
    d = design_table(table, names)
    feasible = d["feasible"].astype(bool)
    by_mean = by_worst = None
    if np.any(feasible):
        idx = np.flatnonzero(feasible)
        by_mean = _design(d, int(idx[np.argmin(d["objective_mean_Nm"][idx])]), names)
        by_worst = _design(d, int(idx[np.argmin(d["objective_worst_Nm"][idx])]), names)
    return BestDesigns(
        objective=GAIT_OBJECTIVE,
        n_designs=int(d["design"].size),
        n_feasible=int(np.sum(feasible)),
        best_by_mean=by_mean,
        best_by_worst=by_worst,
        baseline=baseline,
    )


def plot_pareto(table: Any, names: Sequence[str], path: Path) -> None:
    """Mean objective against the spring's peak force; feasible designs coloured by stroke use,
    the non-dominated ones ringed, the others grey."""
    from ..figures import agg_figure

    d = design_table(table, names)
    ok = d["feasible"].astype(bool)
    fig = agg_figure((7.0, 5.0), layout="constrained")
    ax = fig.add_subplot()
    x, y = d["spring_peak_force_max_N"], d["objective_mean_Nm"]
    bad = ~ok & np.isfinite(y)
    ax.scatter(x[bad], y[bad], c="0.75", s=12, marker="x", label="infeasible (stroke, spring)")
    if np.any(ok):
        sc = ax.scatter(x[ok], y[ok], c=d["stroke_use_max"][ok], cmap="viridis", s=16,
                        vmin=0.0, vmax=1.0, label="feasible")  # fmt: skip
        fig.colorbar(sc, ax=ax, label="stroke use (largest over the gaits, of l6)")
        xs, ys = x[ok], y[ok]
        order = np.lexsort((ys, xs))
        front, best = [], np.inf
        for i in order:
            if ys[i] < best:
                front.append(i)
                best = ys[i]
        ax.plot(xs[front], ys[front], "o", mfc="none", mec="crimson", ms=9, label="Pareto front")
    ax.set_xlabel("spring peak force, largest over the gaits [N]")
    ax.set_ylabel("objective: rms torque, mean over the gaits [N·m]")
    ax.set_title(f"{d['design'].size} designs, {int(np.sum(ok))} feasible")
    ax.legend(loc="best", fontsize=8)
    fig.savefig(path, dpi=110)
