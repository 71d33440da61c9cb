"""The muscle level of ``exo-pin wearer`` as typed results: ``summary.json``'s ``muscles``.

Per condition: the activation objective, the reserves' peak on the coordinates the muscles
span, and the mean metabolic rate over the work window for each model (Umberger 2010,
Bhargava 2004, the joint-work proxy) with its change against (a) no device and (b) the device
without spring at the same load. :func:`exo_pin.wearer.muscle_report.muscle_summary` builds it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["ConditionLevel", "MetabolicRate", "MuscleSummary", "RateChange"]


@dataclass(frozen=True)
class RateChange:
    """A mean metabolic rate's change against a base condition [W/kg] and in % (``None``: the
    base's rate is 0)."""

    W_per_kg: float
    pct: float | None


@dataclass(frozen=True)
class MetabolicRate:
    """One model's mean metabolic rate over the window [W/kg, W], and its changes against (a)
    and (b) (``None``: the condition is that base, or the base is not run)."""

    W_per_kg: float
    W: float
    change_vs_a: RateChange | None = None
    change_vs_b: RateChange | None = None

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (the changes only where there is a base)."""
        out: dict[str, Any] = {"W_per_kg": self.W_per_kg, "W": self.W}
        for key in ("change_vs_a", "change_vs_b"):
            change = getattr(self, key)
            if change is not None:
                out[key] = dataclasses.asdict(change)
        return out


@dataclass(frozen=True)
class ConditionLevel:
    """One condition judged by the muscles: the activation objective (Σ a² over the frames,
    and per frame), the counted reserves' peak on coordinates a muscle spans [N·m or N], and
    per model (``Umberger2010``, ``Bhargava2004``, ``proxy``) the mean metabolic rate."""

    activation_objective: float
    activation_objective_per_frame: float
    reserve_peak_on_muscle_coordinates: float
    metabolic: Mapping[str, MetabolicRate]

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (same keys as the fields)."""
        return {
            "activation_objective": self.activation_objective,
            "activation_objective_per_frame": self.activation_objective_per_frame,
            "reserve_peak_on_muscle_coordinates": self.reserve_peak_on_muscle_coordinates,
            "metabolic": {m: r.record() for m, r in self.metabolic.items()},
        }


@dataclass(frozen=True)
class MuscleSummary:
    """Everything the muscle level reports in numbers (``summary.json``'s ``muscles``).

    Attributes:
        model: the model file the muscles were read from.
        muscles, actuators: their names; actuator_source: where the actuators come from.
        metabolic_probes: the model's probes or OpenSim's defaults.
        window_s: the work window [s]; body_mass_kg: the wearer's mass.
        proxy_coordinates: the joint-work proxy's coordinates.
        assumptions: the muscle level's assumptions.
        conditions: per condition, its level.
        seconds: the wall time the level took [s] (differs from run to run).
    """

    model: str
    muscles: tuple[str, ...]
    actuators: tuple[str, ...]
    actuator_source: str
    metabolic_probes: str
    window_s: tuple[float, float]
    body_mass_kg: float
    proxy_coordinates: tuple[str, ...]
    assumptions: tuple[str, ...]
    conditions: Mapping[str, ConditionLevel]
    seconds: float

    def record(self) -> dict[str, Any]:
        """The JSON-ready record."""
        return {
            "model": self.model,
            "muscles": list(self.muscles),
            "actuators": list(self.actuators),
            "actuator_source": self.actuator_source,
            "metabolic_probes": self.metabolic_probes,
            "window_s": list(self.window_s),
            "body_mass_kg": self.body_mass_kg,
            "proxy_coordinates": list(self.proxy_coordinates),
            "assumptions": list(self.assumptions),
            "conditions": {c: lv.record() for c, lv in self.conditions.items()},
            "seconds": self.seconds,
        }
