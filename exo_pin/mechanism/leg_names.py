"""The names the leg's URDF and loop declaration use: written by :mod:`.urdfgen`, read by
:class:`~.leg.Leg` (one table; the four human joints come from :mod:`exo_pin.vocabulary`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from ..vocabulary import HUMAN_JOINTS

__all__ = ["LEG_JOINTS", "LEG_NAMES", "LEG_POINT_FRAMES", "LegNames"]


@dataclass(frozen=True)
class LegNames:
    """The names the leg's URDF and loop declaration use (see :mod:`.urdfgen`).

    Attributes:
        human: the four human (actuated) joints, ``θ1…θ4``.
        rear_hip, rear_knee: the rear chain's joints (``α`` and ``β`` follow from them).
        cs_hinge, cs_slide: the CS strut's hinge at ``A6`` (``β1``) and its slide (``L``).
        knee_pin, cs_pin: the two loops (revolute pins).
        knee_frame: the knee joint's frame.
        knee_pin_front, knee_pin_rear: the knee pin's two anchor frames (thigh, rear link).
        cs_pin_shank, cs_rod_frame: the CS pin's two anchor frames (shank, CS rod's end).
        toe: the toe's frame.
        points: the Pinocchio frame at each named point of the study (``O``, ``A1`` … ``toe``).
    """

    human: tuple[str, str, str, str] = HUMAN_JOINTS
    rear_hip: str = "rear_hip"
    rear_knee: str = "rear_knee"
    cs_hinge: str = "cs_hinge"
    cs_slide: str = "cs_slide"
    knee_pin: str = "knee_pin"
    cs_pin: str = "cs_pin"
    knee_frame: str = "knee"
    knee_pin_front: str = "knee_pin_front"
    knee_pin_rear: str = "knee_pin_rear"
    cs_pin_shank: str = "cs_pin_shank"
    cs_rod_frame: str = "cs_pin_rod"
    toe: str = "toe"
    points: Mapping[str, str] = field(
        default_factory=lambda: MappingProxyType(
            {
                "O": "rear_hip",
                "A1": "waist",
                "A2": "hip",
                "A3": "knee",
                "A4": "ankle",
                "A5": "cs_pin_shank",
                "A6": "rear_knee",
                "toe": "toe",
            }
        )
    )

    @property
    def joints(self) -> tuple[str, ...]:
        """Every joint: the four human joints, then the passive rear chain and the CS."""
        return (*self.human, self.rear_hip, self.rear_knee, self.cs_hinge, self.cs_slide)


LEG_NAMES = LegNames()
LEG_JOINTS = LEG_NAMES.joints
"""The leg's joints: the four human (actuated) joints, then the passive rear chain and CS."""
LEG_POINT_FRAMES = dict(LEG_NAMES.points)
"""The Pinocchio frame at each named point of the leg."""
