"""The least squares of inverse kinematics, solved for many frames at once.

For frames ``t`` the unknowns are the free coordinates ``x_t`` (neither locked nor the
dependent of a coupler); the residuals are the seen markers' errors scaled by
``sqrt(wᵢ / Σ_seen w)`` and the coordinate tasks' ``sqrt(wⱼ) (qⱼ − vⱼ(t))``, so that half the
squared norm is OpenSim's assembler goal. :class:`Frames` runs Levenberg–Marquardt on every
frame of a set together (one batched kinematics evaluation per iteration, the gradient ``Jᵀr``
and the matrix of the step formed per frame), clamped coordinates held in their range by
projection, each frame stopping when its step is below the accuracy. The matrix is
Gauss–Newton's ``JᵀJ`` far from the minimum and the exact Hessian (``JᵀJ`` plus the residuals'
curvature, :mod:`exo_pin.lab.ik_hessian`) once a frame's steps are below :data:`NEWTON` or it
starts next to solved frames (:data:`NEAR`): Newton's steps gain digits quadratically where
Gauss–Newton's gain about one a step on these residuals (markers a centimetre off).

:meth:`Frames.solve_all` orders the frames so that most start next to solved ones: first
every :data:`CHAIN`-th frame, together, from the model's default pose (as OpenSim's tool
assembles its first frame); then, level after level (:data:`LEVELS`, then every frame), the
frames in between, all at once, each from the cubic through the solved frames around it
(:func:`between`). A level does not wait for its slowest frames: once all its steps are below
:data:`SETTLED`, the next level starts from where they are, and the frames not yet at the
accuracy go on in its batch (fewer sequential evaluations, each one batched). The order matters
only through the starts: each frame ends at the minimum next to its start, to the accuracy.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..human.osim import HumanModel
from .ik_model import MarkerKinematics

__all__ = [
    "CHAIN",
    "CHORD",
    "LEVELS",
    "MAX_ITERATIONS",
    "NEAR",
    "NEWTON",
    "SETTLED",
    "Frames",
    "between",
]

MAX_ITERATIONS = 100
NEWTON = 0.1
"""A frame takes Newton's steps (the exact Hessian, where positive definite) once a step of its
solve is below this [rad or m]; farther, Gauss–Newton's (``JᵀJ``), which the residuals'
curvature would mislead."""
NEAR = 4
"""Frames that start between solved frames at most this many frames apart take Newton's steps
from the start."""
CHORD = 1e-2
"""A frame whose last step is below this [rad or m] keeps its ``JᵀJ`` and updates only the
gradient ``Jᵀr`` (the minimum is where the gradient vanishes; the curvature barely changes
over such steps)."""
CHAIN = 8
"""Frames between the ones solved first (from the default pose)."""
LEVELS = (2,)
"""The strides of the levels of frames solved together after them (then every frame)."""
SETTLED = 3e-3
"""A level's frames start the next level's when every last step is below this [rad or m]: the
ones not yet at the accuracy go on in the next level's batch, from where they are."""


def _definite(N: np.ndarray) -> np.ndarray:
    """Whether each of the matrices N (F, nf, nf) is positive definite."""
    try:
        np.linalg.cholesky(N)
        return np.ones(len(N), dtype=bool)
    except np.linalg.LinAlgError:
        out = np.ones(len(N), dtype=bool)
        for k in range(len(N)):
            try:
                np.linalg.cholesky(N[k])
            except np.linalg.LinAlgError:
                out[k] = False
        return out


