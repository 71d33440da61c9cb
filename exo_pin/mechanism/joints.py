"""The one table of joint types that exo-pin supports: 1-dof revolute and prismatic joints.

The loader (:mod:`.model`), the numeric closure (:mod:`.closure`), the CasADi mirror
(:mod:`exo_pin.symbolic`) and the MJCF export (:mod:`exo_pin.export`) all read it, so a joint
type is supported everywhere or nowhere.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = ["JOINT_TYPES", "SUPPORTED_JOINT_TYPES", "JointKind", "JointType", "is_prismatic"]

JointKind = Literal["revolute", "prismatic"]


@dataclass(frozen=True)
class JointType:
    """One supported Pinocchio joint type.

    Attributes:
        kind: ``"revolute"`` (q in [rad]) or ``"prismatic"`` (q in [m]).
        axis_index: 0, 1 or 2 for an axis along x, y or z; ``None`` for an unaligned axis
            (read from the joint itself).
    """

    kind: JointKind
    axis_index: int | None


JOINT_TYPES: dict[str, JointType] = {
    "JointModelRX": JointType("revolute", 0),
    "JointModelRY": JointType("revolute", 1),
    "JointModelRZ": JointType("revolute", 2),
    "JointModelPX": JointType("prismatic", 0),
    "JointModelPY": JointType("prismatic", 1),
    "JointModelPZ": JointType("prismatic", 2),
    "JointModelRevoluteUnaligned": JointType("revolute", None),
    "JointModelPrismaticUnaligned": JointType("prismatic", None),
}
"""Pinocchio's ``shortname()`` of each supported joint → its kind and axis."""

SUPPORTED_JOINT_TYPES: tuple[str, ...] = tuple(JOINT_TYPES)


def is_prismatic(shortname: str) -> bool:
    """Whether a Pinocchio joint type (``shortname()``) is a supported prismatic joint."""
    entry = JOINT_TYPES.get(shortname)
    return entry is not None and entry.kind == "prismatic"
