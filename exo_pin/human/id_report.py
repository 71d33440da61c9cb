"""What ``exo-pin id`` writes: the ``.sto`` of generalized forces, ``summary.json`` and a figure.

* ``inverse_dynamics.sto``: OpenSim's storage format, OpenSim's column names and order, so an
  OpenSim user can load it next to OpenSim's own result;
* ``summary.json``: per coordinate the peak and rms in N·m (or N) and per kg of body mass, the
  gait events found from the GRF, the model's mass, what was ignored and the inputs;
* ``id_moments.png``: the sagittal hip, knee and ankle moments of both legs against the gait
  cycle (%), with each leg's stance shaded.

Files exo-pin did not write are never replaced unless asked (:func:`check_writable`).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import SetupFileError
from .id_tool import InverseDynamicsResult
from .storage import write_storage

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "SAGITTAL",
    "STO_NAME",
    "check_writable",
    "moments_figure",
    "summary",
    "summary_table",
    "worst_disagreement",
    "write_outputs",
]

STO_NAME = "inverse_dynamics.sto"
JSON_NAME = "summary.json"
PNG_NAME = "id_moments.png"
MARK = "exo-pin id"
#: The sagittal joints drawn, as coordinate stems (``_r`` / ``_l`` appended).
SAGITTAL = (("hip", "hip_flexion"), ("knee", "knee_angle"), ("ankle", "ankle_angle"))
SIDE_COLOURS = {"r": "tab:red", "l": "tab:blue"}


def summary(result: InverseDynamicsResult) -> dict[str, Any]:
    """The JSON-ready summary of a run (see the module docstring)."""
    mass = result.mass_kg
    per = {}
    for i, (name, label, unit) in enumerate(
        zip(result.coordinates, result.labels, result.units, strict=True)
    ):
        peak, rms = float(result.peak[i]), float(result.rms[i])
        per[name] = {
            "column": label,
            "unit": unit,
            "peak": peak,
            "rms": rms,
            "peak_per_kg": peak / mass,
            "rms_per_kg": rms / mass,
            "unit_per_kg": f"{unit}/kg",
        }
    s = result.setup
    return {
        "written_by": MARK,
        "model": {"name": result.model_name, "file": str(s.model_file), "mass_kg": mass},
        "inputs": {
            "setup": str(s.path) if s.path is not None else None,
            "coordinates": str(s.coordinates_file),
            "external_loads": str(s.external_loads_file) if s.external_loads_file else None,
            "lowpass_hz": s.lowpass_hz,
            "cutoff_used_hz": result.cutoff_hz,
            "time_range_s": [float(result.times[0]), float(result.times[-1])],
            "frames": int(result.times.size),
            "forces_to_exclude": list(s.forces_to_exclude),
        },
        "coordinates": per,
        "gait_events": [e.as_dict() for e in result.events],
        "ignored": list(result.ignored),
        "held_at_default": list(result.defaults),
    }


def summary_table(result: InverseDynamicsResult) -> str:
    """A printable table: per column the peak and rms, absolute and per kg."""
    width = max(len(lab) for lab in result.labels)
    lines = [
        f"{'column':<{width}}  {'peak':>10}  {'rms':>10}  {'peak/kg':>8}  {'rms/kg':>8}  unit",
    ]
    for i, (label, unit) in enumerate(zip(result.labels, result.units, strict=True)):
        p, r = result.peak[i], result.rms[i]
        m = result.mass_kg
        lines.append(
            f"{label:<{width}}  {p:10.2f}  {r:10.2f}  {p / m:8.3f}  {r / m:8.3f}  {unit}(/kg)"
        )
    for e in result.events:
        hs = ", ".join(f"{t:.3f}" for t in e.heel_strikes) or "none"
        to = ", ".join(f"{t:.3f}" for t in e.toe_offs) or "none"
        lines.append(f"{e.body}: heel strikes {hs} s; toe offs {to} s")
    lines.append(f"model mass {result.mass_kg:.2f} kg, {result.times.size} frames")
    return "\n".join(lines)


def _figure(figsize: tuple[float, float]) -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _cycle(result: InverseDynamicsResult, side: str) -> tuple[float, float, str]:
    t0, t1 = float(result.times[0]), float(result.times[-1])
    for e in result.events:
        if e.side == side:
            c = e.cycle(t0, t1)
            if c is not None:
                return c[0], c[1], "gait cycle"
    return t0, t1, "time range"


def _x_label(result: InverseDynamicsResult, basis: set[str]) -> str:
    if basis == {"gait cycle"}:
        return "gait cycle [%] (heel strike to heel strike)"
    span = f"{result.times[0]:.2f}–{result.times[-1]:.2f} s"
    if basis == {"time range"}:
        return f"% of {span} (no full gait cycle in the frames)"
    return f"gait cycle, or % of {span} where no full cycle [%]"


def moments_figure(result: InverseDynamicsResult) -> Figure:
    """Sagittal hip, knee and ankle moments of both legs against the gait cycle (%).

    Each leg's cycle runs from one of its heel strikes to the next inside the frames; without
    two heel strikes the whole time range stands for 0–100 %. Stance is shaded per leg.
    """
    fig = _figure((12, 3.8))
    axes = fig.subplots(1, len(SAGITTAL))
    basis = set()
    for ax, (joint, stem) in zip(axes, SAGITTAL, strict=True):
        for side, colour in SIDE_COLOURS.items():
            name = f"{stem}_{side}"
            if name not in result.coordinates:
                continue
            ts, te, what = _cycle(result, side)
            basis.add(what)
            sel = (result.times >= ts) & (result.times <= te)
            pct = (result.times[sel] - ts) / (te - ts) * 100.0
            ax.plot(pct, result.column(name)[sel], color=colour, label=f"{side} leg")
            for e in result.events:
                if e.side != side:
                    continue
                for a, b in e.stance:
                    lo, hi = (a - ts) / (te - ts) * 100, (b - ts) / (te - ts) * 100
                    if hi > 0 and lo < 100:
                        ax.axvspan(max(lo, 0), min(hi, 100), color=colour, alpha=0.1, lw=0)
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_title(f"{joint} ({stem}_r / _l)")
        ax.set_xlim(0, 100)
        ax.set_xlabel(_x_label(result, basis))
        ax.set_ylabel("moment [N·m]")
        ax.legend(loc="best", fontsize=8)
    fig.suptitle(f"inverse dynamics of {result.model_name} (stance shaded)")
    return fig


def written_by_exo_pin(path: Path) -> bool:
    """Whether an existing file carries exo-pin's mark (so it may be replaced)."""
    try:
        head = path.read_bytes()[:8192]
    except OSError:
        return False
    return MARK.encode() in head


