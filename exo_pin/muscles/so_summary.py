"""The summary of ``exo-pin so`` as typed results, and its ``summary.json`` record.

:func:`summarise_so` computes it from an :class:`~exo_pin.muscles.so_run.SORun` (and the run's
self-checks, :func:`~exo_pin.muscles.so_report.so_checks`): per actuator its peak and mean
|force| and control, per coordinate the reserves' and residuals' share, the frames where the
muscles alone were not enough. :meth:`SOSummary.record` is ``summary.json`` (the command writes
exactly that).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .so_report import MARK, RESERVE_SHARE, run_columns

if TYPE_CHECKING:
    from ..selfcheck import Check
    from .so_run import SORun

__all__ = [
    "ActuatorUse",
    "CoordinateShare",
    "SOSummary",
    "WeakFrame",
    "summarise_so",
]


@dataclass(frozen=True)
class ActuatorUse:
    """One actuator (a muscle or another actuator) over the frames: its peak and mean |force|
    [N or N·m] and its peak |control| and mean control."""

    kind: str
    peak_force: float
    mean_abs_force: float
    peak_control: float
    mean_control: float


@dataclass(frozen=True)
class CoordinateShare:
    """One constrained coordinate: its peak generalized force, the reserves' and residuals'
    peak and mean [N·m or N], and whether a muscle crosses it."""

    peak_generalized_force: float
    peak_reserve: float
    mean_reserve: float
    peak_residual: float
    mean_residual: float
    crossed_by_muscles: bool


@dataclass(frozen=True)
class WeakFrame:
    """A frame and coordinate where the reserves carried more than their share."""

    time_s: float
    coordinate: str
    reserve: float


@dataclass(frozen=True)
class SOSummary:
    """Everything ``exo-pin so`` reports in numbers (``summary.json``).

    Attributes:
        model, motion, external_loads, force_set_files, setup: the files read (``setup``
            ``None``: from the options).
        frames, time_range_s: the frames solved.
        activation_exponent, use_muscle_physiology, objective_sum: the problem and its optimum.
        actuators: per actuator (OpenSim's order), its use.
        coordinates: per constrained coordinate, the reserves' and residuals' share.
        weak_frames: where the muscles were not enough, by time.
        self_checks: the run's self-checks (``None``: not recorded).
    """

    model: str
    motion: str
    external_loads: str | None
    force_set_files: tuple[str, ...]
    setup: str | None
    frames: int
    time_range_s: tuple[float, float]
    activation_exponent: float
    use_muscle_physiology: bool
    objective_sum: float
    actuators: Mapping[str, ActuatorUse]
    coordinates: Mapping[str, CoordinateShare]
    weak_frames: tuple[WeakFrame, ...]
    self_checks: tuple[Check, ...] | None = None

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (``summary.json``)."""
        out: dict[str, Any] = {
            "tool": MARK,
            "model": self.model,
            "motion": self.motion,
            "external_loads": self.external_loads,
            "force_set_files": list(self.force_set_files),
            "setup": self.setup,
            "frames": self.frames,
            "time_range_s": list(self.time_range_s),
            "activation_exponent": self.activation_exponent,
            "use_muscle_physiology": self.use_muscle_physiology,
            "objective_sum": self.objective_sum,
            "actuators": {n: dataclasses.asdict(a) for n, a in self.actuators.items()},
            "coordinates": {c: dataclasses.asdict(s) for c, s in self.coordinates.items()},
            "frames_where_muscles_were_not_enough": {
                "rule": f"the reserves (CoordinateActuators) carry > {RESERVE_SHARE:.0%} (and "
                "> 1 N·m) of the generalized force of a coordinate the muscles cross",
                "count": len(self.weak_frames),
                "frames": [dataclasses.asdict(w) for w in self.weak_frames],
            },
        }
        if self.self_checks is not None:
            from ..selfcheck import checks_record

            out["self_checks"] = checks_record(self.self_checks)
        return out


def summarise_so(run: SORun, checks: Sequence[Check] | None = None) -> SOSummary:
    """The summary of a run, with its self-checks when given."""
    r = run.result
    u, f = run_columns(run)
    muscle = set(r.muscles)
    per = {
        n: ActuatorUse(
            kind="muscle" if n in muscle else "actuator",
            peak_force=float(np.abs(f[:, j]).max()),
            mean_abs_force=float(np.abs(f[:, j]).mean()),
            peak_control=float(np.abs(u[:, j]).max()),
            mean_control=float(u[:, j].mean()),
        )
        for j, n in enumerate(run.order)
    }
    kind = {a.name: a.kind for a in run.actuators}
    is_res = np.array([kind[n] == "CoordinateActuator" for n in r.actuators], dtype=bool)
    part = np.einsum("tnk,tk->tnk", r.actuator_gains, r.controls)
    reserve = np.abs(part[:, :, is_res].sum(axis=2))
    residual = np.abs(part[:, :, ~is_res].sum(axis=2))
    need = np.abs(r.moments)
    coords: dict[str, CoordinateShare] = {}
    weak: list[WeakFrame] = []
    spanned = np.any(r.moment_arms != 0, axis=(0, 2))
    for i, c in enumerate(r.coordinates):
        if not r.constrained[i]:
            continue
        coords[c] = CoordinateShare(
            peak_generalized_force=float(need[:, i].max()),
            peak_reserve=float(reserve[:, i].max()),
            mean_reserve=float(reserve[:, i].mean()),
            peak_residual=float(residual[:, i].max()),
            mean_residual=float(residual[:, i].mean()),
            crossed_by_muscles=bool(spanned[i]),
        )
        if not spanned[i]:
            continue
        share = reserve[:, i] / np.maximum(need[:, i], 1e-9)
        for t in np.flatnonzero((share > RESERVE_SHARE) & (reserve[:, i] > 1.0)):
            weak.append(WeakFrame(float(r.times[t]), c, float(reserve[t, i])))
    weak.sort(key=lambda w: (w.time_s, w.coordinate))
    s = run.setup
    return SOSummary(
        model=str(s.model_file),
        motion=str(s.coordinates_file),
        external_loads=None if s.external_loads_file is None else str(s.external_loads_file),
        force_set_files=tuple(str(p) for p in s.force_set_files),
        setup=None if s.path is None else str(s.path),
        frames=int(r.times.size),
        time_range_s=(float(r.times[0]), float(r.times[-1])),
        activation_exponent=r.exponent,
        use_muscle_physiology=r.physiology,
        objective_sum=float(r.objective.sum()),
        actuators=per,
        coordinates=coords,
        weak_frames=tuple(weak),
        self_checks=None if checks is None else tuple(checks),
    )
