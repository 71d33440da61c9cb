"""Kinematics and inverse dynamics of a Pinocchio tree over many configurations at once.

For any ``pin.Model`` whose joints all have one degree of freedom (revolute or prismatic, about
any axis; OpenSim's wearers and the leg are such models), the quantities the closed-chain routes
need are computed for ``T`` states in one pass of NumPy arrays over the joints instead of ``T``
calls into Pinocchio: joint and frame placements, the world-aligned linear Jacobian of frames,
frame velocities and classical accelerations, and RNEA with external forces. Everything is in
world axes; a body's twist is kept as the angular velocity ``ω`` and the velocity ``ṗ`` of its
joint's origin (and the same for accelerations), which is what these outputs ask for.

The results equal Pinocchio's (``forwardKinematics``, ``getFrameJacobian`` and
``getFrameVelocity`` / ``getFrameClassicalAcceleration`` in ``LOCAL_WORLD_ALIGNED``, ``rnea``
with ``fext``) to rounding; the tests compare them on random states of several models.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..errors import ParameterError

__all__ = ["TreeBatch", "TreeKinematics", "rnea_frames"]

Array = NDArray[np.float64]

_CACHE: OrderedDict[int, tuple[pin.Model, TreeBatch]] = OrderedDict()
_CACHE_SIZE = 16


def _cross(a: Array, b: Array) -> Array:
    """``a × b`` over the last axis (np.cross's formula, without its overhead)."""
    shape = a.shape if a.shape == b.shape else np.broadcast_shapes(a.shape, b.shape)
    out = np.empty(shape)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    np.subtract(a1 * b2, a2 * b1, out=out[..., 0])
    np.subtract(a2 * b0, a0 * b2, out=out[..., 1])
    np.subtract(a0 * b1, a1 * b0, out=out[..., 2])
    return out


def _skew(u: Array) -> Array:
    """``[u]×``, the matrix of ``x ↦ u × x``."""
    return np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])


@dataclass(frozen=True)
class TreeKinematics:
    """Joint placements (and, if asked, motion) of ``T`` states, world axes.

    Attributes:
        R: ``(T, njoints, 3, 3)`` joint orientations; ``p``: ``(T, njoints, 3)`` origins.
        w: ``(T, njoints, 3)`` each joint's axis in world.
        omega, pd: angular velocity and velocity of the joint origin, ``(T, njoints, 3)``
            (``None`` without velocities).
        alpha, pdd: angular acceleration and classical acceleration of the origin.
    """

    R: Array
    p: Array
    w: Array
    omega: Array | None = None
    pd: Array | None = None
    alpha: Array | None = None
    pdd: Array | None = None


