"""The human model's inverse dynamics and body poses over all frames at once.

When every joint of the Pinocchio model is a one-dof joint (both shared OpenSim models are:
custom joints become chains of revolute and prismatic joints), the frames are computed together
by :class:`~exo_pin.dynamics.tree_batch.TreeBatch`, NumPy arrays over the frames (the
placements, and the loads' joint torques ``Σ Jᵀ·w``; the RNEA without loads is Pinocchio's, all
frames in one C++ call): the result equals Pinocchio's ``rnea`` with ``fext`` and
``updateFramePlacement`` frame by frame (tested to 1e-10 relative). Models with ball or free
joints keep the frame-by-frame loop of :mod:`exo_pin.human.osim`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..dynamics.tree_batch import TreeBatch, rnea_frames
from ..errors import ParameterError

__all__ = ["batched_tree", "poses_batched", "rnea_batched"]

Array = NDArray[np.float64]


def batched_tree(model: pin.Model) -> TreeBatch | None:
    """The batched tree of ``model``, or ``None`` when a joint has more than one dof."""
    if any(model.joints[j].nv != 1 or model.joints[j].nq != 1 for j in range(1, model.njoints)):
        return None
    try:
        return TreeBatch.of(model)
    except ParameterError:  # a one-dof joint that is neither revolute nor prismatic
        return None


def rnea_batched(
    tb: TreeBatch,
    Q: Array,
    V: Array,
    A: Array,
    frames: NDArray[np.intp],
    joints: NDArray[np.intp],
    wrench: Array,
) -> Array:
    """``rnea(q, v, a, f_ext)`` of every frame ``(T, nv)``, the loads given as rows ``(frame,
    joint, wrench [force, moment about the ground origin])`` (``HumanModel._world_wrenches``):
    Pinocchio's ``rnea`` without them minus the joint torques they load the joints with, on the
    batched placements (equal to the batched tree's RNEA to rounding)."""
    tau = rnea_frames(tb.model, Q, V, A)  # Pinocchio's rnea of every frame, one C++ call
    if not len(frames):
        return tau
    T, n = len(Q), tb.model.njoints
    F, M = np.zeros((T, n, 3)), np.zeros((T, n, 3))
    np.add.at(F, (frames, joints), wrench[:, :3])
    np.add.at(M, (frames, joints), wrench[:, 3:])
    return tau - tb.joint_torques(tb.kinematics(Q), F, M)  # RNEA is linear in the loads: Σ Jᵀ·w


def poses_batched(
    tb: TreeBatch, Q: Array, frames: dict[str, int]
) -> dict[str, tuple[Array, Array]]:
    """Over the frames, the pose in ground of each named Pinocchio frame: ``(R (T, 3, 3),
    p (T, 3))``."""
    kin = tb.kinematics(Q)
    return {name: tb.frame_placements(kin, f) for name, f in frames.items()}
