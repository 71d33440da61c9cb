"""The CS spring for walking on the wearer: the affine problem in ``(k, F0)`` and its exact optimum.

For fixed geometry (the CS pin ``a5``) the wearer's moments are

    u(t) = u_b(t) + Σ_s F_s(t)·g_s(t),       F_s = F0 + k·x_s(t),   x_s = L_ref,s − L_s(t),

with ``u_b`` the moments of the device without spring and ``g_s`` the moment change per newton of
side ``s``'s spring force (:func:`~exo_pin.wearer.inverse.spring_response`, which equals
``wearer_moments`` with the unit law ``SpringLaw(0, 1, L_ref)`` minus ``u_b``). The objectives
over the trial's frames and the chosen coordinates:

- ``rms``  = sqrt(mean over frames and coordinates of u²) [N·m];
- ``peak`` = max |u| [N·m];
- ``work`` = the wearer's positive work Σ_i ∫ max(0, u_i·q̇_i) dt (trapezoid over the frames) [J].

A linear law makes ``u`` affine in ``(k, F0)``. A compression-only law ``F = max(0, F0 + k·x)``
is affine too once it is known which samples are slack; with one ``(k, F0)`` for both sides the
slack samples are those with ``x`` below the threshold ``−F0/k``, so the design plane splits into
at most ``N + 1`` convex pieces (one per position of the threshold among the sorted ``x``), each
a linear constraint set on which the law is affine. :func:`exact_optimum` solves every piece
exactly — ``rms`` as a two-variable convex QP by enumerating its active sets, ``peak`` and
``work`` as linear programs (HiGHS) — and keeps the best: the global optimum of the non-smooth
problem. IPOPT (:mod:`exo_pin.wearer.spring_ipopt`) solves the smoothed problem and is checked
against it.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..design.fixed_geometry import DesignBounds
from ..errors import ParameterError
from ..human.osim import PointLoad
from .device import WearerModel
from .inverse import spring_response, wearer_moments
from .motion import WearerMotion
from .spring_limits import LinearLimit, limit_rows, limit_values, prune

__all__ = [
    "DEFAULT_COORDINATES",
    "OBJECTIVES",
    "SpringMeasure",
    "WearerDesignProblem",
    "design_problem",
    "exact_optimum",
    "on_bounds",
    "select_coordinates",
]

SpringMeasure = Literal["rms", "peak", "work"]
"""The measures of the wearer's moments a spring is chosen by (:data:`OBJECTIVES`, by name)."""
OBJECTIVES: tuple[str, ...] = ("rms", "peak", "work")
DEFAULT_COORDINATES = ("hip_flexion_r", "hip_flexion_l", "knee_angle_r", "knee_angle_l")
_K_SCALE = 1000.0  # the solvers use k in N/mm so both variables are O(1)–O(100)


def select_coordinates(names: tuple[str, ...], wanted: tuple[str, ...] | None) -> tuple[int, ...]:
    """Column indices of ``wanted`` (default hip and knee flexion of both legs) among ``names``.

    Short names pick every coordinate that starts with them: ``hip`` → ``hip_flexion_r, …``
    (OpenSim's ``hip_adduction``, ``hip_rotation`` included when the model has them).
    """
    wanted = DEFAULT_COORDINATES if wanted is None else wanted
    out: list[int] = []
    for w in wanted:
        hits = [i for i, n in enumerate(names) if n == w] or [
            i for i, n in enumerate(names) if n.startswith(w)
        ]
        if not hits:
            raise ParameterError(
                f"coordinates: the model has no coordinate {w!r}; it has {', '.join(names)}"
            )
        out += [i for i in hits if i not in out]
    return tuple(out)


