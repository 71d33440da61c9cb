"""The recursive Newton–Euler (RNEA) and composite rigid body (CRBA) passes in CasADi ``SX``.

Both walk the joints read by :func:`~.spatial.read_joints` with the parent-to-child placements
``λMi(q)``; :func:`exo_pin.symbolic.mirror.build_symbolic` documents the recursions.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np
import pinocchio as pin

from .spatial import (
    JointSpec,
    SXPair,
    act_inv_matrix,
    force_act,
    force_cross,
    inertia_apply,
    inertia_apply_sx,
    motion_act_inv,
    motion_cross,
    subspace,
)


def rnea_pass(
    model: pin.Model,
    joints: tuple[JointSpec, ...],
    limi: list[SXPair],
    vel: ca.SX | None,
    acc: ca.SX | None,
    base_acc: np.ndarray,
) -> ca.SX:
    """τ by one RNEA pass; ``None`` stands for an identically zero v or a.

    ``base_acc`` is the universe's spatial acceleration (linear, angular), −g for gravity.
    """
    return rnea_with_forces(model, joints, limi, vel, acc, base_acc)[0]


def rnea_with_forces(
    model: pin.Model,
    joints: tuple[JointSpec, ...],
    limi: list[SXPair],
    vel: ca.SX | None,
    acc: ca.SX | None,
    base_acc: np.ndarray,
    fext: dict[int, SXPair] | None = None,
) -> tuple[ca.SX, list[SXPair]]:
    """:func:`rnea_pass` with external forces, and each joint's force after the backward pass.

    ``fext`` maps a joint id to the external force on its body, in the joint's frame (as
    Pinocchio's ``rnea(model, data, q, v, a, fext)``). The forces returned are ``data.f``: the
    force each joint transmits to its subtree, in its own frame (index 0 is the universe's).
    """
    vels, accs = forward_motions(joints, limi, vel, acc, base_acc)
    forces: list[SXPair] = [(ca.SX.zeros(3, 1), ca.SX.zeros(3, 1))]
    for joint in joints:
        fi = body_force(model.inertias[joint.id], vels[joint.id], accs[joint.id])
        if fext is not None and joint.id in fext:
            fi = (fi[0] - fext[joint.id][0], fi[1] - fext[joint.id][1])
        forces.append(fi)
    return backward_pass(joints, limi, forces, acc)


def forward_motions(
    joints: tuple[JointSpec, ...],
    limi: list[SXPair],
    vel: ca.SX | None,
    acc: ca.SX | None,
    base_acc: np.ndarray,
) -> tuple[list[SXPair], list[SXPair]]:
    """RNEA's forward pass: every joint's spatial velocity and acceleration in its own frame
    (index 0 is the universe's; ``None`` stands for an identically zero v or a)."""
    zero = (ca.SX.zeros(3, 1), ca.SX.zeros(3, 1))
    vels: list[SXPair] = [zero]
    accs: list[SXPair] = [(ca.SX(ca.DM(base_acc[:3])), ca.SX(ca.DM(base_acc[3:])))]
    for joint in joints:
        lmi = limi[joint.id]
        s = subspace(joint)
        s_lin, s_ang = s[:3], s[3:]
        vj = zero if vel is None else (s_lin * vel[joint.idx_v], s_ang * vel[joint.idx_v])
        vp = motion_act_inv(lmi, vels[joint.parent])
        vi = (vp[0] + vj[0], vp[1] + vj[1])
        ap = motion_act_inv(lmi, accs[joint.parent])
        cor = motion_cross(vi, vj)
        ai = (ap[0] + cor[0], ap[1] + cor[1])
        if acc is not None:
            ai = (ai[0] + s_lin * acc[joint.idx_v], ai[1] + s_ang * acc[joint.idx_v])
        vels.append(vi)
        accs.append(ai)
    return vels, accs


def body_force(inertia: pin.Inertia | tuple[Any, Any, Any], vi: SXPair, ai: SXPair) -> SXPair:
    """A body's inertial force ``I·a + v ×* I·v`` in its joint's frame; the inertia as numbers
    (``pin.Inertia``) or as symbols ``(mass, lever, I_c)``."""
    if isinstance(inertia, pin.Inertia):
        ia, iv = inertia_apply(inertia, ai), inertia_apply(inertia, vi)
    else:
        mass, lever, rot = inertia
        ia, iv = inertia_apply_sx(mass, lever, rot, ai), inertia_apply_sx(mass, lever, rot, vi)
    bias = force_cross(vi, iv)
    return ia[0] + bias[0], ia[1] + bias[1]


def backward_pass(
    joints: tuple[JointSpec, ...],
    limi: list[SXPair],
    forces: list[SXPair],
    acc: ca.SX | None,
) -> tuple[ca.SX, list[SXPair]]:
    """RNEA's backward pass from each body's own force (``forces``, by joint id): τ and the
    force each joint transmits to its subtree."""
    forces = list(forces)
    tau = ca.SX.zeros(len(joints), 1)
    for joint in reversed(joints):
        fi = forces[joint.id]
        tau[joint.idx_v] = ca.dot(subspace(joint), ca.vertcat(*fi))
        if acc is not None and joint.armature != 0.0:
            tau[joint.idx_v] += joint.armature * acc[joint.idx_v]
        if joint.parent > 0:
            fp = force_act(limi[joint.id], fi)
            prev = forces[joint.parent]
            forces[joint.parent] = (prev[0] + fp[0], prev[1] + fp[1])
    return tau, forces


def crba(model: pin.Model, joints: tuple[JointSpec, ...], limi: list[SXPair], nv: int) -> ca.SX:
    """Joint-space inertia matrix by the composite rigid body algorithm (full, symmetric)."""
    composite: list[ca.SX] = [ca.SX.zeros(6, 6)] + [
        ca.SX(ca.DM(np.array(model.inertias[j.id].matrix()))) for j in joints
    ]
    mass = ca.SX.zeros(nv, nv)
    by_id = {j.id: j for j in joints}
    for joint in reversed(joints):  # children have larger ids: composite[i] is complete here
        b = act_inv_matrix(limi[joint.id])
        if joint.parent > 0:
            composite[joint.parent] += b.T @ composite[joint.id] @ b
        force = composite[joint.id] @ subspace(joint)
        mass[joint.idx_v, joint.idx_v] = ca.dot(subspace(joint), force) + joint.armature
        child = joint
        while child.parent > 0:
            force = act_inv_matrix(limi[child.id]).T @ force
            child = by_id[child.parent]
            entry = ca.dot(subspace(child), force)
            mass[child.idx_v, joint.idx_v] = entry
            mass[joint.idx_v, child.idx_v] = entry
    return mass
