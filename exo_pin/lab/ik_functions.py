"""The coupling map's functions fast, for inverse kinematics: value, slope and curvature.

OpenSim joints move some axes as functions of a coordinate (a knee's translations are
SimmSplines of its angle). :func:`vector_function` evaluates one over an array with one
``searchsorted`` (SimmSpline::calcValue's pieces, straight lines beyond the end knots),
:func:`scalar_function` over one float; both return ``(f, f', f'')``. :func:`function_key` is
equal for equal splines (a left and a right knee's), so that they are evaluated once.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Callable

import numpy as np

from ..human.osim_functions import Multiplier, OsimFunction, SimmSpline

__all__ = ["Orders", "function_key", "scalar_function", "vector_function"]

Orders = tuple[np.ndarray, np.ndarray, np.ndarray]


def function_key(f: OsimFunction) -> object:
    """Equal for equal splines (and multiples of them), else the function's identity."""
    scale, inner = (f.scale, f.function) if isinstance(f, Multiplier) else (1.0, f)
    if isinstance(inner, SimmSpline):
        return (scale, tuple(inner.x), tuple(inner.y))
    return id(f)


def vector_function(f: OsimFunction) -> Callable[[np.ndarray], Orders]:
    """``x ↦ (f(x), f'(x), f''(x))`` over an array, one ``searchsorted`` for a SimmSpline."""
    scale = 1.0
    if isinstance(f, Multiplier) and isinstance(f.function, SimmSpline):
        scale, f = f.scale, f.function
    if not isinstance(f, SimmSpline):
        g = f

        def generic(x: np.ndarray) -> Orders:
            return g.value(x), g.d1(x), g.d2(x)

        return generic
    xk, yk = np.asarray(f.x, dtype=float), np.asarray(f.y, dtype=float)
    b, c, d = (np.asarray(a, dtype=float) for a in (f.b, f.c, f.d))
    # pieces by searchsorted(xk, x, "right"): 0 the line before the first knot, k the cubic
    # from knot k - 1, len(xk) the line beyond the last (SimmSpline::calcValue)
    zero = np.zeros(1)
    x0 = np.concatenate([xk[:1], xk[:-1], xk[-1:]])
    c0 = np.stack(
        [
            np.concatenate([yk[:1], yk[:-1], yk[-1:]]),
            np.concatenate([b[:1], b[:-1], b[-1:]]),
            np.concatenate([zero, c[:-1], zero]),
            np.concatenate([zero, d[:-1], zero]),
        ]
    )
    c0 = np.ascontiguousarray(c0.T) * scale  # (pieces, 4)
    dc = c0[:, 1:] * [1.0, 2.0, 3.0]  # the derivatives' coefficients
    ddc = c0[:, 2:] * [2.0, 6.0]

    def spline(x: np.ndarray) -> Orders:
        k = np.searchsorted(xk, x, side="right")
        dx = x - x0[k]
        a, e, h = c0[k], dc[k], ddc[k]
        v = a[:, 0] + dx * (a[:, 1] + dx * (a[:, 2] + dx * a[:, 3]))
        return v, e[:, 0] + dx * (e[:, 1] + dx * e[:, 2]), h[:, 0] + dx * h[:, 1]

    return spline


def scalar_function(f: OsimFunction) -> Callable[[float], tuple[float, float, float]]:
    """``x ↦ (f(x), f'(x), f''(x))`` for one float, fast for SimmSpline (and a multiple of
    one)."""
    scale = 1.0
    if isinstance(f, Multiplier) and isinstance(f.function, SimmSpline):
        scale, f = f.scale, f.function
    if not isinstance(f, SimmSpline):
        g = f

        def generic(x: float) -> tuple[float, float, float]:
            a = np.array([x])
            return float(g.value(a)[0]), float(g.d1(a)[0]), float(g.d2(a)[0])

        return generic
    xk, yk = list(f.x), list(f.y)
    b, c, d = (arr.tolist() for arr in (f.b, f.c, f.d))
    n = len(xk)

    def spline(x: float) -> tuple[float, float, float]:
        # SimmSpline::calcValue/calcDerivative: straight lines beyond the end knots
        if x < xk[0]:
            return scale * (yk[0] + (x - xk[0]) * b[0]), scale * b[0], 0.0
        if x > xk[-1]:
            return scale * (yk[-1] + (x - xk[-1]) * b[-1]), scale * b[-1], 0.0
        k = min(max(bisect_right(xk, x) - 1, 0), n - 2)
        dx = x - xk[k]
        v = yk[k] + dx * (b[k] + dx * (c[k] + dx * d[k]))
        d1 = b[k] + dx * (2.0 * c[k] + 3.0 * dx * d[k])
        return scale * v, scale * d1, scale * (2.0 * c[k] + 6.0 * dx * d[k])

    return spline
