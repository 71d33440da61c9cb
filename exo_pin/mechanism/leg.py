"""The exoskeleton leg: a :class:`Leg` over the generic :class:`~.model.Mechanism`.

A :class:`Leg` owns the leg's joint, loop and frame names (:class:`LegNames`), its parameters,
its reference configuration, and every conversion between the URDF and the study's conventions:
the joint coordinates ↔ the study's angles (:meth:`Leg.q_from_study`, :meth:`Leg.study_from_q`)
and world ``(x, y, z)`` ↔ the study's plane ``(x, y) = (x, −z)`` (:meth:`Leg.study_xy`,
:meth:`Leg.world_xz`), the one place that flips the vertical. The generic loader is
:mod:`.model`; the leg's torques are :func:`exo_pin.dynamics.leg_torques.leg_torques`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..errors import ModelFileError
from .leg_names import LEG_JOINTS, LEG_NAMES, LEG_POINT_FRAMES, LegNames
from .model import Mechanism, load_mechanism
from .params import DEFAULT_PARAMS_PATH, LegParams, load_params
from .urdfgen import leg_loops_json, leg_urdf

__all__ = [
    "DEFAULT_LOOPS_PATH",
    "DEFAULT_URDF_PATH",
    "LEG_JOINTS",
    "LEG_NAMES",
    "LEG_POINT_FRAMES",
    "Leg",
    "LegNames",
    "leg_points",
    "leg_q_from_study",
    "load_leg",
    "study_from_leg_q",
    "study_xy",
]

URDF_DIR = DEFAULT_PARAMS_PATH.parent
DEFAULT_URDF_PATH = URDF_DIR / "exo_leg.urdf"
"""The committed export of the default leg (kept byte-identical to the generator by a test)."""
DEFAULT_LOOPS_PATH = URDF_DIR / "exo_leg.loops.json"


@dataclass(frozen=True, eq=False, kw_only=True)
class Leg(Mechanism):
    """The exoskeleton leg: the generic mechanism plus its names, parameters and conventions.

    Attributes:
        params: the parameters it was built from.
        params_path: their file (``None`` for parameters given in memory).
        names: the joint, loop and frame names.
    """

    params: LegParams
    params_path: Path | None = None
    names: LegNames = LEG_NAMES

    def __post_init__(self) -> None:
        if self.spring_joint != self.names.cs_slide or self.spring_reference_length_m is None:
            raise ModelFileError(
                self.loops_path or self.source,
                "spring",
                f"the leg's spring must be the slide {self.names.cs_slide!r} with a reference "
                f"length, however it is {self.spring_joint!r}",
            )

    @property
    def reference_length_m(self) -> float:
        """The CS's reference length ``L_ref`` (at the neutral posture) [m]."""
        return float(self.spring_reference_length_m or 0.0)  # never 0: checked at creation

    @property
    def spring_slide(self) -> str:
        """The CS slide joint (the spring's)."""
        return self.names.cs_slide

    def q_from_study(
        self,
        theta_rad: ArrayLike,
        alpha_rad: ArrayLike,
        beta_rad: ArrayLike,
        beta1_rad: ArrayLike,
        spring_length_m: ArrayLike,
    ) -> NDArray[np.float64]:
        """The URDF coordinates ``q`` ``(..., nq)`` from the study's angles.

        Args:
            theta_rad: ``θ1…θ4`` [rad], shape ``(..., 4)``.
            alpha_rad, beta_rad, beta1_rad: the rear-chain angles [rad], shape ``(...)``.
            spring_length_m: the CS length ``L`` [m].
        """
        theta = np.asarray(theta_rad, dtype=float)
        alpha = np.asarray(alpha_rad, dtype=float)
        n = self.names
        values = {name: theta[..., i] for i, name in enumerate(n.human)}
        values[n.rear_hip] = alpha
        values[n.rear_knee] = math.pi / 2 - np.asarray(beta_rad) - alpha
        values[n.cs_hinge] = math.pi / 2 - np.asarray(beta1_rad) - alpha
        values[n.cs_slide] = np.asarray(spring_length_m, dtype=float)
        shape = np.broadcast_shapes(*(np.shape(v) for v in values.values()))
        q = np.empty((*shape, self.model.nq))
        for name, v in values.items():
            q[..., self.idx_q(name)] = v
        return q

    def study_from_q(self, q: ArrayLike) -> dict[str, NDArray[np.float64]]:
        """The study's angles from URDF coordinates (inverse of :meth:`q_from_study`).

        Returns:
            ``theta_rad`` ``(..., 4)``, ``alpha_rad``, ``beta_rad``, ``beta1_rad`` [rad] and
            ``spring_length_m`` [m].
        """
        q = np.asarray(q, dtype=float)
        n = self.names
        alpha = q[..., self.idx_q(n.rear_hip)]
        theta = np.stack([q[..., self.idx_q(j)] for j in n.human], axis=-1)
        return {
            "theta_rad": theta,
            "alpha_rad": alpha,
            "beta_rad": math.pi / 2 - alpha - q[..., self.idx_q(n.rear_knee)],
            "beta1_rad": math.pi / 2 - alpha - q[..., self.idx_q(n.cs_hinge)],
            "spring_length_m": q[..., self.idx_q(n.cs_slide)],
        }

    @staticmethod
    def study_xy(world_xz: ArrayLike, *, planar: bool = False) -> NDArray[np.float64]:
        """A world (URDF) point or force → the study's ``(x, y)`` = ``(x, −z)``.

        Args:
            world_xz: ``(..., 3)`` world vectors ``(x, y, z)``, or with ``planar`` the in-plane
                components ``(..., 2)`` = ``(x, z)`` (e.g. a loop's reaction rows).
        """
        p = np.asarray(world_xz, dtype=float)
        z = p[..., 1] if planar else p[..., 2]
        return np.stack([p[..., 0], -z], axis=-1)

    @staticmethod
    def world_xz(study_xy: ArrayLike) -> NDArray[np.float64]:
        """The study's ``(x, y)`` → the world's in-plane ``(x, z)`` = ``(x, −y)`` (inverse)."""
        p = np.asarray(study_xy, dtype=float)
        return np.stack([p[..., 0], -p[..., 1]], axis=-1)

    def points(self, q: ArrayLike, data: pin.Data | None = None) -> dict[str, NDArray[np.float64]]:
        """The leg's named points at ``q`` from Pinocchio's forward kinematics, study frame [m]."""
        data = data if data is not None else self.new_data()
        pin.forwardKinematics(self.model, data, np.asarray(q, dtype=float))
        out = {}
        for name, frame in self.names.points.items():
            fid = self.model.getFrameId(frame)
            out[name] = self.study_xy(pin.updateFramePlacement(self.model, data, fid).translation)
        return out


