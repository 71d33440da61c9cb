"""Validation helpers shared by the package: each returns the checked value or raises a
:class:`~exo_pin.errors.ParameterError` that names the quantity, its value and what was expected.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import ParameterError

__all__ = ["finite_number", "positive"]


def finite_number(name: str, value: object) -> float:
    """``value`` as a float, if it is a finite real number (not a bool, not a string)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ParameterError(f"{name} must be a number, however it is {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise ParameterError(f"{name} must be finite, however it is {value!r}")
    return number


def positive(name: str, value: object) -> float:
    """``value`` as a float, if it is a finite number > 0."""
    try:
        number = finite_number(name, value)
    except ParameterError:
        number = math.nan
    if not number > 0:
        raise ParameterError(f"{name} must be a positive number, however it is {value!r}")
    return number