@dataclass(frozen=True)
class WearerDesignProblem:
    """The affine data of the wearer's moments in the spring ``(k, F0)``, one geometry.

    Attributes:
        time_s: the frames ``(T,)`` [s].
        coordinates: the chosen coordinates' names.
        u_b: moments of the device without spring ``(T, m)`` [N·m].
        g: moment change per newton of each side's spring force ``(S, T, m)`` [N·m/N].
        x_m: each side's compression ``L_ref − L`` ``(S, T)`` [m].
        speed: the chosen coordinates' speeds ``(T, m)`` [rad/s] (work objective).
        bounds: ``k``, ``F0`` and ``|F| ≤ F_max``.
        compression_only: the spring cannot pull.
        sides: the side of each row of ``g`` and ``x_m``.
        a5_mm: the CS pin position of this geometry.
        stroke_ok: whether every CS stays in its stroke along the motion.
        limits: the limits linear in the spring forces (cuff forces, pressures).
    """

    time_s: NDArray[np.float64]
    coordinates: tuple[str, ...]
    u_b: NDArray[np.float64]
    g: NDArray[np.float64]
    x_m: NDArray[np.float64]
    speed: NDArray[np.float64]
    bounds: DesignBounds
    compression_only: bool
    sides: tuple[str, ...]
    a5_mm: float
    stroke_ok: bool
    limits: tuple[LinearLimit, ...] = ()

    @property
    def dt_weights(self) -> NDArray[np.float64]:
        """Trapezoid weights of the frames ``(T,)`` [s]."""
        d = np.diff(self.time_s)
        w = np.zeros(self.time_s.size)
        w[:-1] += 0.5 * d
        w[1:] += 0.5 * d
        return w

    def forces(self, k_N_per_m: float, F0_N: float) -> NDArray[np.float64]:
        """The spring force of each side ``(S, T)`` [N] (exact law)."""
        f = F0_N + k_N_per_m * self.x_m
        return np.maximum(f, 0.0) if self.compression_only else f

    def moments(self, k_N_per_m: float, F0_N: float) -> NDArray[np.float64]:
        """The chosen moments with the spring ``(k, F0)`` ``(T, m)`` [N·m]."""
        return self.u_b + np.einsum("st,stm->tm", self.forces(k_N_per_m, F0_N), self.g)

    def value(self, objective: str, k_N_per_m: float, F0_N: float) -> float:
        """The exact (non-smooth) objective [N·m, or J for ``work``]."""
        return objective_of(objective, self.moments(k_N_per_m, F0_N), self.speed, self.dt_weights)


def objective_of(
    objective: str, u: NDArray[np.float64], speed: NDArray[np.float64], dt: NDArray[np.float64]
) -> float:
    """``rms``, ``peak`` or ``work`` of moments ``u`` ``(T, m)``."""
    if objective == "rms":
        return float(np.sqrt(np.mean(u**2)))
    if objective == "peak":
        return float(np.max(np.abs(u)))
    if objective == "work":
        return float(np.sum(dt[:, None] * np.maximum(u * speed, 0.0)))
    raise ParameterError(f"objective must be one of {OBJECTIVES}, however it is {objective!r}")


def design_problem(
    wm: WearerModel,
    motion: WearerMotion,
    loads: list[list[PointLoad]] | None,
    speed: NDArray[np.float64],
    columns: tuple[int, ...],
    bounds: DesignBounds,
    *,
    compression_only: bool = True,
    moments: tuple[NDArray[np.float64], dict[str, NDArray[np.float64]]] | None = None,
) -> WearerDesignProblem:
    """Collect ``u_b`` (:func:`wearer_moments` without spring), ``g_s`` (its slope per newton of
    CS force, :func:`spring_response`) and ``x_s``.

    Args:
        wm, motion: the combined model and its motion (closed along the frames).
        loads: per frame, the ground loads with the added bodies carried (unused, and may be
            ``None``, with ``moments``).
        speed: ``(T, n)`` the wearer's coordinate speeds (OpenSim order).
        columns: the chosen coordinates (indices into the wearer's coordinates).
        bounds: the design bounds.
        compression_only: the spring cannot pull.
        moments: ``u_b`` and ``g_s`` per side when already computed (the compiled route's
            :class:`~exo_pin.wearer.compiled_route.RouteResult` ``u_base``, ``u_slope``).
    """
    if not wm.legs:
        raise ParameterError("the spring design needs the device on the wearer (no legs found)")
    cols = list(columns)
    if moments is None:
        if loads is None:
            raise ParameterError("the spring design needs the ground loads or the moments")
        base, slope = wearer_moments(wm, motion, loads, None).u, spring_response(wm, motion)
    else:
        base, slope = moments
    g, x = [], []
    lo_s, hi_s = wm.params.stroke_m
    ok = True
    for s, leg in wm.legs.items():
        g.append(slope[s][:, cols])
        L = motion.q[:, leg.q_idx[3]]
        x.append(leg.L_ref_m - L)
        ok = ok and bool(np.all((L >= lo_s - 1e-12) & (L <= hi_s + 1e-12)))
    names = tuple(c.name for c in wm.human.coordinates)
    return WearerDesignProblem(
        time_s=np.asarray(motion.time_s, float),
        coordinates=tuple(names[i] for i in cols),
        u_b=base[:, cols],
        g=np.stack(g),
        x_m=np.stack(x),
        speed=np.asarray(speed, float)[:, cols],
        bounds=bounds,
        compression_only=compression_only,
        sides=tuple(wm.legs),
        a5_mm=float(wm.params.a5_mm),
        stroke_ok=ok,
    )


# --- the exact optimum ------------------------------------------------------------------------


