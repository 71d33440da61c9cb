"""The Hessians of inverse kinematics' marker cost, from sums over the markers of each body.

The cost ``½ Σᵢ sᵢ ‖pᵢ(q) − mᵢ‖²`` has the Hessian ``Σᵢ sᵢ Jᵢᵀ Jᵢ + Σᵢ fᵢ · ∂²pᵢ/∂q∂q``
(``fᵢ = sᵢ (pᵢ − mᵢ)``): Gauss–Newton's matrix and the residuals' curvature. A dof group ``g``
(:class:`~exo_pin.lab.ik_model.MarkerKinematics`: one coordinate's dofs that move the same
markers) with motion ``V_g = (v_g, ω_g)`` (velocity at the world origin, angular velocity)
moves a marker at ``p`` with ``J_g = v_g + ω_g × p``; a turn about a dof ``d`` before dof ``e``
on the marker's chain rotates the velocity ``e`` gives the point, so
``∂²p/∂q_d∂q_e = ω_d × J_e``. Over the markers a group moves, with the sums ``W = Σ sᵢ``,
``c = Σ sᵢ pᵢ``, ``S = Σ sᵢ pᵢ pᵢᵀ``, ``F = Σ fᵢ``, ``M = Σ pᵢ fᵢᵀ``:

    Σᵢ sᵢ J_g · J_h = V_g · Z_h,  Z_h = (W v_h + ω_h × c,  c × v_h + (tr S − S) ω_h),
    Σᵢ fᵢ · ∂²pᵢ/∂q_g∂q_h = ω_g · Y_h,  Y_h = v_h × F + (M − tr M) ω_h,

with the sums over the markers ``h`` moves (a subset of those ``g`` moves; for the curvature,
``g``'s dofs before ``h``'s). Within a group of several dofs the curvature takes their order
(``Σ_{d before e} s_d s_e (ω_d · Y_e − ω_e · Y_d)`` more), and a dof that follows its
coordinate through a function ``φ`` adds ``φ'' g_d`` (its gradient ``g_d = V_d · (F, Σ p × f)``).
The sums are formed per body from the markers' fixed locations ``lᵢ`` (``pᵢ = o + R lᵢ``): the
weights and the measured positions enter only through per-frame sums taken once
(:meth:`MarkerHessians.frame_sums`). The tests compare both matrices with ``JᵀJ`` and with the
finite differences of the gradient.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["FrameSums", "MarkerHessians"]


class FrameSums(NamedTuple):
    """Per frame and body (T, K, ...) over the body's markers (``l`` in the body's joint
    frame, ``m`` measured): ``W = Σ s``, ``local = [Σ s l lᵀ | Σ s l mᵀ | Σ s l]`` (T, K, 3, 7)
    and ``sm = Σ s m``."""

    W: np.ndarray
    local: np.ndarray
    sm: np.ndarray

    def take(self, idx: np.ndarray) -> FrameSums:
        return FrameSums(*(x[idx] for x in self))


class MarkerHessians:
    """The two Hessians over the coordinates for one set of markers.

    Args:
        slot: (M,) each marker's body (its joint's slot, 0..K−1); location: (M, 3) the
            marker in that joint's frame [m].
        gmask: (M, G) 1.0 where group g moves the marker.
        starts: (G,) each group's first dof (dofs group after group, D in all).
        before: (D, D) True where dof d supports dof e (or is it).
        group_coordinate: (G,) each group's coordinate; n: the number of coordinates.
        curved: (D,) whether the dof follows its coordinate through a function.
        turning: (D,) whether the dof is a rotation (else a slide).

    ``known`` is False when the groups' order is not a chain where they share markers (the
    curvature would need each dof's motion): then only Gauss–Newton applies.
    """

    def __init__(
        self,
        slot: np.ndarray,
        location: np.ndarray,
        gmask: np.ndarray,
        starts: np.ndarray,
        before: np.ndarray,
        group_coordinate: np.ndarray,
        n: int,
        curved: np.ndarray,
        turning: np.ndarray,
    ) -> None:
        M, G = gmask.shape
        K, D = int(slot.max()) + 1, len(before)
        self.location, self.n = location, n
        self.onehot = np.zeros((M, K))
        self.onehot[np.arange(M), slot] = 1.0
        # constant factors of the per-frame sums: l lᵀ per body (M, 9K), l per body (3K, M)
        ll = (location[:, :, None] * location[:, None, :]).reshape(M, 9)
        self._ll = (ll[:, :, None] * self.onehot[:, None, :]).reshape(M, 9 * K)
        self._lb = (self.onehot.T[:, None, :] * location.T[None]).reshape(3 * K, M)
        self.bmask = (self.onehot.T @ gmask > 0).astype(float)  # (K, G)
        moved = (self.bmask.T > 0).astype(int)  # (G, K)
        size = np.diff([*starts.tolist(), D])
        count = np.add.reduceat(np.add.reduceat(before.astype(int), starts, 0), starts, 1)
        precede = (count == size[:, None] * size[None, :]) & ~np.eye(G, dtype=bool)
        share = (moved @ moved.T > 0) & ~np.eye(G, dtype=bool)
        within = (1 - moved) @ moved.T == 0  # [g, h]: h's markers among g's
        equal = within & within.T
        upper = np.triu(np.ones((G, G), dtype=bool), 1)
        self.gn = ((share & within & (~equal | upper)) | np.eye(G, dtype=bool)).astype(float)
        self.curv = ((share & precede) | np.eye(G, dtype=bool)).astype(float)
        # every two groups that share markers in an order (a chain), the wider one first
        self.known = bool(np.all(~share | (precede != precede.T)))
        self.known &= bool(np.all(~(share & within & ~equal) | precede))
        group_of = np.repeat(np.arange(G), size)
        same = group_of[:, None] == group_of[None, :]
        self.known &= bool(np.all(~same | before | before.T))  # a group's dofs in a chain
        d, e = np.nonzero(same & before & ~np.eye(D, dtype=bool))
        keep = turning[d] | turning[e]  # two slides commute
        self.pair_d, self.pair_e, self.pair_g = d[keep], e[keep], group_of[d[keep]]
        self.pair_to_group = np.eye(G)[self.pair_g]  # (pairs, G)
        self.bend_d = np.nonzero(curved)[0]
        self.bend_g = group_of[self.bend_d]
        self.bend_to_group = np.eye(G)[self.bend_g]
        self.coord = np.zeros((G, n))
        self.coord[np.arange(G), group_coordinate] = 1.0
        self.plain = bool(np.array_equal(group_coordinate, np.arange(n)))

    def frame_sums(self, measured: np.ndarray, s: np.ndarray) -> FrameSums:
        """The per-frame sums of ``measured`` (T, M, 3) [m] with weights ``s`` (T, M)."""
        T, B = len(s), self.onehot
        K = B.shape[1]
        sm = s[:, :, None] * measured  # (T, M, 3)
        local = np.empty((T, K, 3, 7))
        local[..., :3] = (s @ self._ll).reshape(T, 9, K).transpose(0, 2, 1).reshape(T, K, 3, 3)
        local[..., 3:6] = (self._lb @ sm).reshape(T, K, 3, 3)
        local[..., 6] = (
            (s @ (self.location[:, :, None] * B[:, None, :]).reshape(-1, 3 * K))
            .reshape(T, 3, K)
            .transpose(0, 2, 1)
        )
        return FrameSums(s @ B, local, (sm.transpose(0, 2, 1) @ B).transpose(0, 2, 1))

    def at(
        self,
        R: np.ndarray,
        o: np.ndarray,
        V: np.ndarray,
        dofs: np.ndarray,
        slopes: np.ndarray,
        bends: np.ndarray,
        sums: FrameSums,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Gauss–Newton's ``Σᵢ sᵢ Jᵢᵀ Jᵢ`` and the exact Hessian, (F, n, n) each.

        Args:
            R, o: (F, K, 3, 3), (F, K, 3) the bodies' joints' orientations and origins.
            V: (F, 6, G) the groups' motions; dofs: (F, 6, D) the dofs' (per unit dof rate).
            slopes, bends: (F, D) each dof's ``φ'`` and ``φ''``.
            sums: :meth:`frame_sums` at the same frames.
        """
        F = len(R)
        W, local, sm = sums
        # per body: W, c = Σ s p, F = Σ f, S = Σ s p pᵀ, M = Σ p fᵀ (p = o + R l)
        rotated = R @ local  # R Σ s l lᵀ, R Σ s l mᵀ, R Σ s l
        Ra = rotated[..., 6]
        body = np.empty((F, R.shape[1], 25))
        body[..., 0] = W
        c = body[..., 1:4]
        np.multiply(W[..., None], o, out=c)
        c += Ra
        np.subtract(c, sm, out=body[..., 4:7])
        S = body[..., 7:16].reshape(F, -1, 3, 3)
        np.matmul(rotated[..., :3], R.transpose(0, 1, 3, 2), out=S)
        oc = o[..., :, None] * (Ra + 0.5 * W[..., None] * o)[..., None, :]
        S += oc
        S += oc.transpose(0, 1, 3, 2)
        np.subtract(S, o[..., :, None] * sm[..., None, :], out=body[..., 16:25].reshape(S.shape))
        body[..., 16:25].reshape(S.shape)[...] -= rotated[..., 3:6]
        sums_g = body.transpose(0, 2, 1) @ self.bmask  # (F, 25, G)
        W, c, Fg = sums_g[:, 0], sums_g[:, 1:4], sums_g[:, 4:7]
        SM = sums_g[:, 7:25].reshape(F, 6, 3, -1)  # S's rows, then M's
        v, w = V[:, :3], V[:, 3:]
        SMw = np.einsum("tabg,tbg->tag", SM, w)
        trace_S = SM[:, 0, 0] + SM[:, 1, 1] + SM[:, 2, 2]
        trace_M = SM[:, 3, 0] + SM[:, 4, 1] + SM[:, 5, 2]
        Z = np.empty_like(V)
        Z[:, :3] = W[:, None] * v + _cross(w, c)
        Z[:, 3:] = _cross(c, v) + trace_S[:, None] * w - SMw[:, :3]
        Y = _cross(v, Fg) + SMw[:, 3:] - trace_M[:, None] * w
        H = _symmetric((V.transpose(0, 2, 1) @ Z) * self.gn)
        K = (w.transpose(0, 2, 1) @ Y) * self.curv
        wrench = np.empty((F, 6, Fg.shape[2]))  # (Σ f, Σ p × f) per group
        wrench[:, :3] = Fg
        M = SM[:, 3:]
        wrench[:, 3] = M[:, 1, 2] - M[:, 2, 1]
        wrench[:, 4] = M[:, 2, 0] - M[:, 0, 2]
        wrench[:, 5] = M[:, 0, 1] - M[:, 1, 0]
        K = _symmetric(K)
        diag = np.zeros((F, K.shape[1]))
        if self.pair_d.size:  # the order of a group's dofs: the wrench on the twists' bracket
            d, e = self.pair_d, self.pair_e
            P = len(d)
            w_d, w_e = dofs[:, 3:, d], dofs[:, 3:, e]
            a = np.concatenate([w_d, w_e, w_d], axis=2)
            b = np.concatenate([dofs[:, :3, e], dofs[:, :3, d], w_e], axis=2)
            c = _cross(a, b)  # ω_d × v_e, ω_e × v_d, ω_d × ω_e
            Wp = wrench[:, :, self.pair_g]
            term = np.einsum("tap,tap->tp", c[:, :, :P] - c[:, :, P : 2 * P], Wp[:, :3])
            term += np.einsum("tap,tap->tp", c[:, :, 2 * P :], Wp[:, 3:])
            diag += (term * slopes[:, d] * slopes[:, e]) @ self.pair_to_group
        if self.bend_d.size:  # φ'' times the dof's gradient
            d = self.bend_d
            grad = np.einsum("tap,tap->tp", dofs[:, :, d], wrench[:, :, self.bend_g])
            diag += (bends[:, d] * grad) @ self.bend_to_group
        K[:, np.arange(K.shape[1]), np.arange(K.shape[1])] += diag
        K += H
        if self.plain:
            return H, K
        E = self.coord
        return E.T @ H @ E, E.T @ K @ E


def _symmetric(A: np.ndarray) -> np.ndarray:
    """The symmetric matrices whose upper parts (with the diagonal) are A's nonzero entries."""
    out = A + A.transpose(0, 2, 1)
    idx = np.arange(A.shape[1])
    out[:, idx, idx] = A[:, idx, idx]
    return out


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a × b`` over axis 1 of (T, 3, ...) arrays."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out
