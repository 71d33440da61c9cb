"""A CasADi mirror of a fixed-base Pinocchio model.

The PyPI ``pin`` wheel has no ``pinocchio.casadi``, so this module walks the model's own data
(``parents``, ``jointPlacements``, ``inertias``, ``frames``, ``gravity``, ``armature``,
``idx_q``/``idx_v``) and rebuilds, in CasADi ``SX``, the same spatial-algebra recursions as
Pinocchio: frame placements, the recursive Newton–Euler algorithm (RNEA), the composite rigid
body algorithm (CRBA), and the residual, Jacobian and drift of point-coincidence loop closures.

Conventions are Pinocchio's: spatial motions and forces are stacked ``(linear, angular)``, each
body's quantities are expressed in its joint frame, SI units throughout ([m], [rad], [kg],
[N], [N·m]). Only 1-dof revolute and prismatic joints (aligned ``RX/RY/RZ/PX/PY/PZ`` or
``RevoluteUnaligned``/``PrismaticUnaligned``) are supported, so ``nq == nv`` and ``q̇ = v``.

Everything is built explicitly by :func:`build_symbolic`; nothing is computed at import time.
Batch evaluation and C code generation of these functions live in :mod:`exo_pin.symbolic.codegen`
(re-exported here); the spatial algebra is :mod:`.spatial` and the two recursions :mod:`.rnea`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np
import pinocchio as pin

from ..errors import ParameterError, UnknownFrameError, UnsupportedConstraintError
from .codegen import (
    CompilationFallbackWarning,
    CompiledFunction,
    batch,
    compile_function,
    compiled,
    default_cache_dir,
)
from .rnea import crba, rnea_pass
from .spatial import JointSpec, SXPair, compose, joint_transform, read_joints

if TYPE_CHECKING:
    from ..mechanism.model import Mechanism

__all__ = [
    "Anchor",
    "CompilationFallbackWarning",
    "CompiledFunction",
    "JointSpec",
    "LoopClosure",
    "SymbolicModel",
    "batch",
    "build_symbolic",
    "closed_chain_inverse_dynamics",
    "compile_function",
    "compiled",
    "default_cache_dir",
]

Anchor = int | str | tuple[int | str, pin.SE3]
"""A point attached to the model: a frame id or name, or ``(joint id or name, placement)``."""


# ----------------------------------------------------------------------------- the model


@dataclass(frozen=True, eq=False)
class LoopClosure:
    """Point-coincidence loop closures, as CasADi functions of the joint state.

    For k constraints the residual stacks, per constraint, the world position of anchor 1 minus
    that of anchor 2: ``r(q) = [ᵒp₁ − ᵒp₂]`` (3k) [m]. ``J(q) = ∂r/∂q`` (3k × nv) is the
    difference of the two point Jacobians in world axes (Pinocchio's ``LOCAL_WORLD_ALIGNED``
    constraint Jacobian). The anchors' relative classical acceleration is
    ``r̈ = J(q)·a + γ(q, v)`` [m/s²] with the drift ``γ = (∂(J·v)/∂q)·v``.

    Attributes:
        anchors: per constraint, ``((joint1, R1, p1), (joint2, R2, p2))`` with the anchor
            placements in their joint frames.
        residual: ``(q) -> r`` (3k).
        jacobian: ``(q) -> J`` (3k × nv).
        drift: ``(q, v) -> γ`` (3k), the acceleration of r at a = 0.
        acceleration: ``(q, v, a) -> J·a + γ`` (3k).
    """

    anchors: tuple[tuple[tuple[int, np.ndarray, np.ndarray], ...], ...]
    residual: ca.Function
    jacobian: ca.Function
    drift: ca.Function
    acceleration: ca.Function

    @property
    def size(self) -> int:
        """Number of scalar residuals (3 per constraint)."""
        return 3 * len(self.anchors)


@dataclass(frozen=True, eq=False)
class SymbolicModel:
    """CasADi ``SX`` mirror of a fixed-base revolute/prismatic ``pin.Model``.

    Build it with :func:`build_symbolic`. All functions take column vectors in Pinocchio's
    ordering (``idx_q``, ``idx_v``) and use the model's gravity at build time.

    Attributes:
        name: the model's name.
        nq: size of q (equals nv).
        nv: size of v.
        joints: per joint 1 … njoints − 1, what was read from the model.
        frame_names: names of ``model.frames``, by frame id.
        rnea: ``(q, v, a) -> tau``: τ = M(q)·a + C(q, v)·v + g(q) [N·m or N], armature included
            (``pin.rnea``).
        mass_matrix: ``(q) -> M``, the full symmetric joint-space inertia matrix with the
            armature on its diagonal (``pin.crba``, symmetrised).
        nonlinear_effects: ``(q, v) -> h``: h = C(q, v)·v + g(q) (``pin.nonLinearEffects``).
        gravity: ``(q) -> g``, the generalized gravity (``pin.computeGeneralizedGravity``).
    """

    name: str
    nq: int
    nv: int
    joints: tuple[JointSpec, ...]
    frame_names: tuple[str, ...]
    rnea: ca.Function
    mass_matrix: ca.Function
    nonlinear_effects: ca.Function
    gravity: ca.Function
    _q: ca.SX = field(repr=False)
    _v: ca.SX = field(repr=False)
    _a: ca.SX = field(repr=False)
    _oMi: tuple[SXPair, ...] = field(repr=False)
    _frames: tuple[tuple[int, np.ndarray, np.ndarray], ...] = field(repr=False)
    _qdot_from_v: ca.DM = field(repr=False)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of ``model.joints``, by joint id (``"universe"`` first)."""
        return ("universe", *(j.name for j in self.joints))

    def frame_id(self, frame: int | str) -> int:
        """The id of a frame given by id or name (raises :class:`UnknownFrameError`)."""
        return _lookup("frame", frame, self.frame_names)

    def joint_id(self, joint: int | str) -> int:
        """The id of a joint given by id or name (raises :class:`UnknownFrameError`)."""
        return _lookup("joint", joint, self.joint_names)

    def frame_placement(self, frame: int | str) -> ca.Function:
        """The world placement of a frame as a function of q.

        Args:
            frame: frame id or name in ``model.frames``.

        Returns:
            ``(q) -> (position, rotation)``: ᵒp_f (3×1) [m] and ᵒR_f (3×3), as
            ``data.oMf[frame]`` after ``pin.framesForwardKinematics``.
        """
        fid = self.frame_id(frame)
        parent, rot, p = self._frames[fid]
        r_w, p_w = compose(self._oMi[parent], (ca.DM(rot), ca.DM(p)))
        return ca.Function(
            f"frame_placement_{fid}",
            [self._q],
            [p_w, r_w],
            ["q"],
            ["position", "rotation"],
        )

    def closure(
        self, constraints: Sequence[pin.RigidConstraintModel | tuple[Anchor, Anchor]]
    ) -> LoopClosure:
        """Residual, Jacobian and drift of point-coincidence loop closures.

        Args:
            constraints: each either a ``pin.RigidConstraintModel`` of type ``CONTACT_3D`` in
                ``LOCAL_WORLD_ALIGNED`` (its ``joint1_id``, ``joint1_placement``, ``joint2_id``,
                ``joint2_placement`` are read), or a pair of anchors, each a frame id or name
                or a ``(joint id or name, pin.SE3 placement in that joint's frame)``.

        Returns:
            The :class:`LoopClosure` functions: residual r = ᵒp₁ − ᵒp₂ [m] per constraint,
            stacked, its Jacobian, and its drift.

        Raises:
            UnsupportedConstraintError: a constraint of another type or reference frame, or
                an entry that is neither a constraint model nor a pair of anchors.
            UnknownFrameError: an anchor names a frame or joint the model does not have.
        """
        anchors = tuple(self._constraint_anchors(i, c) for i, c in enumerate(constraints))
        if not anchors:
            raise UnsupportedConstraintError(0, "no constraint given")
        res = []
        for pair in anchors:
            points = [compose(self._oMi[jid], (ca.DM(rot), ca.DM(p)))[1] for jid, rot, p in pair]
            res.append(points[0] - points[1])
        r = ca.vertcat(*res)
        q, v, a = self._q, self._v, self._a
        jac = ca.jacobian(r, q) @ self._qdot_from_v  # ṙ = ∂r/∂q · q̇, q̇ = P·v
        gamma = ca.jacobian(jac @ v, q) @ (self._qdot_from_v @ v)
        return LoopClosure(
            anchors=anchors,
            residual=ca.Function("closure_residual", [q], [r], ["q"], ["r"]),
            jacobian=ca.Function("closure_jacobian", [q], [jac], ["q"], ["J"]),
            drift=ca.Function("closure_drift", [q, v], [gamma], ["q", "v"], ["gamma"]),
            acceleration=ca.Function(
                "closure_acceleration", [q, v, a], [jac @ a + gamma], ["q", "v", "a"], ["rddot"]
            ),
        )

    def _anchor(self, index: int, anchor: object) -> tuple[int, np.ndarray, np.ndarray]:
        if isinstance(anchor, int | np.integer | str):
            return self._frames[self.frame_id(anchor)]  # type: ignore[arg-type]
        if (
            isinstance(anchor, tuple)
            and len(anchor) == 2
            and isinstance(anchor[0], int | np.integer | str)
            and isinstance(anchor[1], pin.SE3)
        ):
            jid = self.joint_id(anchor[0])  # type: ignore[arg-type]
            return jid, np.array(anchor[1].rotation), np.array(anchor[1].translation)
        raise UnsupportedConstraintError(
            index,
            f"an anchor must be a frame id or name or a (joint, pin.SE3) pair, not {anchor!r}",
        )

    def _constraint_anchors(
        self, index: int, constraint: object
    ) -> tuple[tuple[int, np.ndarray, np.ndarray], ...]:
        if isinstance(constraint, pin.RigidConstraintModel):
            if constraint.type != pin.ContactType.CONTACT_3D:
                raise UnsupportedConstraintError(
                    index, f"type {constraint.type} is not mirrored; expected CONTACT_3D"
                )
            if constraint.reference_frame != pin.ReferenceFrame.LOCAL_WORLD_ALIGNED:
                raise UnsupportedConstraintError(
                    index,
                    f"reference frame {constraint.reference_frame} is not mirrored; "
                    "expected LOCAL_WORLD_ALIGNED",
                )
            return (
                self._anchor(index, (int(constraint.joint1_id), constraint.joint1_placement)),
                self._anchor(index, (int(constraint.joint2_id), constraint.joint2_placement)),
            )
        if isinstance(constraint, tuple | list) and len(constraint) == 2:
            return self._anchor(index, constraint[0]), self._anchor(index, constraint[1])
        raise UnsupportedConstraintError(
            index,
            "expected a pin.RigidConstraintModel or a pair of anchors, "
            f"got {type(constraint).__name__}",
        )


