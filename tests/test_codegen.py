"""CasADi's buffer interface, as :func:`exo_pin.symbolic.codegen.bind_buffer` uses it."""

from __future__ import annotations

import subprocess
import sys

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


PROBE = """
import casadi as ca, numpy as np
x = ca.SX.sym("x", 3)
buf, run = ca.Function("f", [x], [2 * x]).buffer()
a, r = np.ones(3), np.zeros(3)
buf.set_arg(0, memoryview(a), a.nbytes)
buf.set_res(0, memoryview(r), r.nbytes)
run()
assert np.array_equal(r, 2 * a)
"""


def test_the_documented_three_argument_form_is_still_refused() -> None:
    """The workaround in bind_buffer. CasADi 3.8.2 refuses the documented ``set_arg(i, buffer,
    size)`` (NotImplementedError), and in some states crashes in it; so the probe runs in its
    own process. When it succeeds, the two-argument call in bind_buffer may go."""
    run = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=120)
    assert run.returncode != 0, "CasADi now takes set_arg(i, buffer, size): drop the workaround"
    assert "NotImplementedError" in run.stderr or run.returncode < 0, run.stderr[-2000:]
