"""OpenSim-equal signal processing: padding, the low-pass IIR filter, resampling, GCV splines.

Each function ports the OpenSim 4.6 routine named in its docstring, step for step, so that the
coordinates reach the inverse dynamics exactly as in OpenSim's InverseDynamicsTool:

1. ``Storage::pad(size/2)`` → :func:`pad` (``Signal::Pad``: reflect and negate about the end
   values, the time column included, so the time keeps its step);
2. ``Storage::lowpassIIR(fc)`` → :func:`lowpass_storage`: resample on the smallest time step with
   a quintic spline when the sampling is not uniform (:func:`resample`), then
   ``Signal::LowpassIIR`` (:func:`lowpass_iir`): a 3rd-order Butterworth by the bilinear
   transform with tan pre-warping, run forward and backward;
3. ``GCVSplineSet(5, storage)`` → :func:`gcv_spline`. With OpenSim's error variance 0, SimTK's
   ``SplineFitter::fitFromErrorVariance`` (GCVSPL, Woltring 1986) returns the *natural
   interpolating* spline of degree ``2m − 1``: knots at the samples, derivatives ``m … 2m − 2``
   zero at both ends. That is what :func:`gcv_spline` builds (tests pin it against OpenSim).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline, make_interp_spline
from scipy.signal import lfilter

from ..errors import MotionFileError

__all__ = [
    "NaturalSpline",
    "butterworth3",
    "check_cutoff",
    "filter_coordinates",
    "gcv_spline",
    "lowpass_iir",
    "lowpass_storage",
    "pad",
    "resample",
]

EPS = float(np.finfo(float).eps)  # SimTK::Eps
MAX_RESAMPLE_SIZE = 100_000  # Storage::MAX_RESAMPLE_SIZE


def _pad_once(a: np.ndarray, n: int) -> np.ndarray:
    size = a.shape[0]
    front = 2.0 * a[0] - a[n:0:-1]
    back = 2.0 * a[-1] - a[size - 2 : size - 2 - n : -1] if size - 2 - n >= 0 else None
    if back is None:  # slice to the start (n == size - 1)
        back = 2.0 * a[-1] - a[size - 2 :: -1]
    return np.concatenate([front, a, back], axis=0)


def pad(values: np.ndarray, n: int) -> np.ndarray:
    """``Signal::Pad``: prepend and append ``n`` samples, reflected and negated about the ends.

    ``s[-k] = 2 s[0] − s[k]`` and ``s[N−1+k] = 2 s[N−1] − s[N−1−k]``. When ``n`` is not smaller
    than the signal, OpenSim pads repeatedly by ``size − 1``; so does this. Works along axis 0.
    """
    a = np.asarray(values, dtype=float)
    if n <= 0:
        return a.copy()
    size = a.shape[0]
    if n < size:
        return _pad_once(a, n)
    new_size = size + 2 * n
    step = size - 1
    while a.shape[0] < new_size:
        a = _pad_once(a, step)
        size = a.shape[0]
        step = min((new_size - size) // 2, size - 1)
    return a


def butterworth3(dt: float, fc_hz: float) -> tuple[np.ndarray, np.ndarray, float]:
    """The coefficients ``(a, b)`` of ``Signal::LowpassIIR`` and the cutoff actually used [Hz].

    OpenSim clamps ``fc ≥ fs/2`` to ``0.49 fs``; so does this. ``a`` multiplies the input and
    ``b`` the output (``b[0] = 1``), i.e. ``y[i] = Σ a[k] x[i−k] − Σ_{k≥1} b[k] y[i−k]``.
    """
    fs = 1.0 / dt
    if fc_hz >= 0.5 * fs:
        fc_hz = 0.49 * fs
    wc = 2.0 * math.pi * fc_hz
    wa = math.tan(wc * dt / 2.0)
    wa2 = wa * wa
    wa3 = wa * wa * wa
    denom = (wa + 1) * (wa * wa + wa + 1.0)
    a = np.array([wa3 / denom, 3 * wa3 / denom, 3 * wa3 / denom, wa3 / denom])
    b = np.array(
        [
            1.0,
            (3 * wa3 + 2 * wa2 - 2 * wa - 3) / denom,
            (3 * wa3 - 2 * wa2 - 2 * wa + 3) / denom,
            (wa - 1) * (wa2 - wa + 1) / denom,
        ]
    )
    return a, b, fc_hz


def _one_pass(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # OpenSim copies the first samples (its loop then overwrites sample 3), so y[0:3] = x[0:3]
    # and the recursion runs from i = 3 on: an IIR filter whose initial state holds those
    # samples (scipy's lfiltic, written out for all columns at once).
    y = np.empty_like(x)
    y[:3] = x[:3]
    if x.shape[0] > 3:
        past_x, past_y = x[2::-1], y[2::-1]  # most recent first
        zi = np.empty((3, x.shape[1]))
        for m in range(3):
            zi[m] = a[m + 1 :] @ past_x[: 3 - m] - b[m + 1 :] @ past_y[: 3 - m]
        y[3:], _ = lfilter(a, b, x[3:], axis=0, zi=zi)
    return y


def lowpass_iir(values: np.ndarray, dt: float, fc_hz: float) -> np.ndarray:
    """``Signal::LowpassIIR``: the zero-phase 3rd-order Butterworth of OpenSim (along axis 0).

    Args:
        values: (N,) or (N, m) uniformly sampled signal(s).
        dt: the sampling step [s].
        fc_hz: the cutoff [Hz] (clamped to 0.49 of the sampling frequency as OpenSim does).
    """
    x = np.asarray(values, dtype=float)
    flat = x.ndim == 1
    x2 = x.reshape(x.shape[0], -1)
    a, b, _ = butterworth3(dt, fc_hz)
    forward = _one_pass(x2, a, b)
    backward = _one_pass(forward[::-1].copy(), a, b)[::-1]
    out = np.ascontiguousarray(backward)
    return out.ravel() if flat else out


@dataclass(frozen=True)
class NaturalSpline:
    """A natural spline of degree ``2m − 1`` and its extension outside the knots.

    Inside ``[x[0], x[-1]]`` it is the interpolating B-spline. Outside, a natural spline is the
    polynomial of degree ``m − 1`` that continues it (the end's Taylor polynomial), which is how
    GCVSPL's ``SPLDER`` (and so OpenSim's ``GCVSpline``) evaluates there.

    Attributes:
        bspline: the scipy B-spline (axis 0 = x).
        m: half the order (3 for quintic, 2 for cubic, 1 for linear).
    """

    bspline: BSpline
    m: int

    def __call__(self, x: np.ndarray | float, nu: int = 0) -> np.ndarray:
        """The ``nu``-th derivative at ``x`` (shape ``x.shape + value shape``)."""
        x = np.asarray(x, dtype=float)
        out = np.asarray(self.bspline(x, nu))
        t = self.bspline.t
        k = self.bspline.k
        lo, hi = t[k], t[-k - 1]
        for end, mask in ((lo, x < lo), (hi, x > hi)):
            if not np.any(mask):
                continue
            h = (x[mask] - end).reshape((-1,) + (1,) * (out.ndim - x.ndim))
            ext = np.zeros((h.shape[0],) + out.shape[x.ndim :])
            for order in range(nu, self.m):
                coef = np.asarray(self.bspline(end, order))
                ext = ext + coef * h ** (order - nu) / math.factorial(order - nu)
            out[mask] = ext
        return out


def gcv_spline(
    x: np.ndarray, y: np.ndarray, degree: int = 5, source: str = "<data>"
) -> NaturalSpline:
    """OpenSim's ``GCVSpline(degree, …)`` with error variance 0: the natural interpolating spline.

    Args:
        x: (N,) strictly increasing abscissae (times).
        y: (N,) or (N, m) values; several columns share one fit (one linear solve).
        degree: odd degree ``2m − 1`` (OpenSim uses 5 for coordinates, 3 for external loads).
        source: what the data are (for messages).

    Returns:
        a :class:`NaturalSpline`; ``spline(t, nu)`` is the ``nu``-th derivative.

    Raises:
        MotionFileError: an even degree, or fewer than ``degree + 1`` samples (GCVSPL needs 2m).
    """
    if degree < 1 or degree % 2 == 0:
        raise MotionFileError(source, "spline", f"degree {degree} must be odd (2m - 1)")
    m = (degree + 1) // 2
    x = np.asarray(x, dtype=float)
    if x.size < 2 * m:
        raise MotionFileError(
            source,
            "rows",
            f"{x.size} samples are too few for a degree-{degree} spline (need at least {2 * m})",
        )
    y = np.asarray(y, dtype=float)
    if degree == 1:
        return NaturalSpline(make_interp_spline(x, y, k=1), 1)
    zero = np.zeros(y.shape[1:])
    natural = [(d, zero) for d in range(m, 2 * m - 1)]
    return NaturalSpline(make_interp_spline(x, y, k=degree, bc_type=(natural, natural)), m)


def resample(
    time: np.ndarray, values: np.ndarray, dt: float, degree: int = 5, source: str = "<data>"
) -> tuple[np.ndarray, np.ndarray, float]:
    """``Storage::resample``: evaluate a GCV spline of each column on a uniform grid.

    The grid is built as OpenSim's ``GCVSplineSet::constructStorage`` builds it,
    ``for (x = first; x <= last; x += dt)``, the rounding of that running sum included.

    Returns:
        (times, values, dt) with ``dt`` possibly enlarged to keep ≤ 100000 samples.
    """
    time = np.asarray(time, dtype=float)
    if (time[-1] - time[0]) / dt > MAX_RESAMPLE_SIZE:
        dt = (time[-1] - time[0]) / MAX_RESAMPLE_SIZE
    spline = gcv_spline(time, values, degree, source)
    t = _running_grid(float(time[0]), float(time[-1]), dt)
    return t, np.asarray(spline(t)), dt


def _running_grid(first: float, last: float, dt: float) -> np.ndarray:
    """``x = first; while x <= last: x += dt``, every ``x`` kept: ``np.add.accumulate`` adds
    one step at a time, left to right, so each value is rounded as the loop rounds it."""
    steps = np.full(int((last - first) / dt) + 3, dt)  # a few past the end: cut below
    steps[0] = first
    grid = np.add.accumulate(steps)
    if grid[-1] <= last:  # the rounding fell more than two steps behind: go on as the loop
        more = []
        x = float(grid[-1]) + dt
        while x <= last:
            more.append(x)
            x += dt
        grid = np.concatenate([grid, more])
    return grid[grid <= last]


def lowpass_storage(
    time: np.ndarray, values: np.ndarray, fc_hz: float, source: str = "<data>"
) -> tuple[np.ndarray, np.ndarray]:
    """``Storage::lowpassIIR``: resample on the smallest step if not uniform, then filter.

    Raises:
        MotionFileError: two equal times, or fewer than 4 samples (OpenSim would log an error
            and return the data unfiltered; exo-pin refuses instead of returning a wrong number).
    """
    time = np.asarray(time, dtype=float)
    values = np.asarray(values, dtype=float)
    n = time.size
    if n < 4:
        raise MotionFileError(source, "rows", f"{n} samples are too few to filter (need 4)")
    dtmin = float(np.min(np.diff(time)))
    if dtmin < EPS:
        raise MotionFileError(
            source, "time", f"smallest time step {dtmin:.3g} s: the data cannot be resampled"
        )
    avg = (time[-1] - time[0]) / (n - 1)
    if avg - dtmin > EPS:
        time, values, dtmin = resample(time, values, dtmin, 5, source)
    return time, lowpass_iir(values, dtmin, fc_hz)


def filter_coordinates(
    time: np.ndarray, values: np.ndarray, fc_hz: float, source: str = "<data>"
) -> tuple[np.ndarray, np.ndarray]:
    """What the InverseDynamicsTool does to its coordinates before the splines.

    ``pad(size/2)`` then ``lowpassIIR(fc)`` when ``fc >= 0``; unchanged when ``fc < 0``.

    Returns:
        (times, values) of the padded, possibly resampled, filtered storage.
    """
    time = np.asarray(time, dtype=float)
    values = np.asarray(values, dtype=float)
    if fc_hz < 0:
        return time.copy(), values.copy()
    half = time.size // 2
    return lowpass_storage(pad(time, half), pad(values, half), fc_hz, source)


def check_cutoff(fc_hz: float, time: np.ndarray, where: object, source: str = "the motion") -> None:
    """Refuse a cutoff OpenSim would silently bend: 0 Hz, non-finite, at or above Nyquist.

    A negative cutoff means no filter (as in OpenSim). OpenSim clamps a cutoff at or above half
    the sampling rate to 0.49 of it; exo-pin refuses instead, so the cutoff used is the one
    asked for.

    Raises:
        SetupFileError: naming ``where`` (the setup) and its
            ``lowpass_cutoff_frequency_for_coordinates``.
    """
    from ..errors import SetupFileError

    element = "lowpass_cutoff_frequency_for_coordinates"
    if not math.isfinite(fc_hz) or fc_hz == 0:
        raise SetupFileError(
            where,
            element,
            f"is {fc_hz:g} Hz; give a positive cutoff below the Nyquist frequency, or a "
            "negative one for no filtering (as OpenSim)",
            options=("lowpass_hz",),
        )
    time = np.asarray(time, dtype=float)
    if fc_hz < 0 or time.size < 2:
        return
    nyquist = 0.5 / float(np.min(np.diff(time)))
    if fc_hz >= nyquist * (1 - 1e-6):  # times are printed with 8 decimals
        raise SetupFileError(
            where,
            element,
            f"{fc_hz:g} Hz is at or above the motion's Nyquist frequency {nyquist:.4g} Hz "
            f"(half its {2 * nyquist:.4g} frames per second, {source}); OpenSim would quietly "
            f"use {0.98 * nyquist:.4g} Hz",
            hint="give a cutoff below the Nyquist frequency (6 Hz is usual for walking), "
            "or a negative one for no filtering",
            options=("lowpass_hz",),
        )