def _lookup(kind: str, key: int | str, names: Sequence[str]) -> int:
    if isinstance(key, str):
        if key in names:
            return names.index(key)
    elif isinstance(key, int | np.integer) and 0 <= int(key) < len(names):
        return int(key)
    raise UnknownFrameError(kind, key, names)


def build_symbolic(model: pin.Model) -> SymbolicModel:
    """Build the CasADi mirror of a fixed-base Pinocchio model.

    Forward pass, for each joint i with parent λ(i) (in joint-id order, so parents first; the
    joint's own velocity and acceleration are ``v[idx_v(i)]``, ``a[idx_v(i)]``):
    ``λMi = jointPlacement_i · X_J(q_i)``, ``ᵒMi = ᵒMλ · λMi``,
    ``v_i = iMλ·v_λ + S_i·v[i]``, ``a_i = iMλ·a_λ + S_i·a[i] + v_i × S_i·v[i]`` with
    ``a_0 = −g`` (so gravity enters as a base acceleration),
    ``f_i = I_i·a_i + v_i ×* I_i·v_i`` (spatial velocity [m/s, rad/s], acceleration
    [m/s², rad/s²], force [N, N·m], all in joint i's frame). Backward pass:
    ``τ[i] = S_iᵀ f_i + armature_i·a[i]``, ``f_λ += λMi·f_i``. The mass matrix comes from the
    composite inertias ``Iᶜ_λ += λXi* · Iᶜ_i · iXλ`` and ``M[j, i] = S_jᵀ · jXi* · Iᶜ_i S_i``
    for j on the path from i to the root (CRBA), with the armature on the diagonal.

    Args:
        model: a fixed-base model whose joints are all 1-dof revolute or prismatic.

    Returns:
        The :class:`SymbolicModel`.

    Raises:
        UnsupportedJointError: on the first joint of another type (free-flyer, spherical,
            planar, continuous/unbounded, helical, mimic, composite …).
    """
    if not isinstance(model, pin.Model):
        raise ParameterError(
            f"model must be a pinocchio.Model, however it is {type(model).__name__}"
        )
    joints = read_joints(model)
    nq, nv = int(model.nq), int(model.nv)
    q, v, a = ca.SX.sym("q", nq), ca.SX.sym("v", nv), ca.SX.sym("a", nv)
    limi: list[SXPair] = [(ca.SX.eye(3), ca.SX.zeros(3, 1))]
    omi: list[SXPair] = [(ca.SX.eye(3), ca.SX.zeros(3, 1))]
    for joint in joints:
        placement = (ca.DM(joint.placement_rotation), ca.DM(joint.placement_translation))
        lmi = compose(placement, joint_transform(joint, q[joint.idx_q]))
        limi.append(lmi)
        omi.append(compose(omi[joint.parent], lmi))

    neg_g = np.concatenate([-np.array(model.gravity.linear), -np.array(model.gravity.angular)])
    tau = rnea_pass(model, joints, limi, v, a, neg_g)
    h = rnea_pass(model, joints, limi, v, None, neg_g)
    g = rnea_pass(model, joints, limi, None, None, neg_g)
    mass = crba(model, joints, limi, nv)

    perm = np.zeros((nq, nv))
    for joint in joints:
        perm[joint.idx_q, joint.idx_v] = 1.0
    return SymbolicModel(
        name=str(model.name),
        nq=nq,
        nv=nv,
        joints=joints,
        frame_names=tuple(f.name for f in model.frames),
        rnea=ca.Function("rnea", [q, v, a], [tau], ["q", "v", "a"], ["tau"]),
        mass_matrix=ca.Function("mass_matrix", [q], [mass], ["q"], ["M"]),
        nonlinear_effects=ca.Function("nonlinear_effects", [q, v], [h], ["q", "v"], ["h"]),
        gravity=ca.Function("gravity", [q], [g], ["q"], ["g"]),
        _q=q,
        _v=v,
        _a=a,
        _oMi=tuple(omi),
        _frames=tuple(
            (int(f.parentJoint), np.array(f.placement.rotation), np.array(f.placement.translation))
            for f in model.frames
        ),
        _qdot_from_v=ca.DM(perm),
    )


