"""Numeric loop closure of any loaded :class:`~exo_pin.mechanism.model.Mechanism`, on Pinocchio.

- :func:`loop_residual` and :func:`loop_jacobian`: the in-plane position error of every loop
  (anchor a − anchor b, world frame) and its Jacobian ``J`` (``m × nv``).
- :func:`solve_closure`: the passive coordinates that close the loops for given actuated ones
  (Newton with a backtracking line search, warm-started, marching from the guess in small
  steps so that the solution stays on the guess's assembly branch).
- :func:`dependent_motion`: the null-space matrix ``G`` (``v = G·v_act``), the dependent
  velocities and the dependent accelerations with the drift term ``γ = J̇·v``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..errors import ClosureError, ParameterError, StrokeError
from .joints import is_prismatic
from .model import Mechanism

__all__ = [
    "ClosureSolution",
    "MotionSolution",
    "dependent_motion",
    "loop_drift",
    "loop_jacobian",
    "loop_residual",
    "solve_closure",
    "worst_loop_residual",
]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _anchor_ids(mech: Mechanism) -> list[tuple[int, int]]:
    return [(lp.frame_a_id, lp.frame_b_id) for lp in mech.loops]


def loop_residual(
    mech: Mechanism, q: ArrayLike, data: pin.Data | None = None
) -> NDArray[np.float64]:
    """In-plane position error of every loop at ``q`` [m], shape ``(2·n_loops,)``.

    Row ``2k + i`` is world axis ``plane_rows[i]`` of ``p_a − p_b`` for loop ``k``.
    """
    data = data if data is not None else mech.new_data()
    q = np.asarray(q, dtype=float)
    pin.forwardKinematics(mech.model, data, q)
    out = np.empty(mech.n_constraints)
    rows = list(mech.plane_rows)
    for k, (fa, fb) in enumerate(_anchor_ids(mech)):
        pa = pin.updateFramePlacement(mech.model, data, fa).translation
        pb = pin.updateFramePlacement(mech.model, data, fb).translation
        out[2 * k : 2 * k + 2] = (pa - pb)[rows]
    return out


def loop_jacobian(
    mech: Mechanism, q: ArrayLike, data: pin.Data | None = None
) -> NDArray[np.float64]:
    """Jacobian of :func:`loop_residual` with respect to ``v``, shape ``(2·n_loops, nv)``."""
    data = data if data is not None else mech.new_data()
    q = np.asarray(q, dtype=float)
    pin.computeJointJacobians(mech.model, data, q)
    pin.updateFramePlacements(mech.model, data)
    rows = list(mech.plane_rows)
    out = np.empty((mech.n_constraints, mech.model.nv))
    for k, (fa, fb) in enumerate(_anchor_ids(mech)):
        ja = pin.getFrameJacobian(mech.model, data, fa, _LWA)[:3]
        jb = pin.getFrameJacobian(mech.model, data, fb, _LWA)[:3]
        out[2 * k : 2 * k + 2] = (ja - jb)[rows]
    return out


@dataclass(frozen=True)
class ClosureSolution:
    """The assembled configuration and how the solve went.

    Attributes:
        q: all joint coordinates, shape ``(nq,)``.
        residual_norm_m: ``‖loop residual‖∞`` at ``q`` [m].
        iterations: Newton iterations used (all attempts).
    """

    q: NDArray[np.float64]
    residual_norm_m: float
    iterations: int


def _describe(mech: Mechanism, q_act: NDArray[np.float64]) -> dict[str, float]:
    return {name: float(np.degrees(v)) for name, v in zip(mech.actuated, q_act, strict=True)}


def _newton(
    mech: Mechanism, q: NDArray[np.float64], data: pin.Data, tol: float, max_iter: int
) -> tuple[NDArray[np.float64], float, int, bool]:
    pidx = mech.passive_idx
    r = loop_residual(mech, q, data)
    norm = float(np.max(np.abs(r)))
    for it in range(1, max_iter + 1):
        if norm <= tol:
            return q, norm, it - 1, True
        jp = loop_jacobian(mech, q, data)[:, pidx]
        try:
            step = np.linalg.solve(jp, -r)
        except np.linalg.LinAlgError:
            return q, norm, it, False
        t = 1.0
        while t > 1e-6:
            trial = q.copy()
            trial[pidx] += t * step
            r_trial = loop_residual(mech, trial, data)
            n_trial = float(np.max(np.abs(r_trial)))
            if n_trial < (1.0 - 1e-4 * t) * norm or n_trial <= tol:
                break
            t *= 0.5
        else:
            return q, norm, it, False
        q, r, norm = trial, r_trial, n_trial
    return q, norm, max_iter, norm <= tol


def solve_closure(
    mech: Mechanism,
    q_actuated: ArrayLike,
    q_guess: ArrayLike | None = None,
    *,
    tol_m: float = 1e-12,
    max_iter: int = 30,
    max_step_rad: float = 0.1,
    check_limits: bool = True,
    data: pin.Data | None = None,
) -> ClosureSolution:
    """Close the loops: the passive coordinates for given actuated ones.

    Args:
        mech: the mechanism.
        q_actuated: the actuated coordinates, in :attr:`Mechanism.actuated` order.
        q_guess: an assembled ``q`` to start from (warm start); default the reference
            assembly. The solution stays on the guess's assembly branch.
        tol_m: the largest admissible loop residual [m].
        max_iter: Newton iterations per continuation step.
        max_step_rad: the largest change of an actuated coordinate per continuation step.
        check_limits: raise when a passive prismatic joint ends outside its URDF limits (for
            the leg: the CS slide outside its stroke ``[l7, l6 + l7]``).
        data: a ``pin.Data`` to work in (allocated if omitted).

    Raises:
        ClosureError: no assembly was found on the way from the guess (the message names the
            actuated angles in degrees and the residual left).
    """
    data = data if data is not None else mech.new_data()
    q_act = np.asarray(q_actuated, dtype=float).reshape(-1)
    if q_act.shape != (len(mech.actuated),):
        raise ParameterError(
            f"expected {len(mech.actuated)} actuated coordinates, got {q_act.shape}"
        )
    aidx = mech.actuated_idx
    q = np.array(q_guess if q_guess is not None else mech.q_reference, dtype=float)
    # March the actuated coordinates from the guess in steps of at most max_step_rad, so that
    # Newton stays on the guess's assembly branch (a long jump can land on the other branch).
    a0 = q[aidx].copy()
    steps = max(1, int(np.ceil(np.max(np.abs(q_act - a0)) / max_step_rad)))
    total, norm, ok = 0, float("inf"), False
    for s in range(1, steps + 1):
        q[aidx] = a0 + (q_act - a0) * (s / steps)
        q, norm, iters, ok = _newton(mech, q, data, tol_m if s == steps else 1e-9, max_iter)
        total += iters
        if not ok:
            break
    if not ok:
        raise ClosureError(
            _describe(mech, q_act),
            f"Newton on the loop residual stalled at {norm * 1000:.3g} mm after {total} iterations "
            "(the loops have no assembly here, or it is singular)",
        )
    if check_limits:
        _check_limits(mech, q, q_act)
    return ClosureSolution(q=q, residual_norm_m=norm, iterations=total)


def _check_limits(mech: Mechanism, q: NDArray[np.float64], q_act: NDArray[np.float64]) -> None:
    """Passive prismatic joints must end inside their limits (revolute ones may wind)."""
    model = mech.model
    for name in mech.passive:
        if not is_prismatic(model.joints[model.getJointId(name)].shortname()):
            continue
        i = mech.idx_q(name)
        lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
        if not lo - 1e-12 <= q[i] <= hi + 1e-12:
            raise StrokeError(
                _describe(mech, q_act),
                f"the passive slide {name!r} would need {q[i] * 1000:.2f} mm, outside its stroke "
                f"[{lo * 1000:.2f}, {hi * 1000:.2f}] mm",
            )


@dataclass(frozen=True)
class MotionSolution:
    """Velocities and accelerations of every joint from the actuated ones.

    Attributes:
        G: null-space matrix, ``v = G·v_act``, shape ``(nv, n_act)``.
        v: all joint velocities, shape ``(nv,)``.
        a: all joint accelerations, shape ``(nv,)``.
        drift: ``γ = J̇·v``, the loop acceleration at ``a = 0``, shape ``(m,)`` [m/s²].
    """

    G: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]
    drift: NDArray[np.float64]


def loop_drift(
    mech: Mechanism, q: ArrayLike, v: ArrayLike, data: pin.Data | None = None
) -> NDArray[np.float64]:
    """``γ = J̇·v``: the in-plane relative classical acceleration of the anchors at ``a = 0``."""
    data = data if data is not None else mech.new_data()
    model = mech.model
    pin.forwardKinematics(
        model, data, np.asarray(q, float), np.asarray(v, float), np.zeros(model.nv)
    )
    rows = list(mech.plane_rows)
    out = np.empty(mech.n_constraints)
    for k, (fa, fb) in enumerate(_anchor_ids(mech)):
        aa = pin.getFrameClassicalAcceleration(model, data, fa, _LWA).linear
        ab = pin.getFrameClassicalAcceleration(model, data, fb, _LWA).linear
        out[2 * k : 2 * k + 2] = (aa - ab)[rows]
    return out


def dependent_motion(
    mech: Mechanism,
    q: ArrayLike,
    v_actuated: ArrayLike,
    a_actuated: ArrayLike,
    data: pin.Data | None = None,
) -> MotionSolution:
    """All joint velocities and accelerations of an assembled ``q`` from the actuated ones.

    ``J_p·v_p = −J_a·v_a`` and ``J_p·a_p = −J_a·a_a − γ``.

    Args:
        mech: the mechanism.
        q: an assembled configuration (see :func:`solve_closure`).
        v_actuated, a_actuated: actuated velocities and accelerations, in
            :attr:`Mechanism.actuated` order.
        data: a ``pin.Data`` to work in.
    """
    data = data if data is not None else mech.new_data()
    q = np.asarray(q, dtype=float)
    aidx, pidx = mech.actuated_idx, mech.passive_idx
    jac = loop_jacobian(mech, q, data)
    jp, ja = jac[:, pidx], jac[:, aidx]
    nv = mech.model.nv
    G = np.zeros((nv, len(aidx)))
    G[aidx, np.arange(len(aidx))] = 1.0
    G[pidx] = -np.linalg.solve(jp, ja)
    v = G @ np.asarray(v_actuated, dtype=float)
    drift = loop_drift(mech, q, v, data)
    a = np.zeros(nv)
    a[aidx] = np.asarray(a_actuated, dtype=float)
    a[pidx] = G[pidx] @ a[aidx] - np.linalg.solve(jp, drift)
    return MotionSolution(G=G, v=v, a=a, drift=drift)


def worst_loop_residual(mech: Mechanism, q: ArrayLike) -> float:
    """The largest ``‖loop residual‖∞`` over configurations ``q`` of shape ``(N, nq)`` [m]."""
    data = mech.new_data()
    rows = np.atleast_2d(np.asarray(q, dtype=float))
    return max(float(np.max(np.abs(loop_residual(mech, qi, data)))) for qi in rows)
