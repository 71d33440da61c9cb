"""The summary of a wearer study as typed results, and its ``summary.json`` record.

:func:`summarise_wearer` computes, from a :class:`~exo_pin.wearer.study.WearerStudy` on a
:class:`~exo_pin.wearer.trial.WearerTrial`, everything ``exo-pin wearer`` reports: the moments
per coordinate and condition, the study's checks, the straps' wrenches (cuffs), the muscle level
when asked, each device leg's lengths and CS range, and the self-checks.
:meth:`WearerSummary.record` gives ``summary.json`` (the command writes exactly that).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from .cuff_report import (
    CuffChecks,
    cuff_self_checks,
    cuff_summary,
    study_cuff_checks,
    study_cuffs,
)
from .cuffs import CUFF_ASSUMPTIONS
from .report import MomentsSummary, summary
from .study_checks import StudyChecks, study_checks, wearer_checks

if TYPE_CHECKING:
    from ..dynamics.spring import SpringLaw
    from ..human.gait_events import FootEvents
    from ..human.id_setup import IDSetup
    from ..selfcheck import Check
    from .clutch import ClutchWindow
    from .cuffs import CuffLoads
    from .fit import CSFit
    from .muscle_judge import WearerMuscles
    from .muscle_report import MuscleLevel
    from .parts import BudgetRow, DeviceParts
    from .study import WearerStudy
    from .trial import WearerTrial

__all__ = ["DeviceLeg", "WearerSummary", "device_legs", "summarise_wearer"]

TOOL = "exo-pin wearer"


@dataclass(frozen=True)
class DeviceLeg:
    """One device leg on the wearer: the lengths used [mm] (and the wearer's, their misfit),
    the CS's reference length and range [mm], the frames outside its stroke, the end stops' and
    the spring's force range [N] (``stop_force_range_N`` ``None``: no end stops)."""

    lengths_used_mm: Mapping[str, float]
    wearer_lengths_mm: Mapping[str, float]
    misfit_mm: Mapping[str, float]
    L_ref_mm: float
    L_range_mm: tuple[float, float]
    out_of_stroke_fraction: float
    stop_force_range_N: tuple[float, float] | None
    spring_force_range_N: tuple[float, float]

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (same keys as the fields; ranges as lists)."""
        stop = self.stop_force_range_N
        return {
            "lengths_used_mm": dict(self.lengths_used_mm),
            "wearer_lengths_mm": dict(self.wearer_lengths_mm),
            "misfit_mm": dict(self.misfit_mm),
            "L_ref_mm": self.L_ref_mm,
            "L_range_mm": list(self.L_range_mm),
            "out_of_stroke_fraction": self.out_of_stroke_fraction,
            "stop_force_range_N": None if stop is None else list(stop),
            "spring_force_range_N": list(self.spring_force_range_N),
        }


def device_legs(study: WearerStudy) -> dict[str, DeviceLeg]:
    """Per device leg: the lengths used, their misfit, the CS's range and its force's."""
    exo = study.exo
    legs: dict[str, DeviceLeg] = {}
    for s, leg in exo.model.legs.items():
        L = exo.motion.cs_length_m[s]
        lo, hi = leg.lengths["l7"], leg.lengths["l6"] + leg.lengths["l7"]
        outside = (L < lo) | (L > hi)
        stops = exo.moments.stop_force_N
        springs = exo.moments.spring_force_N[s]
        legs[s] = DeviceLeg(
            lengths_used_mm={k: 1000 * v for k, v in leg.lengths_m.items()},
            wearer_lengths_mm={k: 1000 * v for k, v in leg.wearer_lengths_m.items()},
            misfit_mm={k: 1000 * v for k, v in leg.misfit_m.items()},
            L_ref_mm=1000 * leg.L_ref_m,
            L_range_mm=(1000 * float(L.min()), 1000 * float(L.max())),
            out_of_stroke_fraction=float(outside.mean()),
            stop_force_range_N=None
            if s not in stops
            else (float(stops[s].min()), float(stops[s].max())),
            spring_force_range_N=(float(springs.min()), float(springs.max())),
        )
    return legs


@dataclass(frozen=True)
class WearerSummary:
    """Everything ``exo-pin wearer`` reports in numbers (``summary.json``).

    Attributes:
        model, motion, external_loads: the files the trial was read from.
        model_mass_kg, device_mass_kg: the wearer's and the device's mass [kg].
        device_file, masses: the device file (``"<default>"``: the shipped one) and whether the
            masses are the study's or the parts'.
        mass_budget: the device's parts and their masses.
        cs_fit: the CS fitted to the motion (``None``: not fitted).
        load_kg: the carried load [kg].
        mount: the mount file (``"<default>"``: the shipped one).
        params_file: the parameter file.
        spring: the spring of the spring conditions; clutch: its window (``None``: always
            engaged).
        legs: per device leg, its lengths and CS range.
        assumptions: the study's and the cuffs'.
        cuffs, cuff_checks: the straps' wrenches per condition and their checks' numbers.
        muscles: the muscle level (``None``: not asked, or the model has no muscles).
        checks: the study's checks' numbers.
        self_checks: every self-check of the run.
        events: per foot, the gait events.
        moments: per coordinate and condition, peak, rms, work and rms change
            (:func:`~exo_pin.wearer.report.summary`).
    """

    model: str
    motion: str
    external_loads: str
    model_mass_kg: float
    device_mass_kg: float
    device_file: str
    masses: str
    mass_budget: tuple[BudgetRow, ...]
    cs_fit: CSFit | None
    load_kg: float
    mount: str
    params_file: str
    spring: SpringLaw
    clutch: ClutchWindow | None
    legs: Mapping[str, DeviceLeg]
    assumptions: tuple[str, ...]
    cuffs: dict[str, CuffLoads]
    cuff_checks: CuffChecks
    muscles: MuscleLevel | None
    checks: StudyChecks
    self_checks: tuple[Check, ...]
    events: tuple[FootEvents, ...]
    moments: MomentsSummary

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (``summary.json``)."""
        from ..selfcheck import checks_record

        sp, cl = self.spring, self.clutch
        return {
            "tool": TOOL,
            "model": self.model,
            "motion": self.motion,
            "external_loads": self.external_loads,
            "model_mass_kg": self.model_mass_kg,
            "device_mass_kg": self.device_mass_kg,
            "device_file": self.device_file,
            "masses": self.masses,
            "mass_budget": [r.record() for r in self.mass_budget],
            "cs_fit": None if self.cs_fit is None else self.cs_fit.record(),
            "load_kg": self.load_kg,
            "mount": self.mount,
            "params_file": self.params_file,
            "spring": {
                "k_N_per_mm": sp.k_N_per_mm,
                "F0_N": sp.F0_N,
                "compression_only": sp.compression_only,
                "clutch": None
                if cl is None
                else {"engage_pct": cl.engage_pct, "release_pct": cl.release_pct},
            },
            "sides": {s: leg.record() for s, leg in self.legs.items()},
            "assumptions": list(self.assumptions),
            "cuffs": cuff_summary(self.cuffs, self.cuff_checks).record(),
            "muscles": None if self.muscles is None else self.muscles.summary.record(),
            "checks": self.checks.record(),
            "self_checks": checks_record(self.self_checks),
            "events": [e.as_dict() for e in self.events],
            **self.moments.record(),
        }


def summarise_wearer(
    study: WearerStudy,
    trial: WearerTrial,
    setup: IDSetup,
    *,
    params_file: str,
    mount_file: str,
    parts: DeviceParts,
    fit: CSFit | None = None,
    muscles: WearerMuscles | None = None,
    progress: Callable[[str], None] = lambda _msg: None,
) -> WearerSummary:
    """The summary of a wearer study: its checks, the cuffs' wrenches and checks, the muscle
    level when ``muscles`` (the model's, :func:`~exo_pin.wearer.muscle_report.read_wearer_muscles`)
    are given, and every self-check.

    Args:
        study: the study on ``trial``.
        trial: the motion and ground loads (its unassisted ID gives the gait events).
        setup: the ID setup the trial was read from (its files are recorded).
        params_file: the device's parameter file, as recorded.
        parts: what the device is made of.
        fit: the CS fitted to the motion (``None``: the parameter file's).
        mount_file: the mount file, as recorded.
        muscles: the wearer's muscles (``None``: no muscle level).
        progress: called with a line per stage.
    """
    hm = trial.human
    events = trial.id_result.events
    moments = summary(study, events, hm.total_mass)
    chk = study_checks(study)
    self_checks = wearer_checks(chk, len(study.time_s) * len(study.conditions))
    progress("      the straps' wrenches on the wearer (cuffs) and their checks")
    cuffs = study_cuffs(study)
    cuff_chk = study_cuff_checks(study, cuffs)
    self_checks += cuff_self_checks(cuff_chk.balance, cuff_chk.massless, cuff_chk.moments)
    level = None
    if muscles is not None:
        from .muscle_report import muscle_level

        level = muscle_level(study, events, muscles, progress)
        self_checks += level.checks
    device = study.conditions["exo_nospring"].model
    return WearerSummary(
        model=str(setup.model_file),
        motion=str(setup.coordinates_file),
        external_loads=str(setup.external_loads_file),
        model_mass_kg=hm.total_mass,
        device_mass_kg=device.device_mass_kg,
        device_file=parts.path,
        masses="study" if parts.study else "parts",
        mass_budget=tuple(device.budget),
        cs_fit=fit,
        load_kg=study.load_kg,
        mount=mount_file,
        params_file=params_file,
        spring=study.spring,
        clutch=study.clutch,
        legs=device_legs(study),
        assumptions=(*study.assumptions, *CUFF_ASSUMPTIONS),
        cuffs=cuffs,
        cuff_checks=cuff_chk,
        muscles=level,
        checks=chk,
        self_checks=tuple(self_checks),
        events=tuple(events),
        moments=moments,
    )