def closed_chain_inverse_dynamics(mech: Mechanism) -> ca.Function:
    """The mirror of :func:`exo_pin.dynamics.inverse.inverse_dynamics` for a loaded mechanism.

    ``(q, v, a, tau_passive) -> (u, lam)`` from ``[S Jᵀ][u; λ] = rnea(q, v, a) − τ_p`` with the
    in-plane rows of the loop Jacobian, all in CasADi ``SX`` (map it, or compile it).
    """
    sym = build_symbolic(mech.model)
    closure = sym.closure(mech.constraint_models)
    nv, n_act = mech.model.nv, len(mech.actuated)
    q, v, a, tp = (ca.SX.sym(n, nv) for n in ("q", "v", "a", "tau_passive"))
    rows = [3 * k + r for k in range(len(mech.loops)) for r in mech.plane_rows]
    jac = closure.jacobian(q)[rows, :]
    sel = ca.DM.zeros(nv, n_act)
    for j, i in enumerate(mech.actuated_idx):
        sel[int(i), j] = 1.0
    sol = ca.solve(ca.horzcat(sel, jac.T), sym.rnea(q, v, a) - tp)
    return ca.Function(
        "closed_chain_inverse_dynamics",
        [q, v, a, tp],
        [sol[:n_act], sol[n_act:]],
        ["q", "v", "a", "tau_passive"],
        ["u", "lam"],
    )
