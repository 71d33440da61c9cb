"""Vectorised rigid-body algorithms of a planar fixed-base tree, over a batch of states at once.

NumPy arrays with a leading batch axis ``N`` replace Pinocchio's one-state-per-call loop for a
tree whose joints all move in the world x–z plane (revolute joints about ±y, prismatic joints
along an in-plane axis, joint placements rotated about y), as the leg is: world forward
kinematics, the in-plane Jacobians and drift ``γ = J̇·v`` of points, and the recursive
Newton–Euler algorithm (RNEA). The model's numbers are read from a ``pin.Model`` at run time, so
a changed geometry needs no code generation or compilation.

Conventions: a vector is its ``(x, z)`` world components; a rotation about ``+y`` by ``φ`` maps
``(x, z)`` to ``(c·x + s·z, −s·x + c·z)``; an angular velocity is its ``y`` component ``w``, and
``ω × r = w·(r_z, −r_x)``. Spatial motions are ``(v_x, v_z, w)`` at the world origin
(Featherstone), forces ``(f_x, f_z, n_y)``; a revolute joint of sign ``σ`` through ``p`` has the
subspace ``σ·(−p_z, p_x, 1)``, a prismatic one of world direction ``d`` has ``(d_x, d_z, 0)``.
``A_j = A_λ + S_j·a_j + V_j × S_j·v_j`` with ``A_0 = (−g, 0)``; ``F_j = I_j·A_j + V_j ×* I_j·V_j``;
``τ_j = S_j·Σ_{subtree} F``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..errors import NotPlanarError

__all__ = ["NotPlanarError", "PlanarState", "PlanarTree", "planar_tree"]

F64 = NDArray[np.float64]
Vec = tuple[F64, F64]
"""An in-plane vector field over the batch: ``(x, z)`` components, each ``(N,)``."""


@dataclass(frozen=True)
class _Joint:
    id: int
    parent: int
    idx: int
    revolute: bool
    sign: float  # revolute: ±1 (axis ±y); prismatic: unused
    axis_xz: tuple[float, float]  # prismatic: the in-plane axis in the joint frame
    place_angle: float
    place_xz: tuple[float, float]
    mass: float
    lever_xz: tuple[float, float]
    inertia_yy: float
    armature: float


@dataclass(frozen=True)
class PlanarState:
    """World placements and motion subspaces of every joint for a batch of ``q``.

    Attributes:
        cos, sin: of the world angle of each joint id's frame (index 0: the universe), ``(N,)``.
        pos: each joint frame's origin ``(x, z)`` [m].
        s: each joint's subspace ``(s_x, s_z, s_w)`` at the origin.
    """

    cos: list[F64]
    sin: list[F64]
    pos: list[Vec]
    s: list[tuple[F64, F64, F64]]

    def point(self, joint_id: int, local_xz: tuple[float, float]) -> Vec:
        """World ``(x, z)`` of a point fixed in a joint frame at local ``(x, z)``."""
        c, s, (px, pz) = self.cos[joint_id], self.sin[joint_id], self.pos[joint_id]
        lx, lz = local_xz
        return px + c * lx + s * lz, pz - s * lx + c * lz


@dataclass(frozen=True, eq=False)
class PlanarTree:
    """The numbers of a planar ``pin.Model`` that the batched algorithms need."""

    joints: tuple[_Joint, ...]
    nv: int
    gravity_xz: tuple[float, float]
    ancestors: tuple[tuple[int, ...], ...]

    def kinematics(self, q: F64) -> PlanarState:
        """World placements and subspaces at ``q`` ``(N, nq)``."""
        n = q.shape[0]
        one, zero = np.ones(n), np.zeros(n)
        phi: list[F64] = [zero]
        cos, sin, pos = [one], [zero], [(zero, zero)]
        subs: list[tuple[F64, F64, F64]] = [(zero, zero, zero)]
        for j in self.joints:
            c, s, (px, pz) = cos[j.parent], sin[j.parent], pos[j.parent]
            tx, tz = j.place_xz
            p0 = (px + c * tx + s * tz, pz - s * tx + c * tz)
            phi0 = phi[j.parent] + j.place_angle
            qi = q[:, j.idx]
            if j.revolute:
                phi_j = phi0 + j.sign * qi
                pos.append(p0)
                subs.append((-j.sign * p0[1], j.sign * p0[0], j.sign * one))
            else:
                phi_j = phi0
                c0, s0 = np.cos(phi0), np.sin(phi0)
                ax, az = j.axis_xz
                dx, dz = c0 * ax + s0 * az, -s0 * ax + c0 * az
                pos.append((p0[0] + dx * qi, p0[1] + dz * qi))
                subs.append((dx, dz, zero))
            phi.append(phi_j)
            cos.append(np.cos(phi_j))
            sin.append(np.sin(phi_j))
        return PlanarState(cos, sin, pos, subs)

    def point_jacobian(self, state: PlanarState, joint_id: int, point: Vec) -> F64:
        """``∂(ṗ_x, ṗ_z)/∂v`` ``(N, 2, nv)`` of a point fixed on body ``joint_id``."""
        jac = np.zeros((point[0].shape[0], 2, self.nv))
        for a in self.ancestors[joint_id]:
            sx, sz, sw = state.s[a]
            idx = self.joints[a - 1].idx
            jac[:, 0, idx] = sx + sw * point[1]
            jac[:, 1, idx] = sz - sw * point[0]
        return jac

    def velocities(self, state: PlanarState, v: F64) -> list[tuple[F64, F64, F64]]:
        """Spatial body velocities ``(v_x, v_z, w)`` at the origin per joint id."""
        zero = np.zeros(v.shape[0])
        out = [(zero, zero, zero)]
        for j in self.joints:
            vi = v[:, j.idx]
            (px, pz, pw), (sx, sz, sw) = out[j.parent], state.s[j.id]
            out.append((px + sx * vi, pz + sz * vi, pw + sw * vi))
        return out

    def accelerations(
        self,
        state: PlanarState,
        vel: list[tuple[F64, F64, F64]],
        v: F64,
        a: F64 | None,
        base_xz: tuple[float, float],
    ) -> list[tuple[F64, F64, F64]]:
        """Spatial accelerations at the origin; ``a=None`` stands for zero."""
        zero = np.zeros(v.shape[0])
        out = [(zero + base_xz[0], zero + base_xz[1], zero)]
        for j in self.joints:
            vi = v[:, j.idx]
            sx, sz, sw = state.s[j.id]
            ux, uz, uw = sx * vi, sz * vi, sw * vi
            vx, vz, w = vel[j.id]
            ax, az, aw = out[j.parent]
            # V × (S·v): (w·u_z − u_w·v_z, −w·u_x + u_w·v_x, 0)
            ax = ax + w * uz - uw * vz
            az = az - w * ux + uw * vx
            if a is not None:
                ai = a[:, j.idx]
                ax, az, aw = ax + sx * ai, az + sz * ai, aw + sw * ai
            out.append((ax, az, aw))
        return out

    @staticmethod
    def point_acceleration(vel: tuple[F64, F64, F64], acc: tuple[F64, F64, F64], point: Vec) -> Vec:
        """Classical acceleration ``(x, z)`` of a point fixed on a body of velocity ``vel``."""
        vx, vz, w = vel
        ax, az, aw = acc
        px, pz = point
        vpx, vpz = vx + w * pz, vz - w * px
        return ax + aw * pz + w * vpz, az - aw * px - w * vpx

    def rnea(
        self,
        state: PlanarState,
        v: F64,
        a: F64,
        vel: list[tuple[F64, F64, F64]] | None = None,
        acc_drift: list[tuple[F64, F64, F64]] | None = None,
    ) -> F64:
        """``τ = M(q)·a + C(q, v)·v + g(q)`` ``(N, nv)``, as ``pin.rnea`` (armature included).

        ``vel`` and ``acc_drift`` (the accelerations at ``a = 0`` without gravity, from
        :meth:`accelerations`) may be passed when already computed: the accelerations are
        affine in ``a`` and the base's, ``A_j = A⁰_j + A_base + Σ_{k ≤ j} S_k·a_k``.
        """
        base = (-self.gravity_xz[0], -self.gravity_xz[1])
        if vel is None:
            vel = self.velocities(state, v)
        if acc_drift is None:
            acc = self.accelerations(state, vel, v, a, base)
        else:
            n0 = np.zeros(v.shape[0])
            lin: list[tuple[F64, F64, F64]] = [(n0 + base[0], n0 + base[1], n0)]
            acc = [acc_drift[0]]
            for j in self.joints:
                ai = a[:, j.idx]
                sx, sz, sw = state.s[j.id]
                px, pz, pw = lin[j.parent]
                lin.append((px + sx * ai, pz + sz * ai, pw + sw * ai))
                dx, dz, dw = acc_drift[j.id]
                acc.append((dx + lin[-1][0], dz + lin[-1][1], dw + lin[-1][2]))
        n = v.shape[0]
        forces: list[list[F64]] = [[np.zeros(n)] * 3 for _ in range(len(self.joints) + 1)]
        for j in self.joints:
            cx, cz = state.point(j.id, j.lever_xz)
            m, inertia = j.mass, j.inertia_yy
            vx, vz, w = vel[j.id]
            ax, az, aw = acc[j.id]
            # momentum (h, L) of the body and its rate (dh, dL), about the origin
            hx, hz = m * (vx + w * cz), m * (vz - w * cx)
            ell = inertia * w + cz * hx - cx * hz
            dhx, dhz = m * (ax + aw * cz), m * (az - aw * cx)
            dl = inertia * aw + cz * dhx - cx * dhz
            # F = (dh, dL) + V ×* (h, L): linear w·(h_z, −h_x), angular v_z·h_x − v_x·h_z
            del ell  # ω × L vanishes in the plane
            forces[j.id] = [dhx + w * hz, dhz - w * hx, dl + vz * hx - vx * hz]
        tau = np.empty((n, self.nv))
        for j in reversed(self.joints):
            fx, fz, fw = forces[j.id]
            sx, sz, sw = state.s[j.id]
            tau[:, j.idx] = sx * fx + sz * fz + sw * fw
            if j.armature:
                tau[:, j.idx] += j.armature * a[:, j.idx]
            if j.parent > 0:
                p = forces[j.parent]
                forces[j.parent] = [p[0] + fx, p[1] + fz, p[2] + fw]
        return tau


@dataclass(frozen=True)
class _Spec:
    id: int
    name: str
    kind: str
    axis: np.ndarray
    parent: int
    idx_v: int
    placement_rotation: np.ndarray
    placement_translation: np.ndarray
    armature: float


_AXES = {"X": 0, "Y": 1, "Z": 2}


def _read_joints(model: pin.Model) -> list[_Spec]:
    """Each joint's kind, unit axis (joint frame) and placement; 1-dof R/P joints only."""
    out = []
    for jid in range(1, model.njoints):
        joint, name = model.joints[jid], model.names[jid]
        short = joint.shortname()
        if short in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
            axis = np.asarray(joint.extract().axis, dtype=float).reshape(3)
            axis = axis / np.linalg.norm(axis)
            kind = "revolute" if "Revolute" in short else "prismatic"
        elif len(short) == 12 and short[:11] in ("JointModelR", "JointModelP"):
            axis = np.eye(3)[_AXES[short[-1]]]
            kind = "revolute" if short[10] == "R" else "prismatic"
        else:
            raise NotPlanarError(f"joint {name!r} is a {short}, not a 1-dof revolute/prismatic")
        placement = model.jointPlacements[jid]
        out.append(
            _Spec(
                id=jid,
                name=name,
                kind=kind,
                axis=axis,
                parent=int(model.parents[jid]),
                idx_v=int(joint.idx_v),
                placement_rotation=np.array(placement.rotation),
                placement_translation=np.array(placement.translation),
                armature=float(model.armature[joint.idx_v]),
            )
        )
    return out


