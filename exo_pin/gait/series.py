"""The truncated Fourier series of eq. 21: its design matrix, least-squares fit and derivatives."""

from __future__ import annotations

import numpy as np

__all__ = ["design_matrix", "evaluate_series", "fit_series"]


def design_matrix(t_s: np.ndarray, omega_rad_s: float, order: int) -> np.ndarray:
    """(N, 2n + 1) columns ``1, sin(wt), cos(wt), …, sin(nwt), cos(nwt)``."""
    cols = [np.ones_like(t_s)]
    for i in range(1, order + 1):
        cols.append(np.sin(i * omega_rad_s * t_s))
        cols.append(np.cos(i * omega_rad_s * t_s))
    return np.column_stack(cols)


def fit_series(
    t_s: np.ndarray, values: np.ndarray, omega_rad_s: float, order: int
) -> tuple[float, np.ndarray, np.ndarray]:
    """Least-squares Fourier series of one signal for a fixed frequency.

    Args:
        t_s: (N,) sample times [s], N ≥ 2·order + 1.
        values: (N,) samples.
        omega_rad_s: the fundamental ``w`` [rad/s].
        order: ``n`` ≥ 0.

    Returns:
        ``a0``, ``a`` (n,) sine and ``b`` (n,) cosine coefficients, in the units of ``values``.
    """
    coef, *_ = np.linalg.lstsq(design_matrix(t_s, omega_rad_s, order), values, rcond=None)
    return float(coef[0]), coef[1::2].copy(), coef[2::2].copy()


def evaluate_series(
    t_s: np.ndarray, omega: float, a0: float, a: np.ndarray, b: np.ndarray, derivative: int
) -> np.ndarray:
    """The series ``a0 + Σ a_i sin(iwt) + b_i cos(iwt)`` (``derivative`` 0) or its first or
    second time derivative, at times ``t_s`` (N,)."""
    i = np.arange(1, a.size + 1)
    phase = np.outer(t_s, i * omega)
    s, c = np.sin(phase), np.cos(phase)
    if derivative == 0:
        return a0 + s @ a + c @ b
    k = i * omega
    if derivative == 1:
        return c @ (k * a) - s @ (k * b)
    return -(s @ (k**2 * a) + c @ (k**2 * b))
