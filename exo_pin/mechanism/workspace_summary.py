"""What ``exo-pin workspace`` records, typed: ``workspace.json``, and its self-check.

:func:`workspace_checks` holds the closed-form compression at the sweep's two extremes against
Pinocchio's numeric closure; :class:`WorkspaceSummary` adds the result's scalars
(:meth:`~exo_pin.mechanism.workspace.WorkspaceResult.summary`), the parameter file and the
sweep's time, and its ``record()`` is ``workspace.json``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import ExoPinError
from ..selfcheck import Check, at_most

if TYPE_CHECKING:
    from .workspace import WorkspaceResult

__all__ = ["CLOSURE_TOL_M", "WorkspaceSummary", "workspace_checks"]

CLOSURE_TOL_M = 1e-9
"""Largest admissible difference of the closed-form and the numeric CS compression [m]."""


def workspace_checks(
    result: WorkspaceResult, params_path: str | Path | None = None
) -> tuple[list[Check], str | None]:
    """The closed form against Pinocchio's numeric closure at ``x_min`` and ``x_max`` on the
    leg of ``params_path`` (default the committed one), and why it was skipped (``None``: not
    skipped; no check either when the loop closes nowhere)."""
    from .leg import load_leg
    from .workspace import compression_by_closure

    if not math.isfinite(result.x_min_m):
        return [], None
    mech = load_leg(params_path)
    worst, where = 0.0, result.argmin_deg
    try:
        for theta, x in ((result.argmin_deg, result.x_min_m), (result.argmax_deg, result.x_max_m)):
            diff = abs(compression_by_closure(mech, theta) - x)
            if diff >= worst:
                worst, where = diff, theta
    except ExoPinError as exc:  # the path from the reference pose leaves the workspace
        return [], f"closed form vs Pinocchio closure ({exc})"
    check = at_most(
        "closed form vs Pinocchio closure",
        worst,
        CLOSURE_TOL_M,
        "m",
        detail=f"CS compression at x_min and x_max; worst at (θ1…θ4) = {where} deg",
    )
    return [check], None


@dataclass(frozen=True)
class WorkspaceSummary:
    """Everything ``exo-pin workspace`` reports in numbers (``workspace.json``).

    Attributes:
        result: the sweep.
        params_file: the parameter file, as given.
        sweep_time_s: the sweep's wall time [s] (differs from run to run).
        self_checks: :func:`workspace_checks`.
    """

    result: WorkspaceResult
    params_file: str
    sweep_time_s: float
    self_checks: tuple[Check, ...]

    @staticmethod
    def of(
        result: WorkspaceResult, params_file: str, sweep_time_s: float, checks: Sequence[Check]
    ) -> WorkspaceSummary:
        """The summary of a sweep with its checks."""
        return WorkspaceSummary(result, params_file, sweep_time_s, tuple(checks))

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (``workspace.json``)."""
        from ..selfcheck import checks_record

        return {
            **self.result.summary(),
            "params_file": self.params_file,
            "sweep_time_s": self.sweep_time_s,
            "self_checks": checks_record(self.self_checks),
        }
