"""OpenSim's one-argument ``Function`` types, evaluated exactly as OpenSim 4 evaluates them.

Every function gives its value and its first and second derivative, vectorised over NumPy arrays.
The formulas mirror ``OpenSim/Common/*.cpp`` (SimmSpline's coefficients, its end conditions, its
binary search and its linear extrapolation outside the knots; PiecewiseLinearFunction's slopes).
OpenSim 4 reads a ``NaturalCubicSpline`` element as a ``SimmSpline`` (``Object::renameType`` in
``RegisterTypes_osimCommon.cpp``), so it is the same class here.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from exo_pin.errors import OsimModelError

TINY_NUMBER = 1e-7  # OpenSim/Common/SimmMacros.h
ROUNDOFF_ERROR = 2e-13  # OpenSim/Common/SimmMacros.h
FUNCTION_TYPES = (
    "Constant",
    "LinearFunction",
    "SimmSpline",
    "NaturalCubicSpline",
    "PolynomialFunction",
    "PiecewiseLinearFunction",
    "MultiplierFunction",
)


class OsimFunction(Protocol):
    """A scalar function of one coordinate with two derivatives."""

    def value(self, x: np.ndarray) -> np.ndarray:
        """f(x)."""

    def d1(self, x: np.ndarray) -> np.ndarray:
        """f'(x)."""

    def d2(self, x: np.ndarray) -> np.ndarray:
        """f''(x)."""

    @property
    def is_constant(self) -> bool:
        """True when f does not depend on x (its axis can be collapsed out of the model)."""


@dataclass(frozen=True)
class Constant:
    """OpenSim ``Constant``: f(x) = value."""

    c: float

    def value(self, x: np.ndarray) -> np.ndarray:
        return np.full(np.shape(x), self.c)

    def d1(self, x: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(x))

    def d2(self, x: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(x))

    @property
    def is_constant(self) -> bool:
        return True


@dataclass(frozen=True)
class Polynomial:
    """OpenSim ``PolynomialFunction`` (coefficients from the highest power down).

    ``LinearFunction`` (slope, intercept) is the polynomial of degree 1.
    """

    coefficients: tuple[float, ...]

    def value(self, x: np.ndarray) -> np.ndarray:
        return np.polyval(np.asarray(self.coefficients), np.asarray(x, dtype=float))

    def d1(self, x: np.ndarray) -> np.ndarray:
        return np.polyval(np.polyder(np.asarray(self.coefficients), 1), np.asarray(x, dtype=float))

    def d2(self, x: np.ndarray) -> np.ndarray:
        c = np.asarray(self.coefficients)
        if len(c) < 3:
            return np.zeros(np.shape(x))
        return np.polyval(np.polyder(c, 2), np.asarray(x, dtype=float))

    @property
    def is_constant(self) -> bool:
        return all(c == 0.0 for c in self.coefficients[:-1])

    @property
    def is_identity(self) -> bool:
        """True for f(x) = x (the usual LinearFunction of a free coordinate)."""
        return tuple(self.coefficients) == (1.0, 0.0)


