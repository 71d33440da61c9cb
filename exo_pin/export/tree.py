"""The Pinocchio tree read for the MJCF writer: numbers as text, poses, joint kinds and axes,
body and site names, inertia floors and an assembled reference configuration."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterator

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..errors import ExoPinError, ExportError
from ..mechanism.joints import JOINT_TYPES
from ..mechanism.model import Mechanism


def num(x: float) -> str:
    """Shortest text that round-trips ``x`` (``-0`` written as ``0``)."""
    x = float(x)
    if x == 0.0:
        return "0"
    if math.isfinite(x) and abs(x) < 1e15 and x == int(x):
        return str(int(x))
    return repr(x)


def vec(values: ArrayLike) -> str:
    return " ".join(num(v) for v in np.asarray(values, dtype=float).reshape(-1))


def quat_wxyz(rotation: NDArray[np.float64]) -> NDArray[np.float64]:
    """MuJoCo's quaternion order ``w x y z`` from a rotation matrix (``w ≥ 0``)."""
    c = pin.Quaternion(np.asarray(rotation, dtype=float)).normalized().coeffs()  # x y z w
    quat = np.array([c[3], c[0], c[1], c[2]])
    return -quat if quat[0] < 0 else quat


def set_pose(element: ET.Element, placement: pin.SE3) -> None:
    element.set("pos", vec(placement.translation))
    if not np.allclose(placement.rotation, np.eye(3), rtol=0.0, atol=1e-15):
        element.set("quat", vec(quat_wxyz(placement.rotation)))


def add_inertial(body: ET.Element, inertia: pin.Inertia) -> ET.Element:
    """``<inertial>`` of ``inertia`` (mass, centre of mass, full inertia about it) in ``body``."""
    full = inertia.inertia
    return ET.SubElement(
        body,
        "inertial",
        pos=vec(inertia.lever),
        mass=num(inertia.mass),
        fullinertia=vec([full[0, 0], full[1, 1], full[2, 2], full[0, 1], full[0, 2], full[1, 2]]),
    )


def joint_kind_axis(model: pin.Model, i: int) -> tuple[str, NDArray[np.float64]]:
    joint = model.joints[i]
    kind = joint.shortname()
    if joint.nq != 1 or joint.nv != 1:
        raise ExportError(
            f"joint {model.names[i]!r} has nq = {joint.nq}, nv = {joint.nv}: only one-dof "
            "revolute and prismatic joints can be exported"
        )
    entry = JOINT_TYPES.get(kind)
    if entry is not None:
        mj_kind = "hinge" if entry.kind == "revolute" else "slide"
        if entry.axis_index is not None:
            return mj_kind, np.eye(3)[entry.axis_index]
        axis = np.asarray(joint.extract().axis, dtype=float)
        return mj_kind, axis / np.linalg.norm(axis)
    raise ExportError(
        f"joint {model.names[i]!r} is a {kind}: only revolute and prismatic joints "
        "(aligned or unaligned) can be exported"
    )


def mjcf_body_names(model: pin.Model) -> list[str]:
    """The MuJoCo body name of each joint: its child link's frame, else ``<joint>_body``."""
    names = ["world"] + [f"{model.names[i]}_body" for i in range(1, model.njoints)]
    joint_frame = {
        f.parentJoint: k for k, f in enumerate(model.frames) if f.type == pin.FrameType.JOINT
    }
    for f in model.frames:
        i = f.parentJoint
        if f.type == pin.FrameType.BODY and i > 0 and f.parentFrame == joint_frame.get(i):
            names[i] = f.name
    used: set[str] = set()
    for i in range(1, model.njoints):
        if names[i] in used or names[i] == "world":
            names[i] = f"{model.names[i]}_body"
        used.add(names[i])
    return names