class Frames:
    """The IK problem of T frames.

    Args:
        hm: the model.
        kin: the markers in use, placed.
        measured: (T, M, 3) marker positions [m], NaN where not seen.
        weights: (M,) the markers' weights.
        tasks: (coordinate, weight, value of time) per coordinate task.
        times: (T,) the frames' times [s].
        newton: take Newton's steps where they apply (False: Gauss–Newton's only).
    """

    def __init__(
        self,
        hm: HumanModel,
        kin: MarkerKinematics,
        measured: np.ndarray,
        weights: np.ndarray,
        tasks: Sequence[tuple[str, float, Callable[[np.ndarray], np.ndarray]]],
        times: np.ndarray,
        newton: bool = True,
    ) -> None:
        coords = hm.coordinates
        self.hm, self.kin, self.n = hm, kin, hm.n
        self.dependent = [(hm.index(c.dependent), hm.index(c.independent), c) for c in hm.couplers]
        dep = {i for i, _, _ in self.dependent}
        self.free = [i for i, c in enumerate(coords) if i not in dep and not c.locked]
        free = self.free
        self.lo = np.array([coords[i].range[0] if coords[i].clamped else -np.inf for i in free])
        self.hi = np.array([coords[i].range[1] if coords[i].clamped else np.inf for i in free])
        self.bounded = bool(np.isfinite(self.lo).any() or np.isfinite(self.hi).any())
        self.q0 = np.array([c.default_value for c in coords])  # locked ones stay here
        self.seen = np.all(np.isfinite(measured), axis=2)  # (T, M)
        self.measured = np.where(self.seen[:, :, None], measured, 0.0)
        wt = np.where(self.seen, weights[None, :], 0.0)
        total = wt.sum(axis=1, keepdims=True)
        self.weight = np.divide(wt, total, out=np.zeros_like(wt), where=total > 0)
        self.sw = np.sqrt(self.weight)
        active = [(hm.index(name), wt, f) for name, wt, f in tasks if wt > 0]
        self.task_index = np.array([i for i, _, _ in active], dtype=int)
        self.task_sqrt_w = np.sqrt(np.array([w for _, w, _ in active]))
        # the Jacobian's columns the markers need: the free coordinates' (or all, through ∂q/∂x)
        self.columns = np.array(free if not self.dependent else range(self.n), dtype=int)
        rows = np.zeros((len(active), len(self.columns)))  # ∂(task residual)/∂(those columns)
        where = {c: k for k, c in enumerate(self.columns.tolist())}
        for k, i in enumerate(self.task_index.tolist()):
            if i in where:
                rows[k, where[i]] = self.task_sqrt_w[k]
        self.task_rows = rows
        self.task_H = rows.T @ rows
        hs = kin.hessians if newton else None
        self.newton = hs is not None
        """Whether Newton steps (the exact Hessian) are taken, else Gauss–Newton ones."""
        self.sums = hs.frame_sums(self.measured, self.weight) if hs is not None else None
        self.task_value = (
            np.column_stack([f(times) for _, _, f in active])
            if active
            else np.zeros((len(times), 0))
        )

    def expand(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """All coordinates (T, n) from the free ones (T, nf), and ∂q/∂x (T, n, nf) (None: a
        plain selection of the free columns)."""
        Q = np.tile(self.q0, (len(X), 1))
        Q[:, self.free] = X
        if not self.dependent:
            return Q, None
        S = np.zeros((len(X), self.n, len(self.free)))
        S[:, self.free, range(len(self.free))] = 1.0
        for i, j, c in self.dependent:
            Q[:, i] = c.value(Q[:, j])
            S[:, i] = (c.scale * c.function.d1(Q[:, j]))[:, None] * S[:, j]
        return Q, S

    def residuals(self, X: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Residuals (F, R) and marker positions (F, M, 3) of frames ``idx`` at X (F, nf)."""
        Q, _ = self.expand(X)
        P = self.kin.batch(Q, jacobians=False)[0]
        r = ((P - self.measured[idx]) * self.sw[idx][:, :, None]).reshape(len(idx), -1)
        if self.task_sqrt_w.size:
            r_tasks = self.task_sqrt_w * (Q[:, self.task_index] - self.task_value[idx])
            r = np.concatenate([r, r_tasks], axis=1)
        return r, P

    def linearise(
        self,
        X: np.ndarray,
        idx: np.ndarray,
        full: np.ndarray | None = None,
        exact: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Frames ``idx`` at free coordinates X (F, nf): half the squared residuals (F,),
        ``Jᵀr`` (F, nf) and, for the frames ``full`` (a mask; all when None), ``JᵀJ`` and,
        if ``exact`` (and the model allows, :attr:`newton`), the exact Hessian (``JᵀJ`` plus
        the residuals' curvature, :class:`~exo_pin.lab.ik_hessian.MarkerHessians`; else
        ``JᵀJ`` again)."""
        Q, S = self.expand(X)
        placed = self.kin.placed(Q)
        cost, g = self.kin.gradient(Q, self.measured[idx], self.weight[idx], self.columns, placed)
        full = np.ones(len(idx), dtype=bool) if full is None else full
        nc = len(self.columns)
        H = N = np.zeros((0, nc, nc))
        exact = exact and self.sums is not None and bool(full.any())
        if exact:
            sub = placed if full.all() else placed.take(full)
            assert self.sums is not None and self.kin.hessians is not None
            H, N = sub.hessians(self.kin.hessians, self.sums.take(idx[full]))
            if S is None and len(self.columns) < self.n:  # the free coordinates' block
                c = self.columns
                H, N = H[:, c][:, :, c], N[:, c][:, :, c]
        elif full.any():
            sub = placed if full.all() else placed.take(full)
            sw = self.sw[idx[full]]
            J = self.kin.batch(Q[full], columns=self.columns, scale=sw, placed=sub)[1]
            assert J is not None
            J = J.reshape(len(J), -1, nc)
            H = N = J.transpose(0, 2, 1) @ J
        if self.task_sqrt_w.size:
            r_tasks = self.task_sqrt_w * (Q[:, self.task_index] - self.task_value[idx])
            H, N = H + self.task_H, N + self.task_H
            g = g + r_tasks @ self.task_rows
            cost = cost + 0.5 * np.sum(r_tasks**2, axis=1)
        if S is not None:
            Sf = S[full]
            H = Sf.transpose(0, 2, 1) @ H @ Sf
            if exact:
                N = Sf.transpose(0, 2, 1) @ N @ Sf + self._coupled_curvature(Q[full], Sf, g[full])
            else:
                N = H
            g = (S.transpose(0, 2, 1) @ g[:, :, None])[:, :, 0]
        return cost, g, H, N

    def _coupled_curvature(self, Q: np.ndarray, S: np.ndarray, g: np.ndarray) -> np.ndarray:
        """``Σᵢ gᵢ ∂²qᵢ/∂x∂x`` (F, nf, nf) over the couplers' dependent coordinates, g (F, n) the
        gradient over all coordinates, S = ∂q/∂x (F, n, nf)."""
        out = np.zeros((len(Q), S.shape[2], S.shape[2]))
        bend: dict[int, np.ndarray] = {}  # ∂²qᵢ/∂x∂x of the dependent ones
        for i, j, c in self.dependent:
            d1, d2 = c.scale * c.function.d1(Q[:, j]), c.scale * c.function.d2(Q[:, j])
            b = d2[:, None, None] * S[:, j, :, None] * S[:, j, None, :]
            if j in bend:
                b = b + d1[:, None, None] * bend[j]
            bend[i] = b
            out += g[:, i, None, None] * b
        return out

    def solve(
        self,
        X: np.ndarray,
        idx: np.ndarray,
        tol: float,
        max_iterations: int = MAX_ITERATIONS,
        settled: float = 0.0,
        near: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Levenberg–Marquardt on frames ``idx`` from X (F, nf), all frames together, until
        every frame's step is below ``tol`` (or, with ``settled``, until every last step is
        below ``settled``: the frames not yet below ``tol`` are then left where they are);
        ``near``: the starts are close to the minima (Newton's steps from the first).

        Returns:
            (X, iterations (F,), last step (F,), JᵀJ (F, nf, nf) at the solution's last
            linearisation).
        """
        bounded = self.bounded
        X = np.clip(X, self.lo, self.hi) if bounded else X.copy()
        F, nf = X.shape
        cost, g_all, H_all, N_all = self.linearise(X, idx, exact=near)
        mu = np.full(F, 1e-8)
        its = np.zeros(F, dtype=int)
        last = np.full(F, np.inf)
        close = np.full(F, near and self.newton)  # Newton's steps (else Gauss–Newton's)
        todo = np.arange(F)
        eye = np.eye(nf)
        for _ in range(max_iterations):
            if not todo.size or last[todo].max() < settled:
                break
            its[todo] += 1
            H, g, x = H_all[todo], g_all[todo], X[todo]
            newton = np.nonzero(close[todo])[0]
            if newton.size:  # Newton's step where its matrix is positive definite
                N = N_all[todo[newton]]
                ok = _definite(N)
                H[newton[ok]] = N[ok]
            held = ((x <= self.lo) & (g > 0)) | ((x >= self.hi) & (g < 0)) if bounded else None
            if held is not None and held.any():  # held by a bound
                keep = (~held).astype(float)
                H = H * keep[:, :, None] * keep[:, None, :] + eye * (1.0 - keep)[:, None, :]
                g = g * keep
            diag = np.diagonal(H, axis1=1, axis2=2)
            A = H + (mu[todo, None] * (diag + 1e-12))[:, :, None] * eye
            step = -np.linalg.solve(A, g[:, :, None])[:, :, 0]
            x_new = np.clip(x + step, self.lo, self.hi) if bounded else x + step
            dx = np.max(np.abs(x_new - x), axis=1, initial=0.0)
            last[todo] = dx
            close[todo] |= self.newton & (dx < NEWTON)
            done = dx < tol  # converged: the step is below the accuracy, take it
            X[todo[done]] = x_new[done]
            go = todo[~done]
            if not go.size:
                break
            x_go = x_new[~done]
            far = dx[~done] >= CHORD  # the others keep their matrices from the last full update
            exact = bool(np.any(dx[~done][far] < NEWTON))
            c_new, g_new, H_far, N_far = self.linearise(x_go, idx[go], far, exact)
            H_new, N_new = H_all[go], N_all[go]
            H_new[far], N_new[far] = H_far, N_far
            better = c_new <= cost[go]
            up = go[better]
            X[up], H_all[up], N_all[up], g_all[up], cost[up] = (
                x_go[better],
                H_new[better],
                N_new[better],
                g_new[better],
                c_new[better],
            )
            mu[up] = np.maximum(mu[up] / 10.0, 1e-12)
            mu[go[~better]] *= 10.0
            todo = go
        return X, its, last, H_all

    def solve_all(
        self,
        x0: np.ndarray,
        tol: float,
        chain: int = CHAIN,
        levels: Sequence[int] = LEVELS,
        settled: float = SETTLED,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every frame solved to ``tol`` (see the module text), the first ones from ``x0``
        (nf,). A level's frames not yet at ``tol`` when all its steps are below ``settled``
        go on in the next level's batch (0: each level solved to ``tol`` before the next).
        Returns (X (T, nf), iterations (T,), last step (T,), JᵀJ (T, nf, nf))."""
        T, nf = len(self.seen), len(self.free)
        X = np.empty((T, nf))
        its = np.zeros(T, dtype=int)
        steps = np.full(T, np.inf)
        H = np.zeros((T, nf, nf))
        started = np.zeros(T, dtype=bool)

        def run(idx: np.ndarray, start: np.ndarray, final: bool, near: bool) -> None:
            going = np.nonzero(started & (steps >= tol))[0]  # left settled by the last level
            idx, start = np.concatenate([idx, going]), np.concatenate([start, X[going]])
            X[idx], n, steps[idx], H[idx] = self.solve(
                start, idx, tol, settled=0.0 if final else settled, near=near
            )
            its[idx] += n
            started[idx] = True

        frame = np.arange(T)
        coarse = frame[::chain]
        strides = [s for s in (*levels, 1) if np.any((frame % s == 0) & (frame % chain != 0))]
        run(coarse, np.repeat(x0[None], len(coarse), axis=0), not strides, False)
        spacing = chain
        for k, stride in enumerate(strides):  # each level brings new frames
            idx = np.nonzero(~started & (frame % stride == 0))[0]
            start = between(X, np.nonzero(started)[0], idx)
            run(idx, start, k == len(strides) - 1, spacing <= NEAR)
            spacing = stride
        return X, its, steps, H


def between(X: np.ndarray, known: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Starts for frames ``idx`` from the solved frames ``known`` (sorted, frame 0 first): the
    cubic through the two solved frames either side, or the line between the two around it
    near the ends, or the last solved frame beyond them."""
    at = np.searchsorted(known, idx)  # known[at - 1] < idx < known[at]
    n = len(known)
    a, b = known[at - 1], known[np.minimum(at, n - 1)]
    u = np.where(b > idx, (idx - a) / np.maximum(b - a, 1), 0.0)[:, None]
    out = (1.0 - u) * X[a] + u * X[b]
    cubic = (at >= 2) & (at + 1 < n)
    if cubic.any():
        k = at[cubic]
        nodes = np.stack([known[k - 2], known[k - 1], known[k], known[k + 1]], axis=1)  # (F, 4)
        t = idx[cubic].astype(float)[:, None]
        L = np.ones((len(k), 4))  # Lagrange weights
        for i in range(4):
            for j in range(4):
                if i != j:
                    L[:, i] *= (t[:, 0] - nodes[:, j]) / (nodes[:, i] - nodes[:, j])
        out[cubic] = np.einsum("fi,fik->fk", L, X[nodes])
    return out
