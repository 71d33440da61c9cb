"""Self-checks: numbers every result already has that say whether it can be trusted.

A :class:`Check` compares one measured value with its limit (``value ≤ limit`` or
``value ≥ limit``). Every command prints its checks and records them in its summary; a run
with a failed check exits with :data:`FAILED_CHECKS_EXIT` unless the user accepts it.

The checks here:

- :func:`loop_residual_check`: the largest loop-closure error over the motion [m];
- :func:`spring_energy_check`: the spring's energy stored against returned over a cycle (a
  conservative spring returns what it stores; the mismatch measures the sampling's error);
- :func:`spring_force_check`: the peak spring force against the parameter file's ``F_max_N``;
- :func:`fit_checks`: per joint, the Fourier fit's RMSE and R² against its criterion.

The gait cycle's own checks (closure, one cycle only) are in :mod:`exo_pin.gait.plausibility`.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "FAILED_CHECKS_EXIT",
    "Check",
    "at_least",
    "at_most",
    "checks_record",
    "fit_checks",
    "format_checks",
    "loop_residual_check",
    "spring_energy_check",
    "spring_force_check",
]

FAILED_CHECKS_EXIT = 3
"""Exit status of a command whose result fails one of its self-checks."""

LOOP_RESIDUAL_LIMIT_M = 1e-9
"""Largest admissible loop-closure error [m] (the closure solves to 1e-12 m)."""

SPRING_ENERGY_REL_LIMIT = 0.02
"""Largest admissible ``|stored − returned| / max(stored, returned)`` of the spring."""

SPRING_ENERGY_ABS_J = 1e-3
"""Below this mismatch [J] the spring's balance passes whatever its relative size."""


@dataclass(frozen=True)
class Check:
    """One self-check: ``value`` against ``limit`` (``kind`` ``"max"``: ≤, ``"min"``: ≥).

    Attributes:
        name: what is checked, in words (e.g. ``"loop residual"``).
        value: the measured value.
        limit: the limit it must respect.
        kind: ``"max"`` (value ≤ limit) or ``"min"`` (value ≥ limit).
        unit: the unit of value and limit (``""`` for pure numbers).
        detail: where or what, in words (e.g. ``"knee"``, ``"over 100 samples"``).
        hint: what to do when it fails.
    """

    name: str
    value: float
    limit: float
    kind: str
    unit: str = ""
    detail: str = ""
    hint: str = ""

    @property
    def passed(self) -> bool:
        if not np.isfinite(self.value):
            return False
        return self.value <= self.limit if self.kind == "max" else self.value >= self.limit

    def line(self) -> str:
        """``ok   loop residual 3.1e-13 m ≤ 1e-09 m (over 100 samples)``."""
        rel = "≤" if self.kind == "max" else "≥"
        unit = f" {self.unit}" if self.unit else ""
        detail = f" ({self.detail})" if self.detail else ""
        status = "ok    " if self.passed else "FAILED"
        text = f"{status} {self.name}: {self.value:.4g}{unit} {rel} {self.limit:.4g}{unit}{detail}"
        if not self.passed and self.hint:
            text += f"; {self.hint}"
        return text

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "value": float(self.value),
            "limit": float(self.limit),
            "relation": "<=" if self.kind == "max" else ">=",
            "unit": self.unit,
            "detail": self.detail,
            "passed": bool(self.passed),
        }


def at_most(name: str, value: float, limit: float, unit: str = "", **kw: str) -> Check:
    """A check that ``value ≤ limit``."""
    return Check(name, float(value), float(limit), "max", unit, **kw)


def at_least(name: str, value: float, limit: float, unit: str = "", **kw: str) -> Check:
    """A check that ``value ≥ limit``."""
    return Check(name, float(value), float(limit), "min", unit, **kw)


def format_checks(checks: Iterable[Check]) -> str:
    """The printed block ``self-checks:`` with one line per check."""
    return "\n".join(["self-checks:", *(f"  {c.line()}" for c in checks)])


def checks_record(checks: Iterable[Check]) -> dict[str, Any]:
    """The ``self_checks`` entry of a summary: every check and whether all passed."""
    items = [c.to_dict() for c in checks]
    return {"all_passed": all(c["passed"] for c in items), "checks": items}


def loop_residual_check(worst_m: float, n_configurations: int) -> Check:
    """The largest ``‖loop residual‖∞`` over a motion's configurations [m]."""
    return at_most(
        "loop residual",
        worst_m,
        LOOP_RESIDUAL_LIMIT_M,
        "m",
        detail=f"worst of {n_configurations} configurations",
        hint="the loops did not close: report this with the inputs",
    )


def spring_energy_check(stored_J: float, returned_J: float, n_samples: int) -> Check:
    """Stored against returned spring energy over one cycle, as a relative mismatch."""
    scale = max(abs(stored_J), abs(returned_J))
    return at_most(
        "spring energy stored vs returned",
        abs(stored_J - returned_J),
        max(SPRING_ENERGY_REL_LIMIT * scale, SPRING_ENERGY_ABS_J),
        "J",
        detail=f"stored {stored_J:.4g} J, returned {returned_J:.4g} J over {n_samples} samples; "
        f"limit {SPRING_ENERGY_REL_LIMIT:.0%} of the larger, at least {SPRING_ENERGY_ABS_J:g} J",
        hint="too few samples for this gait: use more samples per cycle",
    )


def spring_force_check(peak_force_N: float, f_max_N: float) -> Check:
    """The peak spring force against the parameter file's ``F_max_N``."""
    return at_most(
        "peak spring force",
        peak_force_N,
        f_max_N,
        "N",
        detail="limit: F_max_N of the parameter file",
        hint="the stiffness or preload is implausible for this spring: check the stiffness "
        "(N/mm) and the preload (N)",
    )


def fit_checks(
    rmse_deg: Sequence[float],
    r2: Sequence[float],
    labels: Sequence[str],
    rmse_target_deg: float,
    r2_min: float,
) -> list[Check]:
    """Per joint, the fit's RMSE ≤ its target and R² ≥ its floor (R² only when ``r2_min > 0``)."""
    hint = (
        "the Fourier series misses this gait: allow a higher order or check the file "
        "is one clean gait cycle"
    )
    out: list[Check] = []
    for label, e, r in zip(labels, rmse_deg, r2, strict=True):
        out.append(at_most(f"fit RMSE {label}", e, rmse_target_deg, "deg", hint=hint))
        if r2_min > 0:
            out.append(at_least(f"fit R² {label}", r, r2_min, hint=hint))
    return out
