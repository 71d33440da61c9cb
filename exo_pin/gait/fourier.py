"""The study's Fourier fit of each joint over one gait cycle (its eq. 21, Fig. 11).

Per joint ``j``::

    θ_j(t) = a0 + Σ_{i=1..n_j} (a_i·sin(i·w·t) + b_i·cos(i·w·t)),   w = 2π/T,

with ``t`` [s] measured from the cycle's first heel strike, so the fit is periodic with the
stride time ``T``. For a fixed ``w`` the coefficients are linear least squares. Optionally
``w`` is fitted too (nonlinear least squares in the one variable ``w``, the coefficients
eliminated: a golden-section search of the total squared error within ±20 % of ``2π/T``);
the fit is then periodic with ``2π/w`` instead of ``T``.

Order criterion (unless an order is given): for each joint the smallest ``n ≥ 1`` whose RMSE
is below ``rmse_target_deg`` (default 0.5°) *and* whose R² is at least ``r2_min`` (default
0.95), capped at ``max_order`` (default 8) and at ``(N − 1)/2`` for ``N`` samples (a fit never
has more parameters than samples). The R² floor matters for small signals: the waist angle
``θ1`` swings by only ±1°, so under the RMSE rule alone ``n = 1`` passes while missing its
shape (R² 0.07 on ``normal.mot``, whose pelvis oscillates twice per stride). ``r2_min = 0``
gives the plain RMSE rule.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError
from .cycle import GaitCycle
from .measured import gait_error
from .series import evaluate_series, fit_series
from .trial import JOINT_NAMES, GaitTrial

__all__ = [
    "DEFAULT_MAX_ORDER",
    "DEFAULT_R2_MIN",
    "DEFAULT_RMSE_TARGET_DEG",
    "FIT_FORMAT",
    "GaitFit",
    "cycle_samples",
    "fit_gait",
    "fit_series",
]

DEFAULT_MAX_ORDER = 8
DEFAULT_RMSE_TARGET_DEG = 0.5
DEFAULT_R2_MIN = 0.95
#: The ``format`` tag of the JSON export.
FIT_FORMAT = "exo-pin gait fourier fit v1"
_OMEGA_SPAN = 0.2  # w is searched in [(1 − span)·w0, (1 + span)·w0]


@dataclass(frozen=True)
class GaitFit:
    """Fourier fit (eq. 21) of the four joints over one gait cycle.

    Attributes:
        period_s: the fit's period ``2π/w`` [s] (the stride time unless ``w`` was fitted).
        a0_rad: (4,) constant terms [rad].
        a_rad: (4, K) sine coefficients [rad], ``K = max(orders)``, zero beyond each order.
        b_rad: (4, K) cosine coefficients [rad].
        orders: the order ``n`` of each joint.
        rmse_deg, max_error_deg, r2: (4,) fit quality on the cycle's samples.
        n_samples: samples of the cycle that were fitted.
        start_s: the cycle's first heel strike in the trial's time [s] (the fit's ``t = 0``).
        stride_time_s: the cycle's period [s].
        omega_fitted: whether ``w`` was fitted rather than set to ``2π/T``.
        criterion: the order criterion used, in words.
        source: the gait file.
        side: ``"r"`` or ``"l"``.
    """

    period_s: float
    a0_rad: np.ndarray
    a_rad: np.ndarray
    b_rad: np.ndarray
    orders: tuple[int, ...]
    rmse_deg: np.ndarray
    max_error_deg: np.ndarray
    r2: np.ndarray
    n_samples: int
    start_s: float
    stride_time_s: float
    omega_fitted: bool
    criterion: str
    source: str
    side: str

    def __post_init__(self) -> None:
        for name in ("a0_rad", "a_rad", "b_rad", "rmse_deg", "max_error_deg", "r2"):
            array = np.array(getattr(self, name), dtype=float)
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        object.__setattr__(self, "orders", tuple(int(n) for n in self.orders))
        if self.a0_rad.shape != (4,) or self.a_rad.shape != self.b_rad.shape:
            raise ParameterError("a0_rad must be (4,), a_rad and b_rad (4, K) alike")
        if self.a_rad.shape[0] != 4 or len(self.orders) != 4:
            raise ParameterError("a GaitFit has four joints")

    @property
    def omega_rad_s(self) -> float:
        """The fundamental frequency ``w = 2π/period`` [rad/s]."""
        return 2.0 * math.pi / self.period_s

    def evaluate(self, t_s: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Angles, velocities and accelerations of the fit, analytically.

        Args:
            t_s: times [s] from the cycle's start (``t = 0`` at the first heel strike); any
                shape, flattened; periodic with :attr:`period_s`.

        Returns:
            ``θ`` [rad], ``θ̇`` [rad/s], ``θ̈`` [rad/s²], each (N, 4).
        """
        t = np.atleast_1d(np.asarray(t_s, dtype=float)).ravel()
        out = []
        for derivative in (0, 1, 2):
            cols = [
                evaluate_series(
                    t, self.omega_rad_s, self.a0_rad[j], self.a_rad[j], self.b_rad[j], derivative
                )
                for j in range(4)
            ]
            out.append(np.column_stack(cols))
        return out[0], out[1], out[2]

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready record of the fit (coefficients in rad, each joint's own order)."""
        joints = []
        for j, name in enumerate(JOINT_NAMES):
            n = self.orders[j]
            joints.append(
                {
                    "name": name,
                    "order": n,
                    "a0_rad": float(self.a0_rad[j]),
                    "a_rad": [float(v) for v in self.a_rad[j, :n]],
                    "b_rad": [float(v) for v in self.b_rad[j, :n]],
                    "rmse_deg": float(self.rmse_deg[j]),
                    "max_error_deg": float(self.max_error_deg[j]),
                    "r2": float(self.r2[j]),
                }
            )
        return {
            "format": FIT_FORMAT,
            "equation": "theta(t) = a0 + sum_{i=1..n} (a_i sin(i w t) + b_i cos(i w t)), "
            "w = 2 pi / period_s, t [s] from the cycle start",
            "source": self.source,
            "side": self.side,
            "start_s": self.start_s,
            "stride_time_s": self.stride_time_s,
            "period_s": self.period_s,
            "omega_rad_s": self.omega_rad_s,
            "omega_fitted": self.omega_fitted,
            "n_samples": self.n_samples,
            "criterion": self.criterion,
            "joints": joints,
        }

    @classmethod
    def from_dict(cls, record: Mapping[str, Any]) -> GaitFit:
        """The fit back from :meth:`to_dict`'s record (extra keys are ignored).

        Raises:
            ParameterError: the record is not a fit of this format.
        """
        if record.get("format") != FIT_FORMAT:
            raise ParameterError(f"not a {FIT_FORMAT!r} record: format is {record.get('format')!r}")
        joints = {j["name"]: j for j in record["joints"]}
        orders = tuple(int(joints[name]["order"]) for name in JOINT_NAMES)
        k = max(orders)
        a = np.zeros((4, k))
        b = np.zeros((4, k))
        for j, name in enumerate(JOINT_NAMES):
            a[j, : orders[j]] = joints[name]["a_rad"]
            b[j, : orders[j]] = joints[name]["b_rad"]
        return cls(
            period_s=float(record["period_s"]),
            a0_rad=np.array([joints[n]["a0_rad"] for n in JOINT_NAMES]),
            a_rad=a,
            b_rad=b,
            orders=orders,
            rmse_deg=np.array([joints[n]["rmse_deg"] for n in JOINT_NAMES]),
            max_error_deg=np.array([joints[n]["max_error_deg"] for n in JOINT_NAMES]),
            r2=np.array([joints[n]["r2"] for n in JOINT_NAMES]),
            n_samples=int(record["n_samples"]),
            start_s=float(record["start_s"]),
            stride_time_s=float(record["stride_time_s"]),
            omega_fitted=bool(record["omega_fitted"]),
            criterion=str(record["criterion"]),
            source=str(record["source"]),
            side=str(record["side"]),
        )

    def to_csv(self) -> str:
        """The coefficients as CSV text: one row per joint, ``a_i``/``b_i`` up to the highest
        order (zero beyond a joint's own), then its fit quality."""
        k = self.a_rad.shape[1]
        head = ["joint", "order", "period_s", "omega_rad_s", "a0_rad"]
        for i in range(1, k + 1):
            head += [f"a{i}_rad", f"b{i}_rad"]
        head += ["rmse_deg", "max_error_deg", "r2"]
        rows = [",".join(head)]
        for j, name in enumerate(JOINT_NAMES):
            cells = [name, str(self.orders[j]), repr(self.period_s), repr(self.omega_rad_s)]
            cells.append(repr(float(self.a0_rad[j])))
            for i in range(k):
                cells += [repr(float(self.a_rad[j, i])), repr(float(self.b_rad[j, i]))]
            cells += [repr(float(v)) for v in (self.rmse_deg[j], self.max_error_deg[j], self.r2[j])]
            rows.append(",".join(cells))
        return "\n".join(rows) + "\n"


def cycle_samples(trial: GaitTrial, cycle: GaitCycle) -> tuple[np.ndarray, np.ndarray]:
    """The trial's samples inside the cycle, with time from the cycle's start.

    Returns:
        ``t`` (N,) [s] from ``cycle.start_s`` and the angles (N, 4) [rad].
    """
    tol = 1e-9 * max(1.0, abs(cycle.end_s))
    inside = (trial.time_s >= cycle.start_s - tol) & (trial.time_s <= cycle.end_s + tol)
    return trial.time_s[inside] - cycle.start_s, trial.angles_rad[inside]


def _quality(values: np.ndarray, fitted: np.ndarray) -> tuple[float, float, float]:
    err = fitted - values
    sse = float(np.sum(err**2))
    sst = float(np.sum((values - values.mean()) ** 2))
    rmse = math.degrees(math.sqrt(sse / values.size))
    max_err = math.degrees(float(np.max(np.abs(err))))
    if sst > 0:
        r2 = 1.0 - sse / sst
    else:
        r2 = 1.0 if sse <= 1e-30 else 0.0
    return rmse, max_err, r2


def _choose_order(
    t: np.ndarray, y: np.ndarray, omega: float, cap: int, target_deg: float, r2_min: float
) -> int:
    for n in range(1, cap + 1):
        a0, a, b = fit_series(t, y, omega, n)
        rmse, _, r2 = _quality(y, evaluate_series(t, omega, a0, a, b, 0))
        if rmse < target_deg and (r2_min <= 0.0 or r2 >= r2_min):
            return n
    return cap


def _total_sse(t: np.ndarray, y: np.ndarray, omega: float, orders: tuple[int, ...]) -> float:
    total = 0.0
    for j, n in enumerate(orders):
        a0, a, b = fit_series(t, y[:, j], omega, n)
        total += float(np.sum((evaluate_series(t, omega, a0, a, b, 0) - y[:, j]) ** 2))
    return total


def _golden_min(f: Any, lo: float, hi: float, iterations: int = 60) -> float:
    g = (math.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = f(x1), f(x2)
    for _ in range(iterations):
        if f1 <= f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - g * (hi - lo)
            f1 = f(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + g * (hi - lo)
            f2 = f(x2)
    return 0.5 * (lo + hi)


def fit_gait(
    trial: GaitTrial,
    cycle: GaitCycle,
    order: int | None = None,
    max_order: int = DEFAULT_MAX_ORDER,
    rmse_target_deg: float = DEFAULT_RMSE_TARGET_DEG,
    r2_min: float = DEFAULT_R2_MIN,
    fit_omega: bool = False,
) -> GaitFit:
    """Fit eq. 21 to each joint of a trial over one gait cycle.

    Args:
        trial: the gait, in the model's conventions.
        cycle: the cycle to fit; its start is the fit's ``t = 0``, its period ``T``.
        order: the same order ``n`` for every joint; None to choose per joint (see the module
            docstring).
        max_order: the cap on a chosen order.
        rmse_target_deg: the RMSE a chosen order must beat [deg].
        r2_min: the R² a chosen order must reach (0 for the RMSE rule alone).
        fit_omega: also fit ``w`` (nonlinear least squares) instead of ``w = 2π/T``.

    Raises:
        GaitFileError: the cycle holds fewer samples than the fit has parameters.
        ParameterError: a negative order, or a cap, target or R² floor out of range.
    """
    if order is not None and order < 0:
        raise ParameterError(f"order must be ≥ 0, however it is {order}")
    if max_order < 1 or not rmse_target_deg > 0 or not r2_min <= 1.0:
        raise ParameterError(
            f"max_order must be ≥ 1, rmse_target_deg > 0 and r2_min ≤ 1, however they are "
            f"{max_order}, {rmse_target_deg} and {r2_min}"
        )
    t, y = cycle_samples(trial, cycle)
    n_samples = t.size
    where = f"cycle {cycle.start_s:.4f}–{cycle.end_s:.4f} s"
    needed = 2 * (order if order is not None else 1) + 1
    if n_samples < needed:
        what = f"order {order}" if order is not None else "the smallest order (1)"
        raise gait_error(
            trial.source,
            where,
            f"{n_samples} samples, fewer than the {needed} parameters of a Fourier fit of "
            f"{what}: expected at least {needed} samples in the cycle",
        )
    omega = 2.0 * math.pi / cycle.period_s
    if order is not None:
        orders: tuple[int, ...] = (order,) * 4
        criterion = f"order n = {order} for every joint, as asked"
    else:
        cap = min(max_order, (n_samples - 1) // 2)
        orders = tuple(
            _choose_order(t, y[:, j], omega, cap, rmse_target_deg, r2_min) for j in range(4)
        )
        criterion = (
            f"per joint the smallest n ≥ 1 with RMSE < {rmse_target_deg:g}° and "
            f"R² ≥ {r2_min:g}, n ≤ {cap}"
        )
        if cap < max_order:
            criterion += f" (capped by the {n_samples} samples below max_order = {max_order})"
    if fit_omega:
        w0 = omega
        for _ in range(2):
            omega = _golden_min(
                lambda w, orders=orders: _total_sse(t, y, w, orders),
                (1 - _OMEGA_SPAN) * w0,
                (1 + _OMEGA_SPAN) * w0,
            )
            if order is None:
                orders = tuple(
                    _choose_order(t, y[:, j], omega, cap, rmse_target_deg, r2_min) for j in range(4)
                )
        criterion += f"; w fitted: {omega:.5g} rad/s (2π/T = {w0:.5g} rad/s)"
    k = max(orders)
    a0 = np.zeros(4)
    a = np.zeros((4, k))
    b = np.zeros((4, k))
    quality = np.zeros((4, 3))
    for j, n in enumerate(orders):
        a0[j], a[j, :n], b[j, :n] = fit_series(t, y[:, j], omega, n)
        quality[j] = _quality(y[:, j], evaluate_series(t, omega, a0[j], a[j, :n], b[j, :n], 0))
    return GaitFit(
        period_s=2.0 * math.pi / omega,
        a0_rad=a0,
        a_rad=a,
        b_rad=b,
        orders=orders,
        rmse_deg=quality[:, 0],
        max_error_deg=quality[:, 1],
        r2=quality[:, 2],
        n_samples=n_samples,
        start_s=cycle.start_s,
        stride_time_s=cycle.period_s,
        omega_fitted=fit_omega,
        criterion=criterion,
        source=trial.source,
        side=trial.side,
    )
