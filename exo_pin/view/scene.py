"""The URDF's primitive visuals, read through Pinocchio's geometry model, as meshcat objects."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..errors import ParameterError
from ..mechanism.model import Mechanism

__all__ = [
    "Visual",
    "hex_colour",
    "meshcat_geometry",
    "reach_m",
    "rot_x",
    "urdf_text",
    "visuals_of",
]


@dataclass(frozen=True)
class Visual:
    """One primitive visual of the URDF, as Pinocchio's geometry model reads it."""

    index: int
    name: str
    kind: str  # "cylinder", "sphere" or "box"
    size_m: tuple[float, ...]  # (radius, length), (radius,) or (x, y, z)
    rgba: tuple[float, float, float, float]
    is_spring: bool


def urdf_text(mech: Mechanism) -> str:
    """The URDF the mechanism was built from."""
    if not mech.urdf_text:
        raise ParameterError(f"the mechanism ({mech.source}) carries no URDF text to draw from")
    return mech.urdf_text


def spring_joints(mech: Mechanism) -> set[int]:
    """The spring's slide joint and its parent: the bodies of the CS (cylinder and rod)."""
    if mech.spring_joint is None:
        return set()
    jid = mech.model.getJointId(mech.spring_joint)
    return {jid, mech.model.parents[jid]}


def visuals_of(mech: Mechanism, geom_model: pin.GeometryModel) -> list[Visual]:
    spring = spring_joints(mech)
    out = []
    for i, obj in enumerate(geom_model.geometryObjects):
        shape = type(obj.geometry).__name__
        if shape == "Cylinder":
            size: tuple[float, ...] = (obj.geometry.radius, 2.0 * obj.geometry.halfLength)
        elif shape == "Sphere":
            size = (obj.geometry.radius,)
        elif shape == "Box":
            size = tuple(float(v) for v in 2.0 * np.asarray(obj.geometry.halfSide))
        else:
            raise ParameterError(
                f"visual {obj.name!r} is a {shape}; the viewer draws cylinders, spheres and boxes"
            )
        r, g, b, a = (float(c) for c in obj.meshColor)
        rgba = (r, g, b, a)
        is_spring = obj.parentJoint in spring and shape == "Cylinder"
        out.append(Visual(i, obj.name, shape.lower(), size, rgba, is_spring))
    return out


def reach_m(v: Visual) -> float:
    """How far a visual reaches from its origin [m] (a bound, for framing the camera)."""
    if v.kind == "cylinder":
        return float(np.hypot(v.size_m[0], v.size_m[1] / 2))
    if v.kind == "sphere":
        return float(v.size_m[0])
    return float(np.linalg.norm(v.size_m) / 2)


def hex_colour(rgb: Sequence[float] | NDArray[np.float64]) -> int:
    r, g, b = (int(round(255 * min(max(float(c), 0.0), 1.0))) for c in rgb[:3])
    return (r << 16) | (g << 8) | b


def rot_x(angle: float) -> NDArray[np.float64]:
    c, s = math.cos(angle), math.sin(angle)
    m = np.eye(4)
    m[1:3, 1:3] = [[c, -s], [s, c]]
    return m


def meshcat_geometry(mcg: Any, v: Visual) -> Any:
    if v.kind == "cylinder":
        return mcg.Cylinder(v.size_m[1], v.size_m[0])
    if v.kind == "sphere":
        return mcg.Sphere(v.size_m[0])
    return mcg.Box(list(v.size_m))