def check_writable(paths: Sequence[Path], force: bool = False) -> None:
    """Refuse to replace a file exo-pin did not write, unless ``force``.

    Raises:
        SetupFileError: naming the first such file.
    """
    for p in paths:
        if p.exists() and not force and not written_by_exo_pin(p):
            raise SetupFileError(
                p,
                "output",
                "exists and was not written by exo-pin; it is kept",
                hint="choose another output folder, or allow replacing the file",
                options=("force",),
            )


def output_paths(out_dir: Path) -> tuple[Path, Path, Path]:
    """The ``.sto``, ``summary.json`` and PNG paths inside ``out_dir``."""
    return out_dir / STO_NAME, out_dir / JSON_NAME, out_dir / PNG_NAME


def write_outputs(
    result: InverseDynamicsResult, out_dir: str | Path, *, force: bool = False
) -> tuple[Path, Path, Path]:
    """Write the ``.sto``, the summary and the figure; returns their paths.

    Raises:
        SetupFileError: a target exists, was not written by exo-pin and ``force`` is false.
    """
    out = Path(out_dir)
    paths = output_paths(out)
    check_writable(paths, force)
    out.mkdir(parents=True, exist_ok=True)
    sto, js, png = paths
    write_storage(
        sto,
        "Inverse Dynamics Generalized Forces",
        result.labels,
        result.times,
        result.forces,
        description=f"{MARK}: generalized forces [N·m, N] of {result.model_name}",
    )
    js.write_text(
        json.dumps(summary(result), indent=2, ensure_ascii=False) + "\n", encoding="utf-8"
    )
    fig = moments_figure(result)
    fig.savefig(png, dpi=110, metadata={"Software": MARK})
    return sto, js, png


def worst_disagreement(
    result: InverseDynamicsResult, labels: Sequence[str], reference: np.ndarray
) -> tuple[str, float]:
    """The column whose |difference| to ``reference`` is largest relative to its peak.

    Args:
        result: exo-pin's result.
        labels: the reference's column labels.
        reference: (T, len(labels)) the reference columns at the same frames.

    Returns:
        (label, max |difference| / max |reference|) of the worst column.
    """
    worst = ("", -1.0)
    for j, lab in enumerate(labels):
        ref = reference[:, j]
        rel = float(np.abs(result.column(lab) - ref).max() / max(np.abs(ref).max(), 1e-12))
        if rel > worst[1]:
            worst = (lab, rel)
    return worst
