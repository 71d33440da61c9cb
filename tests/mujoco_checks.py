"""The MuJoCo side of the MJCF export check: load the file in MuJoCo, read its addresses, and
compute the actuated-joint torques from ``mj_inverse`` (MuJoCo is a dev dependency only).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from exo_pin.errors import ExportError
from exo_pin.mechanism.model import Mechanism

if TYPE_CHECKING:  # pragma: no cover
    import mujoco


def _as_model(mjcf: str | mujoco.MjModel) -> mujoco.MjModel:
    import mujoco

    if isinstance(mjcf, mujoco.MjModel):
        return mjcf
    return mujoco.MjModel.from_xml_string(mjcf)


def mujoco_addresses(
    mj_model: mujoco.MjModel, mech: Mechanism
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Where each Pinocchio coordinate sits in MuJoCo's ``qpos`` and ``qvel``, by joint name.

    Returns:
        ``(qpos_adr, dof_adr)``, each shape ``(nq,)``: ``qpos[qpos_adr[k]] = q[k]`` and
        ``qvel[dof_adr[k]] = v[k]``.

    Raises:
        ExportError: a joint of the mechanism is missing from the MuJoCo model.
    """
    import mujoco

    model = mech.model
    qadr = np.empty(model.nq, dtype=np.intp)
    vadr = np.empty(model.nv, dtype=np.intp)
    for i in range(1, model.njoints):
        jid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, model.names[i])
        if jid < 0:
            raise ExportError(f"the MuJoCo model has no joint {model.names[i]!r}")
        qadr[model.joints[i].idx_q] = mj_model.jnt_qposadr[jid]
        vadr[model.joints[i].idx_v] = mj_model.jnt_dofadr[jid]
    return qadr, vadr


def mujoco_null_space(
    mj_model: mujoco.MjModel, mj_data: mujoco.MjData, mech: Mechanism
) -> NDArray[np.float64]:
    """``G`` (``v = G·v_act``, Pinocchio order) from MuJoCo's site Jacobians at ``mj_data``'s pose.

    ``mj_data`` must hold the position-stage results (after ``mj_kinematics`` + ``mj_comPos``,
    ``mj_forward`` or ``mj_inverse``). Every loop contributes the 3 rows of
    ``J_site_a − J_site_b``; the passive block is solved by least squares (for a planar
    mechanism the out-of-plane row is zero, and the equations are consistent).
    """
    import mujoco

    _, vadr = mujoco_addresses(mj_model, mech)
    rows = []
    for lp in mech.loops:
        jac = []
        for name in (lp.frame_a, lp.frame_b):
            sid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, name)
            if sid < 0:
                raise ExportError(f"the MuJoCo model has no site {name!r}")
            jacp = np.zeros((3, mj_model.nv))
            mujoco.mj_jacSite(mj_model, mj_data, jacp, None, sid)
            jac.append(jacp[:, vadr])
        rows.append(jac[0] - jac[1])
    jac_all = np.vstack(rows)
    aidx, pidx = mech.actuated_idx, mech.passive_idx
    G = np.zeros((mech.model.nv, len(aidx)))
    G[aidx, np.arange(len(aidx))] = 1.0
    G[pidx] = -np.linalg.lstsq(jac_all[:, pidx], jac_all[:, aidx], rcond=None)[0]
    return G


def mujoco_projected_torques(
    mjcf: str | mujoco.MjModel,
    mech: Mechanism,
    q: ArrayLike,
    v: ArrayLike,
    a: ArrayLike,
    tau_passive: ArrayLike | None = None,
    *,
    mj_data: mujoco.MjData | None = None,
) -> NDArray[np.float64]:
    """The actuated-joint torques from MuJoCo: ``u = Gᵀ·(qfrc_inverse − τ_passive)``.

    ``mj_inverse`` at ``(q, v, a)`` gives ``qfrc_inverse = M·a + c − qfrc_passive −
    qfrc_constraint``; the constraint part is MuJoCo's soft-constraint force, which ``Gᵀ``
    annihilates (``Gᵀ·Jᵀ = 0``), so only the projection is compared with a rigid model. ``G``
    comes from MuJoCo's own site Jacobians (:func:`mujoco_null_space`), not from Pinocchio.
    ``mj_inverse`` runs the position and velocity stages itself: no ``mj_forward`` first (which
    would overwrite ``qacc``).

    Args:
        mjcf: MJCF text from :func:`~exo_pin.export.mjcf.mechanism_to_mjcf`, or its compiled
            ``mujoco.MjModel``
            (compile once when calling in a loop).
        mech: the mechanism the file was exported from (joint names, actuated set, loops).
        q, v, a: an assembled configuration and consistent velocities and accelerations
            (e.g. from :func:`~exo_pin.mechanism.closure.dependent_motion`), Pinocchio order, shape
            ``(nv,)``.
        tau_passive: generalized forces the mechanism applies itself (the CS spring force on
            its slide), Pinocchio order; leave ``None`` when the spring is in the MJCF
            (``spring_stiffness_n_per_m``), where ``qfrc_passive`` already holds it.
        mj_data: a ``mujoco.MjData`` of the model to work in (allocated if omitted).

    Returns:
        ``u``, shape ``(n_act,)``, in :attr:`Mechanism.actuated` order [N·m or N].
    """
    import mujoco

    m = _as_model(mjcf)
    d = mj_data if mj_data is not None else mujoco.MjData(m)
    qadr, vadr = mujoco_addresses(m, mech)
    d.qpos[:] = m.qpos0
    d.qvel[:] = 0.0
    d.qacc[:] = 0.0
    d.qpos[qadr] = np.asarray(q, dtype=float)
    d.qvel[vadr] = np.asarray(v, dtype=float)
    d.qacc[vadr] = np.asarray(a, dtype=float)
    mujoco.mj_inverse(m, d)
    force = d.qfrc_inverse[vadr].copy()
    if tau_passive is not None:
        force -= np.asarray(tau_passive, dtype=float)
    return mujoco_null_space(m, d, mech).T @ force
