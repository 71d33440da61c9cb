"""Export a loaded :class:`~exo_pin.mechanism.model.Mechanism` to MJCF, for MuJoCo (an
independent engine).

:func:`mechanism_to_mjcf` writes the Pinocchio tree as nested MJCF bodies (one per joint, in
``model.parents`` order) with the joint placements, axes, inertias, armature and gravity of the
``pin.Model``, a site at every named frame and one ``<equality><connect site1 site2/>`` per
declared loop. The text is produced without importing MuJoCo (a dev dependency only); the
checks that load it in MuJoCo and compute the human-joint torques from ``mj_inverse`` live next
to the tests (``tests/mujoco_checks.py``).

Conventions of the exported file:

- Names: MuJoCo joints carry the Pinocchio joint names, bodies the URDF link names, sites the
  frame names and equalities the loop names. ``qpos`` = Pinocchio's ``q`` joint by joint (no
  ``ref`` offsets, radians); go by name, not by position.
- Loops: ``connect`` between two sites, so the constraint pulls the two frame origins together
  whatever the model's ``qpos0`` (MuJoCo's body/anchor form assumes the loop assembled at
  ``qpos0``, which ``q = 0`` is not). A keyframe ``reference`` holds the assembled
  :attr:`~exo_pin.mechanism.model.Mechanism.q_reference`.
- Joint ranges are written for information with ``limited="false"``: the loops keep the
  mechanism in its workspace, and a limit row in the constraint set would load the actuated
  joints in ``mj_inverse``. No damping, no friction loss, contacts disabled, visual geoms only.
- Inertias: written exactly as ``fullinertia`` about the centre of mass. MuJoCo refuses a
  principal moment below ``mjMINVAL`` = 1e-15 kg·m² (the leg's slender rods have a zero moment
  about their own axis), so the file sets ``<compiler boundinertia>`` (default
  :data:`DEFAULT_INERTIA_FLOOR_KGM2`): MuJoCo raises only those principal moments to the floor.
  For a planar mechanism whose hinges all turn about the plane's normal that moment is about an
  in-plane principal axis and never enters the planar dynamics; the tests measure it.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ExportError
from ..mechanism.model import Mechanism
from .tree import (
    add_header,
    add_inertial,
    assembled_reference,
    check_numerics,
    children,
    floored_bodies,
    joint_kind_axis,
    mjcf_body_names,
    num,
    set_pose,
    site_frame_ids,
    vec,
)

__all__ = [
    "DEFAULT_INERTIA_FLOOR_KGM2",
    "DEFAULT_TIMESTEP_S",
    "mechanism_to_mjcf",
    "write_mjcf",
]

DEFAULT_INERTIA_FLOOR_KGM2 = 1e-12
"""Lower bound MuJoCo applies to every principal moment of inertia [kg·m²] (its least: 1e-15)."""

DEFAULT_TIMESTEP_S = 1e-3
"""The exported ``<option timestep>`` [s] (integrator RK4)."""

_VISUAL_RADIUS_M = 0.012


# --- writing ---------------------------------------------------------------------------------


def mechanism_to_mjcf(
    mech: Mechanism,
    *,
    model_name: str | None = None,
    timestep_s: float = DEFAULT_TIMESTEP_S,
    inertia_floor_kgm2: float = DEFAULT_INERTIA_FLOOR_KGM2,
    spring_stiffness_n_per_m: float | None = None,
    spring_preload_n: float = 0.0,
    visual: bool = True,
) -> str:
    """The mechanism as MJCF text (MuJoCo ≥ 3; MuJoCo is not imported).

    Args:
        mech: a loaded mechanism with a fixed base and one-dof revolute/prismatic joints.
        model_name: the ``<mujoco model>`` name (default: the Pinocchio model's name).
        timestep_s: ``<option timestep>`` [s]; the integrator is RK4.
        inertia_floor_kgm2: ``<compiler boundinertia>`` [kg·m²], the smallest principal moment
            MuJoCo keeps; must be at least MuJoCo's ``mjMINVAL`` (1e-15).
        spring_stiffness_n_per_m: if given, the declared spring joint gets a MuJoCo joint spring
            (``stiffness``, ``springref``) with the force ``F = F0 + k·(L_ref − L)`` pushing the
            slide open, so that MuJoCo's ``qfrc_passive`` holds it. Default: no spring.
        spring_preload_n: the preload ``F0`` [N] (needs a positive stiffness).
        visual: add visual-only geoms (spheres at the joints, capsules along the links).

    Returns:
        The MJCF document as text.

    Raises:
        ExportError: a joint is not a one-dof revolute/prismatic joint, an argument is out of
            range, the inertia floor would raise a real (non-zero) principal moment, or a
            spring is asked for on a mechanism that declares none.
    """
    model = mech.model
    check_numerics(timestep_s, inertia_floor_kgm2)
    if spring_stiffness_n_per_m is not None:
        if mech.spring_joint is None or mech.spring_reference_length_m is None:
            raise ExportError("a spring was asked for, but the mechanism declares no spring joint")
        if not math.isfinite(spring_stiffness_n_per_m) or spring_stiffness_n_per_m <= 0:
            raise ExportError(
                "spring_stiffness_n_per_m must be a positive number of N/m, "
                f"got {spring_stiffness_n_per_m!r}"
            )
    elif spring_preload_n != 0.0:
        raise ExportError("spring_preload_n needs spring_stiffness_n_per_m")

    kinds = [("", np.zeros(3))] + [joint_kind_axis(model, i) for i in range(1, model.njoints)]
    body_names = mjcf_body_names(model)
    site_frames = site_frame_ids(mech, body_names)
    floored = floored_bodies(model, body_names, inertia_floor_kgm2)

    root = ET.Element("mujoco", model=model_name or model.name or "mechanism")
    source = mech.urdf_path.name if mech.urdf_path is not None else "a URDF given as text"
    loops = mech.loops_path.name if mech.loops_path is not None else "loops given as text"
    root.append(
        ET.Comment(
            f" Generated by exo_pin.export.mjcf from {source} and {loops}. qpos = Pinocchio q by "
            "joint name; loops are site-to-site connect constraints; joint ranges are "
            'informative (limited="false"). '
        )
    )
    if floored:
        listed = "; ".join(f"{n} {vec(ev)}" for n, ev in floored)
        root.append(
            ET.Comment(
                f" boundinertia raises principal moments below {num(inertia_floor_kgm2)} kg m^2 "
                f"to it. Bodies concerned (exact principal moments): {listed}. "
            )
        )
    add_header(
        root,
        inertia_floor_kgm2=inertia_floor_kgm2,
        timestep_s=timestep_s,
        gravity=model.gravity.linear,
        integrator="RK4",
    )
    if visual:
        default = ET.SubElement(root, "default")
        ET.SubElement(
            default, "geom", contype="0", conaffinity="0", group="1", rgba="0.3 0.5 0.8 1"
        )
        ET.SubElement(default, "site", size="0.008", rgba="0.9 0.2 0.2 1")

    worldbody = ET.SubElement(root, "worldbody")
    elements: dict[int, ET.Element] = {0: worldbody}
    mj_order: list[int] = []

    def add_body(i: int) -> None:
        kind, axis = kinds[i]
        body = ET.SubElement(elements[model.parents[i]], "body", name=body_names[i])
        set_pose(body, model.jointPlacements[i])
        add_inertial(body, model.inertias[i])
        iv = model.joints[i].idx_v
        lo, hi = model.lowerPositionLimit[iv], model.upperPositionLimit[iv]
        joint = ET.SubElement(
            body,
            "joint",
            name=model.names[i],
            type=kind,
            pos="0 0 0",
            axis=vec(axis),
            armature=num(model.armature[iv]),
            damping="0",
            limited="false",
        )
        if math.isfinite(lo) and math.isfinite(hi) and lo < hi:
            joint.set("range", f"{num(lo)} {num(hi)}")
        if (
            spring_stiffness_n_per_m is not None
            and model.names[i] == mech.spring_joint
            and mech.spring_reference_length_m is not None
        ):
            k = spring_stiffness_n_per_m
            joint.set("stiffness", num(k))
            # qfrc_passive = −k·(L − springref) = F0 + k·(L_ref − L)
            joint.set("springref", num(mech.spring_reference_length_m + spring_preload_n / k))
        elements[i] = body
        mj_order.append(i)
        for j in children(model, i):
            add_body(j)

    for i in children(model, 0):
        add_body(i)

    for fid in site_frames:
        frame = model.frames[fid]
        site = ET.SubElement(elements[frame.parentJoint], "site", name=frame.name)
        set_pose(site, frame.placement)
    if visual:
        _add_visuals(mech, elements, site_frames)
    # Sites and geoms go before child bodies (MJCF accepts any order; this reads better).
    for element in elements.values():
        bodies = [c for c in element if c.tag == "body"]
        for c in bodies:
            element.remove(c)
            element.append(c)

    equality = ET.SubElement(root, "equality")
    for lp in mech.loops:
        ET.SubElement(equality, "connect", name=lp.name, site1=lp.frame_a, site2=lp.frame_b)

    keyframe = ET.SubElement(root, "keyframe")
    q_assembled = assembled_reference(mech)
    q_ref = [q_assembled[model.joints[i].idx_q] for i in mj_order]
    ET.SubElement(keyframe, "key", name="reference", qpos=vec(q_ref))

    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def _add_visuals(mech: Mechanism, elements: dict[int, ET.Element], site_frames: list[int]) -> None:
    """Spheres at the joints and capsules from each body's origin to the points it carries."""
    model = mech.model
    for i, element in elements.items():
        if i == 0:
            continue
        ET.SubElement(element, "geom", type="sphere", size=num(2 * _VISUAL_RADIUS_M))
        ends = [model.jointPlacements[j].translation for j in children(model, i)] + [
            model.frames[f].placement.translation
            for f in site_frames
            if model.frames[f].parentJoint == i
        ]
        unique: list[NDArray[np.float64]] = []
        for p in ends:
            if np.linalg.norm(p) > 1e-9 and not any(np.allclose(p, u) for u in unique):
                unique.append(np.asarray(p, dtype=float))
        if not unique and np.linalg.norm(model.inertias[i].lever) > 1e-9:
            unique = [2.0 * model.inertias[i].lever]  # a uniform rod from the joint
        for p in unique:
            ET.SubElement(
                element,
                "geom",
                type="capsule",
                size=num(_VISUAL_RADIUS_M),
                fromto=f"0 0 0 {vec(p)}",
            )


def write_mjcf(
    mech: Mechanism, path: str | Path, *, overwrite: bool = False, **options: Any
) -> Path:
    """Write :func:`mechanism_to_mjcf` to ``path``.

    Args:
        mech: the mechanism.
        path: the MJCF file to write; its folder is created if needed.
        overwrite: replace an existing file (never the mechanism's own URDF or loop file).
        **options: keyword arguments of :func:`mechanism_to_mjcf`.

    Returns:
        The path written.

    Raises:
        ExportError: the file exists and ``overwrite`` is false, or it is one of the inputs.
    """
    path = Path(path)
    inputs = [p for p in (mech.urdf_path, mech.loops_path) if p is not None]
    if any(path.resolve() == p.resolve() for p in inputs):
        raise ExportError(f"{path} is an input of the mechanism; choose another file name")
    if path.exists() and not overwrite:
        raise ExportError(f"{path} exists; pass overwrite=True to replace it")
    text = mechanism_to_mjcf(mech, **options)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path
