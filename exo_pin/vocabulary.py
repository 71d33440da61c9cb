"""Names shared by the whole package, spelled once.

The four human joints of the sagittal model, in the study's order ``θ1…θ4``: the leg's actuated
joints (URDF joint names), the gait's quantities, the table columns and the printed reports all
take them from here.
"""

from __future__ import annotations

__all__ = ["HUMAN_JOINTS", "HUMAN_JOINT_LABELS", "HUMAN_JOINT_SYMBOLS"]

HUMAN_JOINTS: tuple[str, str, str, str] = ("waist", "hip", "knee", "ankle")
"""The four human joints, in the study's order (``θ1`` waist … ``θ4`` ankle)."""

HUMAN_JOINT_SYMBOLS: tuple[str, str, str, str] = ("theta1", "theta2", "theta3", "theta4")
"""The study's symbols of their angles, ASCII."""

HUMAN_JOINT_LABELS: tuple[str, ...] = tuple(
    f"θ{i + 1} {name}" for i, name in enumerate(HUMAN_JOINTS)
)
"""Their labels for people (``"θ1 waist"`` …)."""
