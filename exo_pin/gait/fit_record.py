"""``exo-pin gait``'s own ``*_fourier.json``, read back as a fit ready to be sampled.

The record holds the Fourier coefficients (:meth:`~.fourier.GaitFit.to_dict`) and, as the
``gait`` command writes it, the columns, the assumptions made reading the file and the cycle.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import GaitFileError, ParameterError
from .fourier import FIT_FORMAT, GaitFit

__all__ = ["FitRecord", "is_fit_record", "read_fit_record"]


@dataclass(frozen=True)
class FitRecord:
    """A fit read from a ``*_fourier.json``.

    Attributes:
        fit: the Fourier fit.
        assumptions: what was assumed reading the original gait file, and that the fit was
            read from a record.
        cycle_description: the cycle, in one line.
    """

    fit: GaitFit
    assumptions: tuple[str, ...]
    cycle_description: str


def is_fit_record(path: str | Path) -> bool:
    """Whether ``path`` names a fit record (a ``.json`` file) rather than a gait file."""
    return Path(path).suffix.lower() == ".json"


def _cycle_text(cycle: Any, period_s: float) -> str:
    if not isinstance(cycle, dict):
        return f"period {period_s:.4f} s (from the fit record)"
    return (
        f"{float(cycle.get('start_s', 0.0)):.4f} s → {float(cycle.get('end_s', period_s)):.4f} s, "
        f"period {period_s:.4f} s ({cycle.get('method', 'from the fit record')})"
    )


def read_fit_record(path: str | Path) -> FitRecord:
    """Read a ``*_fourier.json`` written by ``exo-pin gait``.

    Raises:
        GaitFileError: the file is missing, not JSON, not a fit record of this format, or lacks
            a key (the message names the file and the key).
    """
    path = Path(path)
    try:
        record = json.loads(path.read_text())
    except FileNotFoundError:
        raise GaitFileError(f"{path}: fit record not found") from None
    except json.JSONDecodeError as exc:
        raise GaitFileError(f"{path}: line {exc.lineno}: not valid JSON: {exc.msg}") from None
    if not isinstance(record, dict) or record.get("format") != FIT_FORMAT:
        found = record.get("format") if isinstance(record, dict) else type(record).__name__
        raise GaitFileError(
            f"{path}: not an {FIT_FORMAT!r} record (format {found!r}); expected the "
            "*_fourier.json that exo-pin gait writes"
        )
    try:
        fit = GaitFit.from_dict(record)
    except KeyError as exc:
        raise GaitFileError(f"{path}: the fit record lacks the key {exc.args[0]!r}") from None
    except (TypeError, ValueError, ParameterError) as exc:
        raise GaitFileError(f"{path}: the fit record is malformed: {exc}") from None
    assumptions = tuple(str(a) for a in record.get("assumptions", ()))
    assumptions += (f"the gait is the Fourier fit read from {path.name} (not refitted)",)
    return FitRecord(fit, assumptions, _cycle_text(record.get("cycle"), fit.period_s))