def _about_y(rot: np.ndarray, tol: float = 1e-12) -> float | None:
    """The angle of a rotation about +y, or ``None`` if it is not one."""
    off = [rot[0, 1], rot[1, 0], rot[1, 2], rot[2, 1], rot[1, 1] - 1.0]
    if max(abs(x) for x in off) > tol:
        return None
    return math.atan2(rot[0, 2], rot[0, 0])


def planar_tree(model: pin.Model) -> PlanarTree:
    """Read a model whose joints all move in the world x–z plane.

    Raises:
        NotPlanarError: a joint rotates about another axis, slides out of the plane, is placed
            with a rotation about another axis, or is not 1-dof revolute/prismatic; or gravity
            leaves the plane.
    """
    joints = []
    grav = np.array(model.gravity.linear, dtype=float)
    if abs(grav[1]) > 1e-12:
        raise NotPlanarError(f"gravity {grav.tolist()} has a y component")
    for spec in _read_joints(model):
        angle = _about_y(spec.placement_rotation)
        if angle is None:
            raise NotPlanarError(f"joint {spec.name!r} is placed with a rotation off the y axis")
        ax = spec.axis
        if spec.kind == "revolute":
            if abs(abs(ax[1]) - 1.0) > 1e-12:
                raise NotPlanarError(f"revolute joint {spec.name!r} has axis {ax.tolist()}, not ±y")
        elif abs(ax[1]) > 1e-12:
            raise NotPlanarError(f"prismatic joint {spec.name!r} slides out of the x–z plane")
        inertia = model.inertias[spec.id]
        lever = np.array(inertia.lever, dtype=float)
        joints.append(
            _Joint(
                id=spec.id,
                parent=spec.parent,
                idx=spec.idx_v,
                revolute=spec.kind == "revolute",
                sign=float(np.sign(ax[1])),
                axis_xz=(float(ax[0]), float(ax[2])),
                place_angle=angle,
                place_xz=(
                    float(spec.placement_translation[0]),
                    float(spec.placement_translation[2]),
                ),
                mass=float(inertia.mass),
                lever_xz=(float(lever[0]), float(lever[2])),
                inertia_yy=float(np.array(inertia.inertia)[1, 1]),
                armature=spec.armature,
            )
        )
    ancestors: list[tuple[int, ...]] = [()]
    for jid in range(1, model.njoints):
        chain, k = [], jid
        while k > 0:
            chain.append(k)
            k = int(model.parents[k])
        ancestors.append(tuple(chain))
    return PlanarTree(
        tuple(joints), int(model.nv), (float(grav[0]), float(grav[2])), tuple(ancestors)
    )