def load_leg(params: LegParams | str | Path | None = None) -> Leg:
    """Build the exoskeleton leg from its parameters, in memory (nothing is read but them).

    Every run builds the URDF and the loop declaration from the parameters it is given, so an
    edited parameter file always takes effect; the committed ``urdf/exo_leg.urdf`` and
    ``.loops.json`` are an export for other tools. Gravity is ``g_m_s2`` along the URDF's −z.

    Args:
        params: ``None`` for the default parameter file (``urdf/exo_leg.toml``), a parameter
            file, or :class:`LegParams`.

    Raises:
        ParameterError: the parameter file is missing or invalid (names the file and the key).
    """
    if isinstance(params, LegParams):
        p, path = params, None
        source = "the leg generated from parameters given in memory"
    else:
        path = Path(params) if params is not None else DEFAULT_PARAMS_PATH
        p = load_params(path)
        source = f"the leg generated from {path}"
    label = path.name if path is not None else "parameters"
    mech = load_mechanism(
        f"<exo_leg.urdf generated from {label}>",
        f"<exo_leg.loops.json generated from {label}>",
        urdf_text=leg_urdf(p, source=label),
        loops_text=leg_loops_json(p),
        source=source,
    )
    mech.model.gravity.linear = np.array([0.0, 0.0, -p.g_m_s2])
    fields = {f.name: getattr(mech, f.name) for f in dataclasses.fields(Mechanism)}
    return Leg(**fields, params=p, params_path=path)


# --- the same conversions as functions ------------------------------------------------------


def leg_q_from_study(
    theta_rad: ArrayLike,
    alpha_rad: ArrayLike,
    beta_rad: ArrayLike,
    beta1_rad: ArrayLike,
    spring_length_m: ArrayLike,
    mech: Leg,
) -> NDArray[np.float64]:
    """:meth:`Leg.q_from_study` as a function."""
    return mech.q_from_study(theta_rad, alpha_rad, beta_rad, beta1_rad, spring_length_m)


def study_from_leg_q(q: ArrayLike, mech: Leg) -> dict[str, NDArray[np.float64]]:
    """:meth:`Leg.study_from_q` as a function."""
    return mech.study_from_q(q)


def study_xy(p_world: ArrayLike) -> NDArray[np.float64]:
    """:meth:`Leg.study_xy`: a world point or force ``(x, y, z)`` → the study's ``(x, −z)``."""
    return Leg.study_xy(p_world)


def leg_points(
    mech: Leg, q: ArrayLike, data: pin.Data | None = None
) -> dict[str, NDArray[np.float64]]:
    """:meth:`Leg.points` as a function."""
    return mech.points(q, data)