@dataclass(frozen=True)
class Multiplier:
    """OpenSim ``MultiplierFunction``: scale · f(x)."""

    function: OsimFunction
    scale: float

    def value(self, x: np.ndarray) -> np.ndarray:
        return self.scale * self.function.value(x)

    def d1(self, x: np.ndarray) -> np.ndarray:
        return self.scale * self.function.d1(x)

    def d2(self, x: np.ndarray) -> np.ndarray:
        return self.scale * self.function.d2(x)

    @property
    def is_constant(self) -> bool:
        return self.function.is_constant

    def orders(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        f0, f1, f2 = value_d1_d2(self.function, x)
        return self.scale * f0, self.scale * f1, self.scale * f2


def value_d1_d2(fn: OsimFunction, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(f(x), f'(x), f''(x))``, in one segment search for a spline (equal to the three calls)."""
    orders = getattr(fn, "orders", None)
    if orders is not None:
        out: tuple[np.ndarray, np.ndarray, np.ndarray] = orders(x)
        return out
    return fn.value(x), fn.d1(x), fn.d2(x)


def _segment(xk: np.ndarray, x: np.ndarray) -> np.ndarray:
    """OpenSim's binary search: k with xk[k] <= x <= xk[k+1], vectorised, same tie-breaking.

    A value strictly between two knots, or outside them, has one answer (the search's): a
    sorted search gives it. At a knot (two segments hold it) and for a non-finite value the
    search's path decides, so it is run there (:func:`_binary_search`).
    """
    n = len(xk)
    x = np.asarray(x, dtype=float)
    k = np.asarray(np.clip(np.searchsorted(xk, x, side="right") - 1, 0, n - 2))
    doubt = (x == xk[k]) | (x == xk[k + 1]) | ~np.isfinite(x)
    if np.any(doubt):
        k[doubt] = _binary_search(xk, x[doubt])
    return k


def _binary_search(xk: np.ndarray, x: np.ndarray) -> np.ndarray:
    """OpenSim's binary search itself, step by step over all values at once."""
    n = len(xk)
    lo = np.zeros(x.shape, dtype=int)
    hi = np.full(x.shape, n, dtype=int)
    k = (lo + hi) // 2
    active = np.ones(x.shape, dtype=bool)
    for _ in range(2 * n + 2):
        if not active.any():
            break
        k = np.where(active, (lo + hi) // 2, k)
        kk = np.minimum(k, n - 2)
        below = active & (x < xk[k.clip(max=n - 1)])
        above = active & ~below & (x > xk[kk + 1])
        hi = np.where(below, k, hi)
        lo = np.where(above, k, lo)
        active = below | above
    return np.minimum(k, n - 2)


@dataclass(frozen=True)
class SimmSpline:
    """OpenSim ``SimmSpline`` (and ``NaturalCubicSpline``): SIMM's cubic spline.

    The end conditions match the third derivatives to divided differences (not a natural
    spline); outside the knots the spline continues as a straight line with the end slope.
    """

    x: tuple[float, ...]
    y: tuple[float, ...]
    b: np.ndarray = field(init=False, repr=False, compare=False)
    c: np.ndarray = field(init=False, repr=False, compare=False)
    d: np.ndarray = field(init=False, repr=False, compare=False)
    xk: np.ndarray = field(init=False, repr=False, compare=False)
    yk: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        b, c, d = _simm_coefficients(np.asarray(self.x, float), np.asarray(self.y, float))
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "c", c)
        object.__setattr__(self, "d", d)
        object.__setattr__(self, "xk", np.asarray(self.x, float))
        object.__setattr__(self, "yk", np.asarray(self.y, float))

    def _where(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        xk = np.asarray(self.x)
        x = np.asarray(x, dtype=float)
        n = len(xk)
        left = x < xk[0]
        right = x > xk[-1]
        at0 = ~left & ~right & (np.abs(x - xk[0]) <= ROUNDOFF_ERROR)
        at1 = ~left & ~right & ~at0 & (np.abs(x - xk[-1]) <= ROUNDOFF_ERROR)
        k = np.zeros(x.shape, dtype=int) if n < 3 else _segment(xk, x)
        return x, xk, left, right, at0, at1, k, x - xk[k]

    def value(self, x: np.ndarray) -> np.ndarray:
        return self._value(*self._where(x))

    def d1(self, x: np.ndarray) -> np.ndarray:
        return self._d1(*self._where(x))

    def d2(self, x: np.ndarray) -> np.ndarray:
        return self._d2(*self._where(x))

    def _value(self, x, xk, left, right, at0, at1, k, dx) -> np.ndarray:
        y = np.asarray(self.y)
        out = y[k] + dx * (self.b[k] + dx * (self.c[k] + dx * self.d[k]))
        out = np.where(at0, y[0], np.where(at1, y[-1], out))
        out = np.where(left, y[0] + (x - xk[0]) * self.b[0], out)
        return np.where(right, y[-1] + (x - xk[-1]) * self.b[-1], out)

    def _d1(self, x, xk, left, right, at0, at1, k, dx) -> np.ndarray:
        out = self.b[k] + dx * (2.0 * self.c[k] + 3.0 * dx * self.d[k])
        out = np.where(at0 | left, self.b[0], out)
        return np.where(at1 | right, self.b[-1], out)

    def _d2(self, x, xk, left, right, at0, at1, k, dx) -> np.ndarray:
        out = 2.0 * self.c[k] + 6.0 * dx * self.d[k]
        out = np.where(at0, 2.0 * self.c[0], np.where(at1, 2.0 * self.c[-1], out))
        return np.where(left | right, 0.0, out)

    def orders(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(value, d1, d2)`` from one segment search (strictly inside the knots, away from
        the ends, the cubic alone: the same numbers as the general path)."""
        x = np.asarray(x, dtype=float)
        xk = self.xk
        if (
            len(xk) >= 3
            and x.size
            and (x.min() > xk[0] + ROUNDOFF_ERROR and x.max() < xk[-1] - ROUNDOFF_ERROR)
        ):
            k = _segment(xk, x)
            dx = x - xk[k]
            b, c, d = self.b[k], self.c[k], self.d[k]
            return (
                self.yk[k] + dx * (b + dx * (c + dx * d)),
                b + dx * (2.0 * c + 3.0 * dx * d),
                2.0 * c + 6.0 * dx * d,
            )
        w = self._where(x)
        return self._value(*w), self._d1(*w), self._d2(*w)

    @property
    def is_constant(self) -> bool:
        return False


def _simm_coefficients(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """SimmSpline::calcCoefficients, line by line."""
    n = len(x)
    b, c, d = np.zeros(n), np.zeros(n), np.zeros(n)
    if n == 2:
        t = max(TINY_NUMBER, x[1] - x[0])
        b[:] = (y[1] - y[0]) / t
        return b, c, d
    nm1, nm2 = n - 1, n - 2
    d[0] = max(TINY_NUMBER, x[1] - x[0])
    c[1] = (y[1] - y[0]) / d[0]
    for i in range(1, nm1):
        d[i] = max(TINY_NUMBER, x[i + 1] - x[i])
        b[i] = 2.0 * (d[i - 1] + d[i])
        c[i + 1] = (y[i + 1] - y[i]) / d[i]
        c[i] = c[i + 1] - c[i]
    b[0] = -d[0]
    b[nm1] = -d[nm2]
    c[0] = 0.0
    c[nm1] = 0.0
    if n > 3:
        d31 = max(TINY_NUMBER, x[3] - x[1])
        d20 = max(TINY_NUMBER, x[2] - x[0])
        d1 = max(TINY_NUMBER, x[nm1] - x[n - 3])
        d2 = max(TINY_NUMBER, x[nm2] - x[n - 4])
        d30 = max(TINY_NUMBER, x[3] - x[0])
        d3 = max(TINY_NUMBER, x[nm1] - x[n - 4])
        c[0] = c[2] / d31 - c[1] / d20
        c[nm1] = c[nm2] / d1 - c[n - 3] / d2
        c[0] = c[0] * d[0] * d[0] / d30
        c[nm1] = -c[nm1] * d[nm2] * d[nm2] / d3
    for i in range(1, n):
        t = d[i - 1] / b[i - 1]
        b[i] -= t * d[i - 1]
        c[i] -= t * c[i - 1]
    c[nm1] /= b[nm1]
    for j in range(nm1):
        i = nm2 - j
        c[i] = (c[i] - d[i] * c[i + 1]) / b[i]
    b[nm1] = (y[nm1] - y[nm2]) / d[nm2] + d[nm2] * (c[nm2] + 2.0 * c[nm1])
    for i in range(nm1):
        b[i] = (y[i + 1] - y[i]) / d[i] - d[i] * (c[i + 1] + 2.0 * c[i])
        d[i] = (c[i + 1] - c[i]) / d[i]
        c[i] *= 3.0
    c[nm1] *= 3.0
    d[nm1] = d[nm2]
    return b, c, d


@dataclass(frozen=True)
class PiecewiseLinear:
    """OpenSim ``PiecewiseLinearFunction``: straight segments, linear extrapolation, f'' = 0."""

    x: tuple[float, ...]
    y: tuple[float, ...]

    def _slopes(self) -> np.ndarray:
        xk, yk = np.asarray(self.x), np.asarray(self.y)
        if len(xk) == 1:
            return np.zeros(1)
        b = (yk[1:] - yk[:-1]) / np.maximum(TINY_NUMBER, xk[1:] - xk[:-1])
        return np.append(b, b[-1])

    def _k(self, x: np.ndarray) -> np.ndarray:
        xk = np.asarray(self.x)
        k = _segment(xk, x) if len(xk) >= 2 else np.zeros(x.shape, dtype=int)
        k = np.where(x < xk[0], 0, k)
        k = np.where(x > xk[-1], len(xk) - 1, k)
        k = np.where(np.abs(x - xk[0]) <= ROUNDOFF_ERROR, 0, k)
        return np.where(np.abs(x - xk[-1]) <= ROUNDOFF_ERROR, len(xk) - 1, k)

    def value(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        k = self._k(x)
        xk, yk = np.asarray(self.x), np.asarray(self.y)
        return yk[k] + (x - xk[k]) * self._slopes()[k]

    def d1(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        return self._slopes()[self._k(x)]

    def d2(self, x: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(x))

    @property
    def is_constant(self) -> bool:
        return len(set(self.y)) <= 1


def floats(path: Path, el: ET.Element | None, what: str, n: int | None = None) -> list[float]:
    """The numbers of an element's text; OsimModelError naming ``what`` if not numbers."""
    text = "" if el is None or el.text is None else el.text
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        raise OsimModelError(path, what, f"'{text.strip()}' is not a list of numbers") from None
    if n is not None and len(values) != n:
        raise OsimModelError(path, what, f"expected {n} numbers, found '{text.strip()}'")
    if not all(np.isfinite(values)):
        raise OsimModelError(path, what, f"non-finite value in '{text.strip()}'")
    return values


def parse_function(path: Path, el: ET.Element, where: str) -> OsimFunction:
    """An OpenSim Function element (Constant, LinearFunction, SimmSpline, ...) as a callable."""
    tag = el.tag
    what = f"{where}: {tag}"
    if tag == "Constant":
        return Constant(floats(path, el.find("value"), f"{what} <value>", 1)[0])
    if tag == "LinearFunction":
        return Polynomial(tuple(floats(path, el.find("coefficients"), f"{what} <coefficients>", 2)))
    if tag == "PolynomialFunction":
        c = floats(path, el.find("coefficients"), f"{what} <coefficients>")
        if not c:
            raise OsimModelError(path, what, "has no coefficients")
        return Polynomial(tuple(c))
    if tag in ("SimmSpline", "NaturalCubicSpline", "PiecewiseLinearFunction"):
        x = floats(path, el.find("x"), f"{what} <x>")
        y = floats(path, el.find("y"), f"{what} <y>", len(x))
        if len(x) < (1 if tag == "PiecewiseLinearFunction" else 2):
            raise OsimModelError(path, what, f"needs at least 2 points, has {len(x)}")
        if np.any(np.diff(x) <= 0):
            raise OsimModelError(path, what, f"x must increase strictly, got {x}")
        return (
            PiecewiseLinear(tuple(x), tuple(y))
            if tag.startswith("Piece")
            else SimmSpline(tuple(x), tuple(y))
        )
    if tag == "MultiplierFunction":
        holder = el.find("function")
        inner = list(holder) if holder is not None else [c for c in el if c.tag != "scale"]
        if len(inner) != 1:
            raise OsimModelError(path, what, "needs exactly one inner function")
        scale = floats(path, el.find("scale"), f"{what} <scale>", 1)[0]
        return Multiplier(parse_function(path, inner[0], f"{what}"), scale)
    raise OsimModelError(
        path,
        f"{where}: function type {tag}",
        f"unknown function type '{tag}'; supported: {', '.join(FUNCTION_TYPES)}",
    )