@dataclass(frozen=True)
class _Piece:
    """One convex piece: ``u = y + A·z`` (z = (k [N/mm], F0)) subject to ``C·z ≤ d``."""

    A: NDArray[np.float64]  # (T·m, 2)
    y: NDArray[np.float64]  # (T·m,)
    C: NDArray[np.float64]
    d: NDArray[np.float64]


def _pieces(p: WearerDesignProblem) -> list[_Piece]:
    """The convex pieces of the design plane on which the spring law is affine."""
    b = p.bounds
    box_C = [[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]]
    box_d = [-b.k_min_N_per_m / _K_SCALE, b.k_max_N_per_m / _K_SCALE, -b.F0_min_N, b.F0_max_N]
    xs = p.x_m * _K_SCALE  # k in N/mm times x in m → N/mm·m; F = F0 + k_mm·xs
    box = (box_d[0] * -1, box_d[1], -box_d[2], box_d[3])
    y = p.u_b.ravel()
    x_min, x_max = float(p.x_m.min()), float(p.x_m.max())

    def piece(mask: NDArray[np.bool_], extra_C: list[list[float]], extra_d: list[float]) -> _Piece:
        a_k = np.einsum("st,stm->tm", xs * mask, p.g).ravel()
        a_f = np.einsum("st,stm->tm", mask.astype(float), p.g).ravel()
        # |F| ≤ F_max: the engaged force is largest at the largest x; a linear law also pulls.
        C = [*box_C, [x_max * _K_SCALE, 1.0], *extra_C]
        d = [*box_d, b.F_max_N, *extra_d]
        if not p.compression_only:
            C = [*C, [-x_min * _K_SCALE, -1.0]]
            d = [*d, b.F_max_N]
        Cn, dn = np.array(C), np.array(d)
        if p.limits:
            Cl, dl = limit_rows(p.limits, mask, xs)
            Cn, dn = prune(np.vstack([Cn, Cl]), np.concatenate([dn, dl]), box)
        return _Piece(np.stack([a_k, a_f], axis=1), y, Cn, dn)

    if not p.compression_only:
        return [piece(np.ones(p.x_m.shape, bool), [], [])]
    # Thresholds: between consecutive distinct x values ξ_j < ξ_{j+1}, samples with x ≤ ξ_j are
    # slack (F0 + k·ξ_j ≤ 0) and those with x ≥ ξ_{j+1} engaged (F0 + k·ξ_{j+1} ≥ 0).
    xi = np.unique(p.x_m)
    out = [piece(np.ones(p.x_m.shape, bool), [[-xi[0] * _K_SCALE, -1.0]], [0.0])]
    k_lo, k_hi = b.k_min_N_per_m / _K_SCALE, b.k_max_N_per_m / _K_SCALE
    for j in range(xi.size):
        # A piece is more than the trivial F ≡ 0 only if F0 + k·ξ_j < 0 somewhere in the box.
        if min(b.F0_min_N + k_lo * xi[j] * _K_SCALE, b.F0_min_N + k_hi * xi[j] * _K_SCALE) >= 0:
            continue
        C = [[xi[j] * _K_SCALE, 1.0]]
        d = [0.0]
        if j + 1 < xi.size:
            C.append([-xi[j + 1] * _K_SCALE, -1.0])
            d.append(0.0)
        out.append(piece(p.x_m > xi[j], C, d))
    return out


def _qp2(piece: _Piece) -> NDArray[np.float64] | None:
    """The exact minimiser of ``|y + A·z|²`` on the polygon ``C·z ≤ d`` (None if empty).

    A convex quadratic in two variables attains its minimum on a bounded polygon at the
    unconstrained minimiser, at the minimiser along an edge's line, or at a vertex: every
    candidate is computed in closed form (all at once), the best feasible one returned (the
    first in that order at a tie).
    """
    A, y, C, d = piece.A, piece.y, piece.C, piece.d
    H, g = A.T @ A, -A.T @ y
    cands = []
    if abs(np.linalg.det(H)) > 1e-14 * max(1.0, float(np.trace(H))) ** 2:
        cands.append(np.linalg.solve(H, g)[None])
    T = np.stack([-C[:, 1], C[:, 0]], axis=1)  # each edge's direction
    z0 = C * (d / np.einsum("ij,ij->i", C, C))[:, None]
    den = np.einsum("ij,jk,ik->i", T, H, T)
    on = den > 0
    if on.any():
        step = np.einsum("ij,ij->i", T[on], g - z0[on] @ H.T) / den[on]
        cands.append(z0[on] + T[on] * step[:, None])
    pairs = np.array(list(itertools.combinations(range(len(d)), 2)), dtype=np.intp)
    if len(pairs):
        M = C[pairs]
        regular = np.abs(np.linalg.det(M)) > 1e-12 * np.einsum("pij,pij->p", M, M)
        if regular.any():
            cands.append(np.linalg.solve(M[regular], d[pairs[regular]][..., None])[..., 0])
    if not cands:
        return None
    Z = np.concatenate(cands)
    feasible = np.all(Z @ C.T <= d + 1e-9 * (1.0 + np.abs(d)), axis=1)
    if not feasible.any():
        return None
    R = y[:, None] + A @ Z.T
    vals = np.where(feasible, np.einsum("nk,nk->k", R, R), np.inf)
    return np.asarray(Z[int(np.argmin(vals))], dtype=float)


