"""What ``exo-pin so`` writes and prints: OpenSim's two ``.sto`` files, a summary and checks.

* ``<name>_StaticOptimization_activation.sto``: every actuator's control (muscle activations,
  reserve controls) in OpenSim's ForceSet order, OpenSim's header name and columns;
* ``<name>_StaticOptimization_force.sto``: the forces in the same order, then the external
  forces as OpenSim's ForceReporter writes them (``<body>_<force>_Fx … _pz … _Tz``);
* ``summary.json``: per actuator the peak and mean |force| and control, the reserves' and
  residuals' share, the frames where the muscles alone were not enough, the self-checks (the
  typed :class:`~exo_pin.muscles.so_summary.SOSummary`'s ``record()``);
* self-checks: the balance ``muscles + actuators = τ`` at every frame (≤ 1e-6 N·m), the KKT
  stationarity of each frame's problem (≤ 1e-8), activations inside their bounds.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from exo_pin.human.storage import format_storage
from exo_pin.muscles.so_run import SORun

from ..numbers import fixed

if TYPE_CHECKING:
    from exo_pin.output_folder import OutputFolder
    from exo_pin.selfcheck import Check

__all__ = [
    "BALANCE_TOL",
    "KKT_TOL",
    "MARK",
    "RESERVE_SHARE",
    "output_names",
    "run_columns",
    "so_checks",
    "summary_table",
    "write_outputs",
]

BALANCE_TOL = 1e-6  # N·m (N): muscles + actuators against the generalized forces
KKT_TOL = 1e-8  # natural residual of the stationarity conditions (control units)
RESERVE_SHARE = 0.05  # a frame "needs reserves" when they carry more than 5 % of |τ|
JSON_NAME = "summary.json"
MARK = "exo-pin so"


def output_names(run: SORun) -> tuple[str, str, str]:
    """The activation and force ``.sto`` names and the summary's."""
    stem = f"{run.setup.name}_StaticOptimization"
    return f"{stem}_activation.sto", f"{stem}_force.sto", JSON_NAME


def run_columns(run: SORun) -> tuple[np.ndarray, np.ndarray]:
    """(controls, forces), (T, len(order)) in OpenSim's order."""
    r = run.result
    names = list(r.muscles) + list(r.actuators)
    u = np.hstack([r.activations, r.controls])
    f = np.hstack([r.muscle_forces, r.actuator_forces])
    idx = [names.index(n) for n in run.order]
    return u[:, idx], f[:, idx]


def so_checks(run: SORun) -> list[Check]:
    """The run's self-checks (see the module docstring)."""
    from exo_pin.selfcheck import at_most

    r = run.result
    total = r.muscle_moments + r.actuator_moments
    bal = np.abs(total - r.moments)[:, r.constrained]
    t, c = np.unravel_index(int(np.argmax(bal)), bal.shape) if bal.size else (0, 0)
    coords = [n for n, k in zip(r.coordinates, r.constrained, strict=True) if k]
    lo = np.array([m.min_control for m in run.muscles.muscles if m.name in r.muscles])
    hi = np.array([m.max_control for m in run.muscles.muscles if m.name in r.muscles])
    out = float(np.max(np.maximum(lo - r.activations, r.activations - hi), initial=0.0))
    return [
        at_most(
            "muscle + actuator moments − inverse dynamics, every frame",
            float(bal.max(initial=0.0)),
            BALANCE_TOL,
            "N·m",
            detail=f"worst at t = {fixed(r.times[t])} s, {coords[c] if coords else '-'}; "
            f"{r.times.size} frames × {len(coords)} coordinates",
            hint="the solver did not meet the balance: report the inputs",
        ),
        at_most(
            "KKT stationarity residual, every frame",
            float(r.stationarity.max(initial=0.0)),
            KKT_TOL,
            detail=f"batched Newton, {r.iterations} iterations, exponent {r.exponent:g}",
            hint="the solver stopped short of the optimum: report the inputs",
        ),
        at_most(
            "activations outside their bounds",
            out,
            1e-12,
            detail=f"{len(r.muscles)} muscles",
            hint="the solver left a bound: report the inputs",
        ),
    ]


def summary_table(run: SORun) -> str:
    """A printed table: per actuator peak force and control, mean control."""
    u, f = run_columns(run)
    muscle = set(run.result.muscles)
    kind = {a.name: a.kind for a in run.actuators}
    coord_of = {a.name: a.coordinate or "" for a in run.actuators}
    coord_type = {c.name: c.motion_type for c in run.hm.coordinates}
    lines = [
        f"{'actuator':<28} {'type':<19} {'peak force':>12} {'peak ctrl':>10} {'mean ctrl':>10}"
    ]
    for j, n in enumerate(run.order):
        what = "muscle" if n in muscle else kind[n]
        unit = "N" if n in muscle or kind[n] == "PointActuator" else "N·m"
        if kind.get(n) == "CoordinateActuator" and coord_type.get(coord_of[n]) == "translational":
            unit = "N"
        lines.append(
            f"{n:<28} {what:<19} {np.abs(f[:, j]).max():>8.4g} {unit:<3} "
            f"{np.abs(u[:, j]).max():>10.4f} {u[:, j].mean():>10.4f}"
        )
    return "\n".join(lines)


def write_outputs(run: SORun, folder: OutputFolder, record: dict[str, Any]) -> list[Path]:
    """Write the two ``.sto`` files and ``summary.json`` through an entered output folder."""
    act_name, force_name, json_name = output_names(run)
    u, f = run_columns(run)
    r = run.result
    ext_labels, ext = run.external
    act = format_storage(
        "Static Optimization",
        run.order,
        r.times,
        u,
        description=f"This file contains static optimization results.\n{MARK}",
    )
    frc = format_storage(
        "ModelForces",
        (*run.order, *ext_labels),
        r.times,
        np.hstack([f, ext]),
        description="This file contains the forces exerted on a model during a simulation.\n"
        f"A force is a generalized force (N or N·m). Units are S.I. units.\n{MARK}",
    )
    return [
        folder.write_text(act_name, act),
        folder.write_text(force_name, frc),
        folder.write_text(json_name, json.dumps(record, indent=2, ensure_ascii=False) + "\n"),
    ]
