"""Spatial algebra in CasADi ``SX``, and the joints of a Pinocchio model read for the mirror.

Conventions are Pinocchio's: a placement is a pair ``(R, p)`` with ``x_parent = R·x_child + p``;
spatial motions are stacked ``(v, w)`` and forces ``(f, n)``, each expressed in its joint frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
import pinocchio as pin

from ..errors import UnsupportedJointError
from ..mechanism.joints import JOINT_TYPES, SUPPORTED_JOINT_TYPES, JointKind

SXPair = tuple[Any, Any]
"""A placement ``(R, p)``, a motion ``(v, w)`` or a force ``(f, n)`` (CasADi ``SX`` or ``DM``)."""


@dataclass(frozen=True, eq=False)
class JointSpec:
    """One joint of the mirrored model, read from the Pinocchio model.

    Attributes:
        id: index in ``model.joints`` (1 … njoints − 1).
        name: joint name.
        shortname: Pinocchio type, e.g. ``JointModelRZ``.
        kind: ``"revolute"`` (q in [rad]) or ``"prismatic"`` (q in [m]).
        axis: unit axis in the joint frame.
        aligned: 0, 1 or 2 for an axis along x, y or z; ``None`` for an unaligned axis.
        parent: index of the parent joint (0 is the universe).
        idx_q: index of the joint's coordinate in q.
        idx_v: index of the joint's coordinate in v.
        placement_rotation: rotation of ``model.jointPlacements[id]`` (3×3).
        placement_translation: translation of ``model.jointPlacements[id]`` [m].
        armature: rotor inertia added to the joint [kg·m²] or [kg].
    """

    id: int
    name: str
    shortname: str
    kind: JointKind
    axis: np.ndarray
    aligned: int | None
    parent: int
    idx_q: int
    idx_v: int
    placement_rotation: np.ndarray
    placement_translation: np.ndarray
    armature: float


def read_joints(model: pin.Model) -> tuple[JointSpec, ...]:
    """Read and check every joint of ``model`` (raises :class:`UnsupportedJointError`)."""
    specs = []
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        shortname = joint.shortname()
        name = model.names[jid]
        entry = JOINT_TYPES.get(shortname)
        if entry is None:
            raise UnsupportedJointError(name, jid, shortname, SUPPORTED_JOINT_TYPES)
        kind, aligned = entry.kind, entry.axis_index
        if aligned is not None:
            axis = np.eye(3)[aligned]
        else:
            axis = np.asarray(joint.extract().axis, dtype=float).reshape(3)
            norm = float(np.linalg.norm(axis))
            if not norm > 0.0:
                raise UnsupportedJointError(
                    name, jid, f"{shortname} with a zero axis", SUPPORTED_JOINT_TYPES
                )
            axis = axis / norm
        if joint.nq != 1 or joint.nv != 1:
            raise UnsupportedJointError(
                name, jid, f"{shortname} (nq={joint.nq}, nv={joint.nv})", SUPPORTED_JOINT_TYPES
            )
        placement = model.jointPlacements[jid]
        specs.append(
            JointSpec(
                id=jid,
                name=name,
                shortname=shortname,
                kind=kind,
                axis=axis,
                aligned=aligned,
                parent=int(model.parents[jid]),
                idx_q=int(joint.idx_q),
                idx_v=int(joint.idx_v),
                placement_rotation=np.array(placement.rotation),
                placement_translation=np.array(placement.translation),
                armature=float(model.armature[joint.idx_v]),
            )
        )
    return tuple(specs)


# ----------------------------------------------------------------------------- spatial algebra


def skew(p: ca.SX) -> ca.SX:
    """The matrix [p]× with [p]×·x = p × x."""
    return ca.vertcat(
        ca.horzcat(0, -p[2], p[1]),
        ca.horzcat(p[2], 0, -p[0]),
        ca.horzcat(-p[1], p[0], 0),
    )


def joint_transform(joint: JointSpec, qi: ca.SX) -> SXPair:
    """The joint's own motion X_J(q_i): rotation about, or translation along, its axis."""
    if joint.kind == "prismatic":
        return ca.SX.eye(3), ca.SX(ca.DM(joint.axis)) * qi
    c, s = ca.cos(qi), ca.sin(qi)
    if joint.aligned is not None:
        k = joint.aligned
        i, j = (k + 1) % 3, (k + 2) % 3
        rot = ca.SX.eye(3)
        rot[i, i], rot[i, j], rot[j, i], rot[j, j] = c, -s, s, c
    else:  # Rodrigues: R = I + sin q [a]× + (1 − cos q) [a]×²
        k_mat = ca.DM(skew_np(joint.axis))
        rot = ca.SX.eye(3) + s * k_mat + (1 - c) * ca.DM(k_mat @ k_mat)
    return rot, ca.SX.zeros(3, 1)


