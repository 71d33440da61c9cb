"""The exoskeleton leg: its files, joint names, and the study's angles and points.

This module is the one place that knows how the leg's URDF joint coordinates relate to the
study's angles (:func:`leg_q_from_study`, :func:`study_from_leg_q`) and how a world (URDF) point
maps to the study's frame (:func:`study_xy`). The generic loader is :mod:`.model`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .model import Mechanism, load_mechanism
from .params import DEFAULT_PARAMS_PATH, LegParams, load_params

__all__ = [
    "DEFAULT_LOOPS_PATH",
    "DEFAULT_URDF_PATH",
    "LEG_JOINTS",
    "LEG_POINT_FRAMES",
    "leg_points",
    "leg_q_from_study",
    "load_leg",
    "study_from_leg_q",
    "study_xy",
]

URDF_DIR = DEFAULT_PARAMS_PATH.parent
DEFAULT_URDF_PATH = URDF_DIR / "exo_leg.urdf"
DEFAULT_LOOPS_PATH = URDF_DIR / "exo_leg.loops.json"

LEG_JOINTS = ("waist", "hip", "knee", "ankle", "rear_hip", "rear_knee", "cs_hinge", "cs_slide")
"""The leg's joints: the four human (actuated) joints, then the passive rear chain and CS."""


def load_leg(params: LegParams | str | Path | None = None) -> Mechanism:
    """Load the exoskeleton leg.

    Args:
        params: ``None`` for the committed leg (``urdf/exo_leg.urdf`` and its loops); a
            parameter file or :class:`LegParams` to build the URDF for other parameters in
            memory (nothing is written).
    """
    if params is None:
        return load_mechanism(
            DEFAULT_URDF_PATH, DEFAULT_LOOPS_PATH, params=load_params(DEFAULT_PARAMS_PATH)
        )
    from .urdfgen import leg_loops_json, leg_urdf

    p = params if isinstance(params, LegParams) else load_params(params)
    return load_mechanism(
        "<generated exo_leg.urdf>",
        "<generated exo_leg.loops.json>",
        params=p,
        urdf_text=leg_urdf(p),
        loops_text=leg_loops_json(p),
    )


# --- the leg's coordinates and the study's angles ------------------------------------------


def leg_q_from_study(
    theta_rad: ArrayLike,
    alpha_rad: ArrayLike,
    beta_rad: ArrayLike,
    beta1_rad: ArrayLike,
    spring_length_m: ArrayLike,
    mech: Mechanism,
) -> NDArray[np.float64]:
    """The leg's URDF coordinates ``q`` from the study's angles (see :mod:`.urdfgen`).

    Args:
        theta_rad: ``θ1…θ4`` [rad], shape ``(..., 4)``.
        alpha_rad, beta_rad, beta1_rad: the rear-chain angles [rad], shape ``(...)``.
        spring_length_m: the CS length ``L`` [m].
        mech: the leg (for the joint order).

    Returns:
        ``q``, shape ``(..., nq)``.
    """
    theta = np.asarray(theta_rad, dtype=float)
    alpha = np.asarray(alpha_rad, dtype=float)
    values = {
        "waist": theta[..., 0],
        "hip": theta[..., 1],
        "knee": theta[..., 2],
        "ankle": theta[..., 3],
        "rear_hip": alpha,
        "rear_knee": math.pi / 2 - np.asarray(beta_rad) - alpha,
        "cs_hinge": math.pi / 2 - np.asarray(beta1_rad) - alpha,
        "cs_slide": np.asarray(spring_length_m, dtype=float),
    }
    shape = np.broadcast_shapes(*(np.shape(v) for v in values.values()))
    q = np.empty((*shape, mech.model.nq))
    for name, v in values.items():
        q[..., mech.idx_q(name)] = v
    return q


def study_from_leg_q(q: ArrayLike, mech: Mechanism) -> dict[str, NDArray[np.float64]]:
    """The study's angles from the leg's URDF coordinates (inverse of :func:`leg_q_from_study`).

    Returns:
        ``theta_rad`` ``(..., 4)``, ``alpha_rad``, ``beta_rad``, ``beta1_rad`` [rad] and
        ``spring_length_m`` [m].
    """
    q = np.asarray(q, dtype=float)
    alpha = q[..., mech.idx_q("rear_hip")]
    theta = np.stack([q[..., mech.idx_q(j)] for j in ("waist", "hip", "knee", "ankle")], axis=-1)
    return {
        "theta_rad": theta,
        "alpha_rad": alpha,
        "beta_rad": math.pi / 2 - alpha - q[..., mech.idx_q("rear_knee")],
        "beta1_rad": math.pi / 2 - alpha - q[..., mech.idx_q("cs_hinge")],
        "spring_length_m": q[..., mech.idx_q("cs_slide")],
    }


def study_xy(p_world: ArrayLike) -> NDArray[np.float64]:
    """A world (URDF) point or force ``(x, y, z)`` → the study's ``(x, y)`` = ``(x, −z)``."""
    p = np.asarray(p_world, dtype=float)
    return np.stack([p[..., 0], -p[..., 2]], axis=-1)


LEG_POINT_FRAMES = {
    "O": "rear_hip",
    "A1": "waist",
    "A2": "hip",
    "A3": "knee",
    "A4": "ankle",
    "A5": "cs_pin_shank",
    "A6": "rear_knee",
    "toe": "toe",
}
"""The Pinocchio frame at each named point of the leg."""


def leg_points(
    mech: Mechanism, q: ArrayLike, data: pin.Data | None = None
) -> dict[str, NDArray[np.float64]]:
    """The leg's named points at ``q`` from Pinocchio's forward kinematics, study frame [m]."""
    data = data if data is not None else mech.new_data()
    pin.forwardKinematics(mech.model, data, np.asarray(q, dtype=float))
    out = {}
    for name, frame in LEG_POINT_FRAMES.items():
        fid = mech.model.getFrameId(frame)
        out[name] = study_xy(pin.updateFramePlacement(mech.model, data, fid).translation)
    return out
