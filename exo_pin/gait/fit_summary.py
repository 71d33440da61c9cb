"""What ``exo-pin gait`` records of one gait file, typed: its ``*_fourier.json``.

:func:`summarise_fit` gives, for a trial, its cycle and its Fourier fit, the record
:mod:`exo_pin.gait.fit_record` reads back: the coefficients (:meth:`~.fourier.GaitFit.to_dict`),
the self-checks, the columns read, the assumptions made reading the file, and the cycle.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..selfcheck import Check
    from .cycle import GaitCycle
    from .fourier import GaitFit
    from .trial import GaitTrial

__all__ = ["GaitFitSummary", "summarise_fit"]


@dataclass(frozen=True)
class GaitFitSummary:
    """One gait file fitted (``<stem>_fourier.json``).

    Attributes:
        fit: the Fourier fit of the cycle.
        self_checks: the gait's self-checks
            (:func:`~exo_pin.study.gait_checks.gait_checks`).
        columns: each study angle and the file's column it was read from.
        assumptions: what was assumed reading the file.
        cycle: the cycle the fit spans.
    """

    fit: GaitFit
    self_checks: tuple[Check, ...]
    columns: Mapping[str, str]
    assumptions: tuple[str, ...]
    cycle: GaitCycle

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (the fit's keys first, as :mod:`.fit_record` reads them)."""
        from ..selfcheck import checks_record

        c = self.cycle
        return self.fit.to_dict() | {
            "self_checks": checks_record(self.self_checks),
            "columns": dict(self.columns),
            "assumptions": list(self.assumptions),
            "cycle": {
                "start_s": c.start_s,
                "end_s": c.end_s,
                "period_s": c.period_s,
                "method": c.method,
                "events_s": {k: list(v) for k, v in c.events_s.items()},
            },
        }


def summarise_fit(
    trial: GaitTrial, cycle: GaitCycle, fit: GaitFit, checks: Sequence[Check]
) -> GaitFitSummary:
    """The record of ``fit`` over ``cycle`` of ``trial``, with its self-checks."""
    return GaitFitSummary(fit, tuple(checks), dict(trial.columns), tuple(trial.assumptions), cycle)
