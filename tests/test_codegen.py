"""CasADi's buffer interface, as :func:`exo_pin.symbolic.codegen.bind_buffer` uses it."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from exo_pin.errors import ParameterError
from exo_pin.symbolic.codegen import bind_buffer


def _function() -> ca.Function:
    x, p = ca.SX.sym("x", 3), ca.SX.sym("p", 2)
    return ca.Function("f", [x, p], [ca.vertcat(ca.sin(x) * p[0], ca.dot(x, x) + p[1])])


def test_bound_arrays_are_read_and_written_in_place() -> None:
    f = _function().map("fm", "serial", 4, [1], [])
    buf, run = f.buffer()
    x = np.random.default_rng(0).normal(size=(4, 3))  # frame-major: column k is row k
    p, out = np.array([2.0, -1.0]), np.empty((4, 4))
    bind_buffer(buf, 0, x)
    bind_buffer(buf, 1, p)
    bind_buffer(buf, 0, out, result=True)
    run()
    np.testing.assert_array_equal(out, np.array(f(x.T, p)).T)
    x[:] = 0.0  # bound, not copied
    run()
    np.testing.assert_array_equal(out, np.tile([0.0, 0.0, 0.0, -1.0], (4, 1)))


def test_non_contiguous_arrays_are_refused() -> None:
    buf, _ = _function().buffer()
    with pytest.raises(ParameterError, match="C-contiguous"):
        bind_buffer(buf, 0, np.zeros((3, 2))[:, 0])


def test_the_documented_three_argument_form_is_still_refused() -> None:
    """The workaround in bind_buffer: when this fails, CasADi's binding accepts the documented
    ``set_arg(i, buffer, size)`` and the two-argument call there may go."""
    buf, _ = _function().buffer()
    a = np.zeros(3)
    with pytest.raises(NotImplementedError):
        buf.set_arg(0, memoryview(a), a.nbytes)
