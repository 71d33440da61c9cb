"""The summary of ``exo-pin pipeline``'s wearer stage as typed results: its ``summary.json``.

The stage runs the wearer study twice, with the parameter file's spring and with the best
spring for walking; :func:`summarise_pipeline_wearer` gives the first's moments per coordinate
and condition, the best spring, the device's mass and budget, the CS fit and the study's
self-checks, and :meth:`PipelineWearerSummary.record` is ``DIR/wearer/summary.json``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from .report import MomentsSummary, summary
from .study_checks import study_checks, wearer_checks

if TYPE_CHECKING:
    from ..dynamics.spring import SpringLaw
    from ..selfcheck import Check
    from .fit import CSFit
    from .parts import BudgetRow
    from .study import WearerStudy
    from .trial import WearerTrial

__all__ = ["PIPELINE_TOOL", "PipelineWearerSummary", "summarise_pipeline_wearer"]

PIPELINE_TOOL = "exo-pin pipeline (wearer)"


@dataclass(frozen=True)
class PipelineWearerSummary:
    """What the pipeline's wearer stage reports in numbers (``summary.json``).

    Attributes:
        moments: per coordinate and condition, with the parameter file's spring.
        best_spring: the best spring for walking (``optimise --wearer``'s exact optimum).
        device_mass_kg, mass_budget: the device's mass [kg] and its parts.
        cs_fit: the CS fitted to the motion (``None``: the parameter file's).
        self_checks: the study's checks against their limits.
    """

    moments: MomentsSummary
    best_spring: SpringLaw
    device_mass_kg: float
    mass_budget: tuple[BudgetRow, ...]
    cs_fit: CSFit | None
    self_checks: tuple[Check, ...]

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (``DIR/wearer/summary.json``)."""
        from ..selfcheck import checks_record

        return {
            "tool": PIPELINE_TOOL,
            **self.moments.record(),
            "best_spring": {
                "k_N_per_mm": self.best_spring.k_N_per_mm,
                "F0_N": self.best_spring.F0_N,
            },
            "device_mass_kg": self.device_mass_kg,
            "mass_budget": [r.record() for r in self.mass_budget],
            "cs_fit": None if self.cs_fit is None else self.cs_fit.record(),
            "self_checks": checks_record(self.self_checks),
        }


def summarise_pipeline_wearer(
    study: WearerStudy, best: WearerStudy, trial: WearerTrial, fit: CSFit | None = None
) -> PipelineWearerSummary:
    """The stage's summary: ``study`` (the parameter file's spring) on ``trial``, and ``best``
    (the same study with the best spring for walking)."""
    device = study.conditions["exo_nospring"].model
    return PipelineWearerSummary(
        moments=summary(study, trial.id_result.events, trial.human.total_mass),
        best_spring=best.spring,
        device_mass_kg=device.device_mass_kg,
        mass_budget=tuple(device.budget),
        cs_fit=fit,
        self_checks=tuple(
            wearer_checks(study_checks(study), len(study.time_s) * len(study.conditions))
        ),
    )