def skew_np(p: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])


def compose(a: SXPair, b: SXPair) -> SXPair:
    """(a·b): R = Ra·Rb, p = pa + Ra·pb."""
    return a[0] @ b[0], a[1] + a[0] @ b[1]


def motion_act_inv(m: SXPair, mot: SXPair) -> SXPair:
    """m⁻¹ acting on a motion: (Rᵀ(v − p × w), Rᵀw)."""
    rot, p = m
    v, w = mot
    return rot.T @ (v - ca.cross(p, w)), rot.T @ w


def force_act(m: SXPair, frc: SXPair) -> SXPair:
    """m acting on a force: (R f, R n + p × R f)."""
    rot, p = m
    rf = rot @ frc[0]
    return rf, rot @ frc[1] + ca.cross(p, rf)


def motion_cross(m1: SXPair, m2: SXPair) -> SXPair:
    """m1 × m2 for motions: (w1 × v2 + v1 × w2, w1 × w2)."""
    return ca.cross(m1[1], m2[0]) + ca.cross(m1[0], m2[1]), ca.cross(m1[1], m2[1])


def force_cross(m: SXPair, frc: SXPair) -> SXPair:
    """m ×* f for a motion m and a force f: (w × f, w × n + v × f)."""
    return ca.cross(m[1], frc[0]), ca.cross(m[1], frc[1]) + ca.cross(m[0], frc[0])


def inertia_apply(inertia: pin.Inertia, mot: SXPair) -> SXPair:
    """Spatial inertia times motion: f = m(v − c × w), n = I_c·w + c × f."""
    mass = float(inertia.mass)
    c = ca.DM(np.array(inertia.lever))
    f = mass * (mot[0] - ca.cross(c, mot[1]))
    return f, ca.DM(np.array(inertia.inertia)) @ mot[1] + ca.cross(c, f)


def inertia_apply_sx(mass: Any, lever: Any, rot_inertia: Any, mot: SXPair) -> SXPair:
    """:func:`inertia_apply` for an inertia given as symbols: mass, lever ``c`` (3×1) and the
    rotational inertia about the centre of mass (3×3)."""
    f = mass * (mot[0] - ca.cross(lever, mot[1]))
    return f, rot_inertia @ mot[1] + ca.cross(lever, f)


def act_inv_matrix(m: SXPair) -> ca.SX:
    """6×6 matrix of m⁻¹ acting on motions: [[Rᵀ, −Rᵀ[p]×], [0, Rᵀ]]."""
    rt = m[0].T
    return ca.vertcat(
        ca.horzcat(rt, -rt @ skew(m[1])),
        ca.horzcat(ca.SX.zeros(3, 3), rt),
    )


def subspace(joint: JointSpec) -> ca.DM:
    """Motion subspace S (6×1) of the joint in its own frame."""
    axis = joint.axis.reshape(3, 1)
    zero = np.zeros((3, 1))
    return ca.DM(np.vstack([axis, zero]) if joint.kind == "prismatic" else np.vstack([zero, axis]))