def _lp(piece: _Piece, objective: str, p: WearerDesignProblem) -> NDArray[np.float64] | None:
    """The exact ``peak`` or ``work`` minimiser on one piece (a linear program, HiGHS)."""
    from scipy.optimize import linprog

    A, y = piece.A, piece.y
    n = y.size
    if objective == "peak":  # min s : −s ≤ y + A·z ≤ s
        c = np.array([0.0, 0.0, 1.0])
        one = np.ones((n, 1))
        A_ub = np.vstack([np.hstack([A, -one]), np.hstack([-A, -one])])
        b_ub = np.concatenate([-y, y])
        nz = 3
    else:  # min Σ w·t : t ≥ v⊙(y + A·z), t ≥ 0
        v = p.speed.ravel()
        w = np.repeat(p.dt_weights, p.speed.shape[1])
        c = np.concatenate([[0.0, 0.0], w])
        A_ub = np.hstack([v[:, None] * A, -np.eye(n)])
        b_ub = -v * y
        nz = 2 + n
    C_ext = np.hstack([piece.C, np.zeros((piece.C.shape[0], nz - 2))])
    res = linprog(
        c,
        A_ub=np.vstack([A_ub, C_ext]),
        b_ub=np.concatenate([b_ub, piece.d]),
        bounds=[(None, None)] * 2 + [(0, None)] * (nz - 2),
        method="highs",
    )
    return None if res.status != 0 else np.asarray(res.x[:2])


def exact_optimum(p: WearerDesignProblem, objective: str) -> tuple[float, float]:
    """The global optimum ``(k [N/m], F0 [N])`` of the exact (non-smooth) problem.

    Raises:
        ParameterError: an unknown objective, or no spring satisfies the bounds and ``F_max``.
    """
    if objective not in OBJECTIVES:
        raise ParameterError(f"objective must be one of {OBJECTIVES}, however it is {objective!r}")
    best, best_val = None, math.inf
    for piece in _pieces(p):
        z = _qp2(piece) if objective == "rms" else _lp(piece, objective, p)
        if z is None:
            continue
        val = p.value(objective, z[0] * _K_SCALE, z[1])
        if best is None or val < best_val - 1e-12 * abs(best_val):
            best, best_val = z, val
    if best is None:
        b = p.bounds
        raise ParameterError(
            "no spring satisfies the bounds, the force limit"
            + (f" and the limits ({', '.join(lim.name for lim in p.limits)})" if p.limits else "")
            + ": "
            f"k in [{b.k_min_N_per_m / 1000:g}, {b.k_max_N_per_m / 1000:g}] N/mm, "
            f"F0 in [{b.F0_min_N:g}, {b.F0_max_N:g}] N, |F| <= {b.F_max_N:g} N with the CS "
            f"compression in [{p.x_m.min() * 1000:.1f}, {p.x_m.max() * 1000:.1f}] mm"
        )
    k = float(np.clip(best[0] * _K_SCALE, p.bounds.k_min_N_per_m, p.bounds.k_max_N_per_m))
    return k + 0.0, float(np.clip(best[1], p.bounds.F0_min_N, p.bounds.F0_max_N)) + 0.0


def on_bounds(
    p: WearerDesignProblem, k_N_per_m: float, F0_N: float, rel: float = 1e-6
) -> list[str]:
    """The bounds of ``k``, ``F0`` and the force limit that the design ``(k, F0)`` sits on."""
    b = p.bounds
    out = []
    for name, val, lo, hi, scale in (
        ("k", k_N_per_m, b.k_min_N_per_m, b.k_max_N_per_m, b.k_max_N_per_m),
        ("F0", F0_N, b.F0_min_N, b.F0_max_N, max(abs(b.F0_min_N), abs(b.F0_max_N), 1.0)),
    ):
        if lo == hi:
            continue  # a fixed variable
        if abs(val - lo) <= rel * scale:
            out.append(f"{name}_min")
        if abs(val - hi) <= rel * scale:
            out.append(f"{name}_max")
    F = p.forces(k_N_per_m, F0_N)
    if np.max(np.abs(F)) >= b.F_max_N * (1 - rel):
        out.append("F_max")
    for lim in p.limits:
        if np.max(np.abs(limit_values(lim, F))) >= lim.limit * (1 - rel):
            out.append(lim.name)
    return out
