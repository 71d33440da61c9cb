"""Validation helpers shared by the package: each returns the checked value or raises a
:class:`~exo_pin.errors.ParameterError` that names the quantity, its value and what was expected.
"""

from __future__ import annotations

import math

from .errors import ParameterError

__all__ = ["positive"]


def positive(name: str, value: float) -> float:
    """``value`` as a float, if it is a finite number > 0."""
    v = float(value)
    if not math.isfinite(v) or v <= 0:
        raise ParameterError(f"{name} must be a positive number, however it is {value!r}")
    return v
