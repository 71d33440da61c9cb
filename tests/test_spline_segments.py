"""The spline segment search: ``searchsorted`` off the knots, OpenSim's binary search on them.

OpenSim finds a spline's segment by a binary search; an ``x`` on an interior knot lies in two
segments and the search decides which. The vectorised search must give the same segment as the
binary search for every ``x`` in the knots' range (the values beyond it are extrapolated from the
ends and do not use the segment).
"""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.human.osim_functions import SimmSpline, _binary_search, _segment


@pytest.mark.parametrize("n", [3, 4, 5, 8, 17])
def test_segment_equals_the_binary_search(n: int) -> None:
    rng = np.random.default_rng(n)
    xk = np.sort(rng.uniform(-2.0, 2.0, n))
    x = np.concatenate([rng.uniform(xk[0], xk[-1], 3000), xk, np.repeat(xk, 2)])
    k = _segment(xk, x)
    np.testing.assert_array_equal(k, _binary_search(xk, x))
    assert np.all((xk[k] <= x) & (x <= xk[k + 1]))  # the defining property


def test_spline_values_at_and_between_the_knots_are_unchanged() -> None:
    """The spline through its own knots, and between them, as the binary search gives it."""
    xk = (-2.0944, -1.74533, -1.39626, -1.0472, -0.698132, -0.349066, -0.174533, 0.197344)
    yk = (-0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031, -0.005227)
    s = SimmSpline(xk, yk)
    np.testing.assert_allclose(s.value(np.array(xk)), yk, rtol=0, atol=1e-15)
    x = np.linspace(xk[0], xk[-1], 501)
    k = _binary_search(np.asarray(xk), x)
    dx = x - np.asarray(xk)[k]
    ref = np.asarray(yk)[k] + dx * (s.b[k] + dx * (s.c[k] + dx * s.d[k]))
    np.testing.assert_array_equal(s.value(x)[1:-1], ref[1:-1])


def test_orders_inside_equal_the_general_path() -> None:
    """Strictly inside the knots ``orders`` takes the cubic alone: the same numbers, to the bit,
    as value, d1 and d2 by the general path (which handles the ends and beyond)."""
    xk = (-2.0944, -1.74533, -1.39626, -1.0472, -0.698132, -0.349066, -0.174533, 0.197344)
    yk = (-0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031, -0.005227)
    s = SimmSpline(xk, yk)
    inside = np.concatenate([np.linspace(xk[0] + 1e-6, xk[-1] - 1e-6, 777), xk[1:-1]])
    for x in (inside, np.linspace(-3.0, 1.0, 301)):  # the fast path, then the general one
        for fast, slow in zip(s.orders(x), (s.value(x), s.d1(x), s.d2(x)), strict=True):
            np.testing.assert_array_equal(fast, slow)
