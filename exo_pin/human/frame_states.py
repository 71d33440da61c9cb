"""The human model at every frame of a motion, for the ID tool's route: one batched pass of
placements shared by the body poses that the loads and the stance checks need and by the loads'
share of the inverse dynamics (:mod:`exo_pin.human.tree_dynamics`; frame by frame for models
with ball or free joints).

The inverse dynamics of a one-dof tree is Pinocchio's ``rnea`` of every frame in one C++ call
(:func:`~exo_pin.dynamics.tree_batch.rnea_frames`) minus the joint torques the external wrenches
load the joints with (``Σ Jᵀ·w``, :meth:`~exo_pin.dynamics.tree_batch.TreeBatch.joint_torques`
on the placements): RNEA is linear in the external wrenches, so this is ``rnea`` with ``fext``
(equal to the batched tree's own RNEA to rounding, 1e-15 of the peak), without computing the
bodies' velocities and accelerations in NumPy."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import NDArray

from ..dynamics.tree_batch import TreeKinematics, rnea_frames
from ..errors import ParameterError
from .osim import HumanModel, PointLoad
from .tree_dynamics import batched_tree

__all__ = ["FrameStates"]

Array = NDArray[np.float64]


class FrameStates:
    """The human model at every frame of a motion, for the ID tool's route: the Pinocchio
    states, and (one-dof models) the batched kinematics shared by the body poses the loads and
    the stance checks need and by the loads' share of the inverse dynamics.

    Args:
        hm: the model.
        q, qd, qdd: the coordinates and their derivatives ``(T, n)`` (OpenSim order).
    """

    def __init__(self, hm: HumanModel, q: Array, qd: Array, qdd: Array) -> None:
        self.hm, self.q, self.qd, self.qdd = hm, q, qd, qdd
        self.tb = batched_tree(hm.model)
        self.kin: TreeKinematics | None = None
        if self.tb is not None:
            self.Qp, self.Vp, self.Ap, self.J = hm.pin_states(q, qd, qdd)
            self.kin = self.tb.kinematics(self.Qp)  # placements: poses and Jᵀ·w need no more

    def poses(self, bodies: Iterable[str]) -> dict[str, tuple[Array, Array]]:
        """Each body's orientation ``(T, 3, 3)`` and origin ``(T, 3)`` in ground."""
        names = sorted(set(bodies))
        if self.tb is None or self.kin is None:
            return self.hm.body_poses(self.q, names) if names else {}
        unknown = [b for b in names if b not in self.hm.body_frame]
        if unknown:
            raise ParameterError(f"{self.hm.path.name} has no bodies {unknown}")
        return {b: self.tb.frame_placements(self.kin, self.hm.body_frame[b]) for b in names}

    def inverse_dynamics(self, loads: Sequence[tuple[str, Array, Array, Array]]) -> Array:
        """The generalized forces ``(T, n)`` with ``loads``: ``(body, force, point, torque)``,
        each ``(T, 3)`` in ground (the same as ``HumanModel.inverse_dynamics_trajectory``)."""
        hm = self.hm
        if self.tb is None or self.kin is None:
            per_frame = [
                tuple(PointLoad(b, f[k], p[k], m[k]) for b, f, p, m in loads)
                for k in range(len(self.q))
            ]
            return hm.inverse_dynamics_trajectory(self.q, self.qd, self.qdd, per_frame)
        model = hm.model
        F, M = np.zeros((len(self.q), model.njoints, 3)), np.zeros((len(self.q), model.njoints, 3))
        for body, f, p, m in loads:
            if body not in hm.body_frame:
                raise ParameterError(
                    f"a load is applied to body '{body}', which {hm.path.name} does not have "
                    f"(bodies: {', '.join(sorted(hm.body_frame))})"
                )
            j = int(model.frames[hm.body_frame[body]].parentJoint)
            F[:, j] += f
            M[:, j] += m + np.cross(p, f)
        tau = rnea_frames(model, self.Qp, self.Vp, self.Ap) - self.tb.joint_torques(self.kin, F, M)
        return np.einsum("tvn,tv->tn", self.J, tau)
