"""A sweep's best designs as typed results: ``best.json``.

:func:`exo_pin.sweep.outputs.best_designs` finds them in the sweep's table; a sweep on the
wearer adds its cases (:class:`WearerCases`) and, with a muscle objective, the designs ranked by
the muscles with the best one's self-checks (:class:`MuscleRanking`). :meth:`BestDesigns.record`
is ``best.json`` (the sweep writes exactly that, and returns it in
:attr:`~exo_pin.sweep.run.SweepResult.best`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..selfcheck import Check

__all__ = [
    "GAIT_OBJECTIVE",
    "BestDesigns",
    "MuscleRanking",
    "RankedDesign",
    "SweepBaseline",
    "SweepDesign",
    "WearerCases",
]

GAIT_OBJECTIVE = "rms: sqrt(mean over samples of the sum over joints of tau_i^2) [N·m]"
"""The objective of a sweep on gaits, in words."""


@dataclass(frozen=True)
class SweepDesign:
    """One design: its index and swept parameters, its spring (``k`` [N/mm], ``F0`` [N]), its
    objective's mean and worst over the cases [N·m], its spring's largest peak force [N] and
    its largest stroke use (of ``l6``)."""

    design: int
    parameters: Mapping[str, float]
    k_N_per_mm: float
    F0_N: float
    objective_mean_Nm: float
    objective_worst_Nm: float
    spring_peak_force_N: float
    stroke_use_max: float

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (same keys as the fields)."""
        return {
            "design": self.design,
            "parameters": dict(self.parameters),
            "k_N_per_mm": self.k_N_per_mm,
            "F0_N": self.F0_N,
            "objective_mean_Nm": self.objective_mean_Nm,
            "objective_worst_Nm": self.objective_worst_Nm,
            "spring_peak_force_N": self.spring_peak_force_N,
            "stroke_use_max": self.stroke_use_max,
        }


@dataclass(frozen=True)
class SweepBaseline:
    """The study's own geometry evaluated like every design: whether it is feasible (and why
    not), its spring and objective; with a muscle objective, the muscle measures' mean and
    worst (``measures``, by column)."""

    parameters: Mapping[str, float]
    feasible: bool
    reason: str
    k_N_per_mm: float
    F0_N: float
    objective_mean_Nm: float
    objective_worst_Nm: float
    measures: Mapping[str, float] = field(default_factory=dict)

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (the measures after the objective, by column)."""
        return {
            "parameters": dict(self.parameters),
            "feasible": self.feasible,
            "reason": self.reason,
            "k_N_per_mm": self.k_N_per_mm,
            "F0_N": self.F0_N,
            "objective_mean_Nm": self.objective_mean_Nm,
            "objective_worst_Nm": self.objective_worst_Nm,
            **self.measures,
        }


@dataclass(frozen=True)
class RankedDesign:
    """One design ranked by a muscle measure: its index, parameters, spring, rms mean [N·m],
    and the muscle measures' design-level columns (``measures``, by column)."""

    design: int
    parameters: Mapping[str, float]
    k_N_per_mm: float
    F0_N: float
    objective_mean_Nm: float
    measures: Mapping[str, float]

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (the measures after the rms, by column)."""
        return {
            "design": self.design,
            "parameters": dict(self.parameters),
            "k_N_per_mm": self.k_N_per_mm,
            "F0_N": self.F0_N,
            "objective_mean_Nm": self.objective_mean_Nm,
            **self.measures,
        }


@dataclass(frozen=True)
class MuscleRanking:
    """The designs ranked by a muscle measure (``best.json``'s ``muscles``).

    Attributes:
        objective: ``activation`` or ``metabolic``; measure, definition, unit: its column,
            words and unit; ranked_by: the column ranked, in words.
        n_feasible: the feasible designs with a finite measure.
        best_by_mean, best_by_worst: the best by the mean and by the worst case (``None``:
            none feasible).
        ranking: the first designs in order.
        self_checks: the best design's checks (evaluated afresh, against the sweep's rows).
    """

    objective: str
    measure: str
    definition: str
    unit: str
    ranked_by: str
    n_feasible: int
    best_by_mean: RankedDesign | None
    best_by_worst: RankedDesign | None
    ranking: tuple[RankedDesign, ...]
    self_checks: tuple[Check, ...] = ()

    def record(self) -> dict[str, Any]:
        """The JSON-ready record."""
        from ..selfcheck import checks_record

        by_mean, by_worst = self.best_by_mean, self.best_by_worst
        return {
            "objective": self.objective,
            "measure": self.measure,
            "definition": self.definition,
            "unit": self.unit,
            "ranked_by": self.ranked_by,
            "n_feasible": self.n_feasible,
            "best_by_mean": None if by_mean is None else by_mean.record(),
            "best_by_worst": None if by_worst is None else by_worst.record(),
            "ranking": [r.record() for r in self.ranking],
            "self_checks": checks_record(self.self_checks),
        }


@dataclass(frozen=True)
class WearerCases:
    """What a sweep on the wearer ran each design on: the coordinates of its rms, the loads
    [kg], the trials, and whether the spring is compression-only."""

    coordinates: tuple[str, ...]
    loads_kg: tuple[float, ...]
    trials: tuple[str, ...]
    compression_only: bool

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (``model: wearer`` first)."""
        return {
            "model": "wearer",
            "coordinates": list(self.coordinates),
            "loads_kg": list(self.loads_kg),
            "trials": list(self.trials),
            "compression_only": self.compression_only,
        }


@dataclass(frozen=True)
class BestDesigns:
    """A sweep's best feasible designs (``best.json``).

    Attributes:
        objective: the objective, in words.
        n_designs, n_feasible: the designs swept, and the feasible ones.
        best_by_mean, best_by_worst: the best by the objective's mean and by its worst case
            over the cases (``None``: none feasible).
        baseline: the study's geometry (``None``: not evaluated).
        wearer: on the wearer, its cases (``None``: on gaits).
        muscles: with a muscle objective, the designs ranked by the muscles.
    """

    objective: str
    n_designs: int
    n_feasible: int
    best_by_mean: SweepDesign | None
    best_by_worst: SweepDesign | None
    baseline: SweepBaseline | None
    wearer: WearerCases | None = None
    muscles: MuscleRanking | None = None

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (``best.json``)."""
        by_mean, by_worst, base = self.best_by_mean, self.best_by_worst, self.baseline
        out: dict[str, Any] = {
            "objective": self.objective,
            "n_designs": self.n_designs,
            "n_feasible": self.n_feasible,
            "best_by_mean": None if by_mean is None else by_mean.record(),
            "best_by_worst": None if by_worst is None else by_worst.record(),
            "baseline": None if base is None else base.record(),
        }
        if self.wearer is not None:
            out |= self.wearer.record()
        if self.muscles is not None:
            out["muscles"] = self.muscles.record()
        return out