def site_frame_ids(mech: Mechanism, body_names: list[str]) -> list[int]:
    """Frames written as sites: every loop frame, fixed-link bodies and operational frames."""
    model = mech.model
    chosen: list[int] = []
    for lp in mech.loops:
        for fid in (lp.frame_a_id, lp.frame_b_id):
            if fid not in chosen:
                chosen.append(fid)
    for fid, f in enumerate(model.frames):
        if fid in chosen or f.type not in (pin.FrameType.BODY, pin.FrameType.OP_FRAME):
            continue
        if f.type == pin.FrameType.BODY and f.name in body_names:
            continue  # the body itself
        if f.parentJoint == 0 and f.type == pin.FrameType.BODY and f.placement.isIdentity():
            continue  # the fixed base link is the world body
        chosen.append(fid)
    return chosen


def principal_moments(inertia: pin.Inertia) -> NDArray[np.float64]:
    return np.linalg.eigvalsh(0.5 * (inertia.inertia + inertia.inertia.T))


def floored_bodies(
    model: pin.Model, body_names: list[str], floor: float
) -> list[tuple[str, NDArray[np.float64]]]:
    """The bodies with a principal moment below ``floor``, which MuJoCo raises to it.

    Raises:
        ExportError: the floor would raise a moment that is not degenerate (not zero within
            1e-12 of the body's largest moment): the floor must stay below every real moment.
    """
    out = []
    for i in range(1, model.njoints):
        moments = principal_moments(model.inertias[i])
        low = moments < floor
        if not low.any():
            continue
        real = low & (moments > 1e-12 * max(moments.max(), 0.0))
        if real.any():
            raise ExportError(
                f"inertia_floor_kgm2 = {num(floor)} kg·m² would raise body {body_names[i]!r}'s "
                f"principal moment {num(moments[real].max())} kg·m²; use a floor below it"
            )
        out.append((body_names[i], moments))
    return out


def assembled_reference(mech: Mechanism) -> NDArray[np.float64]:
    """:attr:`Mechanism.q_reference` closed to 1e-12 m (a declaration may round it)."""
    from ..mechanism.closure import solve_closure

    try:
        q_act = mech.q_reference[mech.actuated_idx]
        return solve_closure(mech, q_act, mech.q_reference, check_limits=False).q
    except ExoPinError:
        return np.asarray(mech.q_reference, dtype=float)


def children(model: pin.Model, i: int) -> Iterator[int]:
    return (j for j in range(1, model.njoints) if model.parents[j] == i)


MJ_MINVAL = 1e-15
"""MuJoCo's ``mjMINVAL``: the smallest principal moment ``boundinertia`` may keep [kg·m²]."""


def check_numerics(timestep_s: float, inertia_floor_kgm2: float) -> None:
    """A positive time step and an inertia floor MuJoCo accepts, or :class:`ExportError`."""
    if not math.isfinite(timestep_s) or timestep_s <= 0:
        raise ExportError(f"timestep_s must be a positive number of seconds, got {timestep_s!r}")
    if not math.isfinite(inertia_floor_kgm2) or inertia_floor_kgm2 < MJ_MINVAL:
        raise ExportError(
            f"inertia_floor_kgm2 must be at least MuJoCo's mjMINVAL = {MJ_MINVAL:g} kg·m², "
            f"got {inertia_floor_kgm2!r}"
        )


def add_header(
    root: ET.Element,
    *,
    inertia_floor_kgm2: float,
    timestep_s: float,
    gravity: ArrayLike,
    integrator: str | None = None,
) -> ET.Element:
    """``<compiler>`` (radians, inertias as given, ``boundinertia``) and ``<option>`` (time
    step, integrator if given, gravity, contacts off) under ``root``; returns the option."""
    ET.SubElement(
        root,
        "compiler",
        angle="radian",
        autolimits="true",
        inertiafromgeom="false",
        boundinertia=num(inertia_floor_kgm2),
    )
    attrs = {"timestep": num(timestep_s)}
    if integrator is not None:
        attrs["integrator"] = integrator
    attrs["gravity"] = vec(gravity)
    option = ET.SubElement(root, "option", attrs)
    ET.SubElement(option, "flag", contact="disable")
    return option