class TreeBatch:
    """The joint tree of ``model`` for batched evaluation (see the module text).

    Raises:
        ParameterError: a joint is not a one-dof revolute or prismatic joint.
    """

    def __init__(self, model: pin.Model) -> None:
        data = model.createData()
        pin.forwardKinematics(model, data, pin.neutral(model))
        n = model.njoints
        self.model = model
        self.parents = [int(model.parents[i]) for i in range(n)]
        self.idx_q = np.zeros(n, dtype=np.intp)
        self.idx_v = np.zeros(n, dtype=np.intp)
        self.axis = np.zeros((n, 3))
        self.revolute = np.zeros(n, dtype=bool)
        for i in range(1, n):
            j = model.joints[i]
            S = np.asarray(data.joints[i].S).ravel()
            if j.nq != 1 or j.nv != 1 or (S[:3].any() and S[3:].any()):
                raise ParameterError(
                    f"joint {model.names[i]!r} ({j.shortname()}) is not a one-dof revolute or "
                    "prismatic joint: the batched route handles only those"
                )
            self.idx_q[i], self.idx_v[i] = j.idx_q, j.idx_v
            self.revolute[i] = not S[:3].any()
            self.axis[i] = S[3:] if self.revolute[i] else S[:3]
        self._skew = np.array([_skew(u) for u in self.axis])
        self._skew2 = self._skew @ self._skew
        self.place_R = np.array([np.asarray(model.jointPlacements[i].rotation) for i in range(n)])
        self.place_p = np.array(
            [np.asarray(model.jointPlacements[i].translation) for i in range(n)]
        )
        self._unrotated = [bool(np.array_equal(P, np.eye(3))) for P in self.place_R]
        self._unmoved = [not np.any(t) for t in self.place_p]
        unit = [np.nonzero(a)[0] for a in self.axis]  # +x, +y or +z: the column's index
        self._along = [
            int(u[0]) if len(u) == 1 and a[u[0]] == 1.0 else -1
            for u, a in zip(unit, self.axis, strict=True)
        ]
        self.mass = np.array([model.inertias[i].mass for i in range(n)])
        self.com = np.array([np.asarray(model.inertias[i].lever) for i in range(n)])
        self.inertia = np.array([np.asarray(model.inertias[i].inertia) for i in range(n)])
        self.gravity = np.asarray(model.gravity.linear, dtype=float).copy()
        frames = list(model.frames)  # each frame's joint and placement, read once
        self.frame_joint = [int(f.parentJoint) for f in frames]
        self.frame_R = np.array([np.asarray(f.placement.rotation) for f in frames])
        self.frame_t = np.array([np.asarray(f.placement.translation) for f in frames])
        self._parent_idx = np.array([max(k, 0) for k in self.parents], dtype=np.intp)

    @classmethod
    def of(cls, model: pin.Model) -> TreeBatch:
        """The batched tree of ``model``, built once per model object (a few recent ones are
        kept; a model must not be changed after it was batched)."""
        key = id(model)
        hit = _CACHE.get(key)
        if hit is not None and hit[0] is model:
            _CACHE.move_to_end(key)
            return hit[1]
        tb = cls(model)
        _CACHE[key] = (model, tb)
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
        return tb

    def same_joints(self, other: TreeBatch) -> bool:
        """Whether ``other`` has the same joints, axes and placements (so the same kinematics),
        whatever its inertias."""
        return (
            self.parents == other.parents
            and np.array_equal(self.idx_q, other.idx_q)
            and np.array_equal(self.idx_v, other.idx_v)
            and np.array_equal(self.revolute, other.revolute)
            and np.array_equal(self.axis, other.axis)
            and np.array_equal(self.place_R, other.place_R)
            and np.array_equal(self.place_p, other.place_p)
        )

    def kinematics(
        self,
        Q: Array,
        V: Array | None = None,
        A: Array | None = None,
        *,
        base: TreeKinematics | None = None,
        from_joint: int = 1,
    ) -> TreeKinematics:
        """Placements of every joint for ``Q (T, nq)``; with ``V`` (and ``A``, default zero)
        also the joints' velocities and classical accelerations (:meth:`motion`).

        With ``base`` (placements at a ``Q`` that differs only in the coordinates of joints
        ``from_joint`` and after), the joints before ``from_joint`` are taken from it."""
        T, n = len(Q), len(self.parents)
        # joint-major while building (each joint's (T, 3, 3) block contiguous: one matrix
        # product per joint and constant, none for an identity placement); R = M Rot(a, q) by
        # columns for an axis of the frame, else R = M (I + sin q [a]× + (1 − cos q) [a]×²)
        if base is None or from_joint <= 1:
            R = np.empty((n, T, 3, 3))
            p = np.empty((n, T, 3))
            w = np.zeros((n, T, 3))
            R[0], p[0] = np.eye(3), 0.0
            from_joint = 1
        else:
            R = base.R.transpose(1, 0, 2, 3).copy()
            p = base.p.transpose(1, 0, 2).copy()
            w = base.w.transpose(1, 0, 2).copy()
        for i in range(from_joint, n):
            k = self.parents[i]
            q = Q[:, self.idx_q[i]]
            Rk = R[k].reshape(3 * T, 3)
            M = R[k] if self._unrotated[i] else (Rk @ self.place_R[i]).reshape(T, 3, 3)
            p[i] = p[k] if self._unmoved[i] else p[k] + (Rk @ self.place_p[i]).reshape(T, 3)
            a = self._along[i]
            if a >= 0:  # an axis of the joint frame: its column (and Rodrigues by columns)
                w[i] = M[:, :, a]
                if self.revolute[i]:
                    b, c = (a + 1) % 3, (a + 2) % 3
                    cq, sq = np.cos(q)[:, None], np.sin(q)[:, None]
                    R[i, :, :, a] = M[:, :, a]
                    R[i, :, :, b] = cq * M[:, :, b] + sq * M[:, :, c]
                    R[i, :, :, c] = cq * M[:, :, c] - sq * M[:, :, b]
                    continue
            else:
                w[i] = (M.reshape(3 * T, 3) @ self.axis[i]).reshape(T, 3)  # R a = M a
            if self.revolute[i]:
                Mf = M.reshape(3 * T, 3)
                K1 = (Mf @ self._skew[i]).reshape(T, 3, 3)
                K2 = (Mf @ self._skew2[i]).reshape(T, 3, 3)
                R[i] = M + np.sin(q)[:, None, None] * K1 + (1.0 - np.cos(q))[:, None, None] * K2
            else:
                R[i] = M
                p[i] += w[i] * q[:, None]
        R = np.ascontiguousarray(R.transpose(1, 0, 2, 3))
        p, w = (
            np.ascontiguousarray(p.transpose(1, 0, 2)),
            np.ascontiguousarray(w.transpose(1, 0, 2)),
        )
        kin = TreeKinematics(R, p, w)
        return kin if V is None else self.motion(kin, V, A)

    def _along_tree(self, x: Array) -> Array:
        """``y_i = Σ_{j ancestor of i, or i} x_j`` over the joints, ``x (T, njoints, k)``
        (parents come before their children; a loop of additions: a matrix product would go
        through BLAS, whose threads cost more than they save at these sizes)."""
        y = np.ascontiguousarray(x.transpose(1, 0, 2))
        for i in range(1, len(self.parents)):
            if self.parents[i] > 0:
                y[i] += y[self.parents[i]]
        return y.transpose(1, 0, 2)

    def _over_subtree(self, x: Array) -> Array:
        """``y_i = Σ_{j in the subtree of i} x_j`` over the joints, ``x (T, njoints, k)``."""
        y = np.ascontiguousarray(x.transpose(1, 0, 2))
        for i in range(len(self.parents) - 1, 0, -1):
            y[self.parents[i]] += y[i]
        return y.transpose(1, 0, 2)

    def _subspace(self, kin: TreeKinematics) -> tuple[Array, Array]:
        """Each joint's motion subspace as a twist at the world origin, angular and linear part
        ``(T, njoints, 3)``: ``(w, p × w)`` for a revolute joint, ``(0, w)`` for a prismatic."""
        rev = self.revolute[None, :, None]
        return np.where(rev, kin.w, 0.0), np.where(rev, _cross(kin.p, kin.w), kin.w)

    def motion(self, kin: TreeKinematics, V: Array, A: Array | None = None) -> TreeKinematics:
        """``kin`` (placements) with the joints' velocities and classical accelerations for
        ``V`` and ``A`` (default zero), ``(T, nv)``.

        All joints at once, as twists at the world origin: a body's twist is the sum of its
        ancestors' ``S_j·v_j`` and its spatial acceleration the sum of ``S_j·a_j + V_λ(j) ×
        S_j·v_j`` (``λ(j)`` the parent); the origin's velocity and classical acceleration
        follow (``ṗ = v_O + ω × p``, ``p̈ = a_O + α × p + ω × ṗ``)."""
        S_w, S_v = self._subspace(kin)
        qd = np.concatenate([np.zeros((len(V), 1)), V[:, self.idx_v[1:]]], axis=1)[..., None]
        Sw, Sv = S_w * qd, S_v * qd
        Vw = self._along_tree(Sw)
        Vv = self._along_tree(Sv)
        Pw, Pv = Vw[:, self._parent_idx], Vv[:, self._parent_idx]
        dw = _cross(Pw, Sw)
        dv = _cross(Pw, Sv) + _cross(Pv, Sw)
        if A is not None:
            qdd = np.concatenate([np.zeros((len(A), 1)), A[:, self.idx_v[1:]]], axis=1)[..., None]
            dw += S_w * qdd
            dv += S_v * qdd
        acc = self._along_tree(np.concatenate([dw, dv], axis=2))
        al, aO = acc[..., :3], acc[..., 3:]
        pd = Vv + _cross(Vw, kin.p)
        pdd = aO + _cross(al, kin.p) + _cross(Vw, pd)
        return TreeKinematics(kin.R, kin.p, kin.w, Vw, pd, al, pdd)

    def accelerate(self, kin: TreeKinematics, A: Array) -> TreeKinematics:
        """``kin`` made with ``V`` and zero acceleration, at acceleration ``A (T, nv)``: the
        accelerations are affine in ``A``, so only its share ``Σ S_j·a_j`` is added."""
        assert kin.omega is not None and kin.alpha is not None and kin.pdd is not None
        S_w, S_v = self._subspace(kin)
        qdd = np.concatenate([np.zeros((len(A), 1)), A[:, self.idx_v[1:]]], axis=1)[..., None]
        acc = self._along_tree(np.concatenate([S_w * qdd, S_v * qdd], axis=2))
        dal = acc[..., :3]
        dpdd = acc[..., 3:] + _cross(dal, kin.p)
        return TreeKinematics(
            kin.R, kin.p, kin.w, kin.omega, kin.pd, kin.alpha + dal, kin.pdd + dpdd
        )

    def frame_placements(self, kin: TreeKinematics, frame: int) -> tuple[Array, Array]:
        """World orientation ``(T, 3, 3)`` and origin ``(T, 3)`` of a Pinocchio frame."""
        j = self.frame_joint[frame]
        R = kin.R[:, j]
        return R @ self.frame_R[frame], kin.p[:, j] + R @ self.frame_t[frame]

    def frame_origin(self, kin: TreeKinematics, frame: int) -> Array:
        """World origin ``(T, 3)`` of a Pinocchio frame (:meth:`frame_placements`' second)."""
        j = self.frame_joint[frame]
        return kin.p[:, j] + kin.R[:, j] @ self.frame_t[frame]

    def frame_motion(self, kin: TreeKinematics, frame: int) -> tuple[Array, Array, Array]:
        """``(ω, v, a)`` of a frame's origin in world axes, ``(T, 3)`` each: the angular
        velocity, the linear velocity and the classical linear acceleration."""
        assert kin.omega is not None and kin.pd is not None
        assert kin.alpha is not None and kin.pdd is not None
        j = self.frame_joint[frame]
        r = self.frame_origin(kin, frame) - kin.p[:, j]
        om, al = kin.omega[:, j], kin.alpha[:, j]
        v = kin.pd[:, j] + _cross(om, r)
        a = kin.pdd[:, j] + _cross(al, r) + _cross(om, _cross(om, r))
        return om, v, a

    def frame_jacobian(self, kin: TreeKinematics, frame: int) -> Array:
        """The world-aligned linear Jacobian of a frame's origin, ``(T, 3, nv)``."""
        j = self.frame_joint[frame]
        origin = self.frame_origin(kin, frame)
        J = np.zeros((len(kin.p), 3, self.model.nv))
        while j > 0:
            col = kin.w[:, j]
            if self.revolute[j]:
                col = _cross(col, origin - kin.p[:, j])
            J[:, :, self.idx_v[j]] = col
            j = self.parents[j]
        return J

    def frame_angular_jacobian(self, kin: TreeKinematics, frame: int) -> Array:
        """The world-aligned angular Jacobian of a frame (its joint's), ``(T, 3, nv)``."""
        j = self.frame_joint[frame]
        J = np.zeros((len(kin.p), 3, self.model.nv))
        while j > 0:
            if self.revolute[j]:
                J[:, :, self.idx_v[j]] = kin.w[:, j]
            j = self.parents[j]
        return J

    def body_wrenches(self, kin: TreeKinematics) -> tuple[Array, Array]:
        """Each body's Newton–Euler wrench ``m·(a_c − g)`` and ``I·α + ω × I·ω + c × f``: force
        and moment about the world origin, ``(T, njoints, 3)`` each (``kin`` with ``V``, ``A``)."""
        assert kin.omega is not None and kin.alpha is not None and kin.pdd is not None
        R, om, al = kin.R, kin.omega, kin.alpha
        c = kin.p + np.einsum("tnij,nj->tni", R, self.com)
        r = c - kin.p
        a_c = kin.pdd + _cross(al, r) + _cross(om, _cross(om, r))
        I_w = R @ self.inertia[None] @ np.swapaxes(R, -1, -2)
        f = self.mass[None, :, None] * (a_c - self.gravity)
        m = (
            np.einsum("tnij,tnj->tni", I_w, al)
            + _cross(om, np.einsum("tnij,tnj->tni", I_w, om))
            + _cross(c, f)
        )
        return f, m

    def root_wrench(self, kin: TreeKinematics) -> Array:
        """``(T, 6)``: the wrench (force, then moment about the world origin) the world must
        apply to the whole tree to move it as ``kin`` (made with ``V`` and ``A``): the sum of
        the bodies' :meth:`body_wrenches` (Pinocchio's ``Σ oMi.act(f)`` over the root joints)."""
        f, m = self.body_wrenches(kin)
        return np.concatenate([f.sum(axis=1), m.sum(axis=1)], axis=1)

    def joint_torques(self, kin: TreeKinematics, f: Array, m: Array) -> Array:
        """``Σ Jᵀ·w``: the joint torques ``(T, nv)`` that wrenches ``(f, m)`` on the bodies (force,
        moment about the world origin, ``(T, njoints, 3)``) load the joints with: each joint
        carries its subtree's wrench, projected on its motion subspace."""
        T = f.shape[0]
        sub = self._over_subtree(np.concatenate([f, m], axis=2))
        S_w, S_v = self._subspace(kin)
        along = np.einsum("tnk,tnk->tn", S_w, sub[..., 3:]) + np.einsum(
            "tnk,tnk->tn", S_v, sub[..., :3]
        )
        tau = np.zeros((T, self.model.nv))
        tau[:, self.idx_v[1:]] = along[:, 1:]
        return tau

    def rnea(self, kin: TreeKinematics, A_ext: tuple[Array, Array] | None = None) -> Array:
        """Inverse dynamics ``(T, nv)`` of the states of ``kin`` (made with ``V`` and ``A``),
        with external wrenches ``A_ext = (force, moment about the world origin)`` on each
        joint's body, ``(T, njoints, 3)`` each (``None``: none)."""
        f, m = self.body_wrenches(kin)
        if A_ext is not None:
            f, m = f - A_ext[0], m - A_ext[1]
        return self.joint_torques(kin, f, m)


def rnea_frames(model: pin.Model, Q: Array, V: Array, A: Array) -> Array:
    """``pin.rnea`` of every frame, ``(T, nv)``: Pinocchio's ``rneaInParallel`` on one thread
    (one C++ call; a sweep's Dask workers already use the cores), or a loop where the build
    lacks it."""
    if not hasattr(pin, "rneaInParallel"):  # pragma: no cover - Pinocchio built without it
        data = model.createData()
        return np.array([pin.rnea(model, data, q, v, a) for q, v, a in zip(Q, V, A, strict=True)])
    out = pin.rneaInParallel(1, pin.ModelPool(model, 1), Q.T, V.T, A.T)
    return np.asarray(out, dtype=float).T.reshape(len(Q), model.nv)  # one frame: a vector
