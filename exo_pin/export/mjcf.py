"""Export a loaded :class:`~exo_pin.mechanism.model.Mechanism` to MJCF, for MuJoCo (an
independent engine).

:func:`mechanism_to_mjcf` writes the Pinocchio tree as nested MJCF bodies (one per joint, in
``model.parents`` order) with the joint placements, axes, inertias, armature and gravity of the
``pin.Model``, a site at every named frame and one ``<equality><connect site1 site2/>`` per
declared loop. The text is produced without importing MuJoCo (a dev dependency only);
:func:`mujoco_projected_torques` imports it to compute the human-joint torques from
``mj_inverse``.

Conventions of the exported file:

- Names: MuJoCo joints carry the Pinocchio joint names, bodies the URDF link names, sites the
  frame names and equalities the loop names. ``qpos`` = Pinocchio's ``q`` joint by joint (no
  ``ref`` offsets, radians); go by name (:func:`mujoco_addresses`), not by position.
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
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..errors import ExoPinError
from ..mechanism.model import Mechanism

if TYPE_CHECKING:  # pragma: no cover
    import mujoco

__all__ = [
    "DEFAULT_INERTIA_FLOOR_KGM2",
    "DEFAULT_TIMESTEP_S",
    "ExportError",
    "mechanism_to_mjcf",
    "mujoco_addresses",
    "mujoco_null_space",
    "mujoco_projected_torques",
    "write_mjcf",
]

DEFAULT_INERTIA_FLOOR_KGM2 = 1e-12
"""Lower bound MuJoCo applies to every principal moment of inertia [kg·m²] (its least: 1e-15)."""

DEFAULT_TIMESTEP_S = 1e-3
"""The exported ``<option timestep>`` [s] (integrator RK4)."""

_MJ_MINVAL = 1e-15
_HINGE = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}
_SLIDE = {"JointModelPX": 0, "JointModelPY": 1, "JointModelPZ": 2}
_VISUAL_RADIUS_M = 0.012


class ExportError(ExoPinError):
    """The mechanism cannot be exported, or the export would overwrite a file."""


# --- writing ---------------------------------------------------------------------------------


def _num(x: float) -> str:
    """Shortest text that round-trips ``x`` (``-0`` written as ``0``)."""
    x = float(x)
    if x == 0.0:
        return "0"
    if math.isfinite(x) and abs(x) < 1e15 and x == int(x):
        return str(int(x))
    return repr(x)


def _vec(values: ArrayLike) -> str:
    return " ".join(_num(v) for v in np.asarray(values, dtype=float).reshape(-1))


def _quat_wxyz(rotation: NDArray[np.float64]) -> NDArray[np.float64]:
    """MuJoCo's quaternion order ``w x y z`` from a rotation matrix (``w ≥ 0``)."""
    c = pin.Quaternion(np.asarray(rotation, dtype=float)).normalized().coeffs()  # x y z w
    quat = np.array([c[3], c[0], c[1], c[2]])
    return -quat if quat[0] < 0 else quat


def _set_pose(element: ET.Element, placement: pin.SE3) -> None:
    element.set("pos", _vec(placement.translation))
    if not np.allclose(placement.rotation, np.eye(3), rtol=0.0, atol=1e-15):
        element.set("quat", _vec(_quat_wxyz(placement.rotation)))


def _joint_kind_axis(model: pin.Model, i: int) -> tuple[str, NDArray[np.float64]]:
    joint = model.joints[i]
    kind = joint.shortname()
    if joint.nq != 1 or joint.nv != 1:
        raise ExportError(
            f"joint {model.names[i]!r} has nq = {joint.nq}, nv = {joint.nv}: only one-dof "
            "revolute and prismatic joints can be exported"
        )
    if kind in _HINGE or kind in _SLIDE:
        axis = np.zeros(3)
        axis[_HINGE.get(kind, _SLIDE.get(kind, 0))] = 1.0
        return ("hinge" if kind in _HINGE else "slide"), axis
    if kind in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
        axis = np.asarray(joint.extract().axis, dtype=float)
        return ("hinge" if "Revolute" in kind else "slide"), axis / np.linalg.norm(axis)
    raise ExportError(
        f"joint {model.names[i]!r} is a {kind}: only revolute and prismatic joints "
        "(aligned or unaligned) can be exported"
    )


def _body_names(model: pin.Model) -> list[str]:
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


def _site_frames(mech: Mechanism, body_names: list[str]) -> list[int]:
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


def _principal_moments(inertia: pin.Inertia) -> NDArray[np.float64]:
    return np.linalg.eigvalsh(0.5 * (inertia.inertia + inertia.inertia.T))


def _floored_bodies(
    model: pin.Model, body_names: list[str], floor: float
) -> list[tuple[str, NDArray[np.float64]]]:
    """The bodies with a principal moment below ``floor``, which MuJoCo raises to it.

    Raises:
        ExportError: the floor would raise a moment that is not degenerate (not zero within
            1e-12 of the body's largest moment): the floor must stay below every real moment.
    """
    out = []
    for i in range(1, model.njoints):
        moments = _principal_moments(model.inertias[i])
        low = moments < floor
        if not low.any():
            continue
        real = low & (moments > 1e-12 * max(moments.max(), 0.0))
        if real.any():
            raise ExportError(
                f"inertia_floor_kgm2 = {_num(floor)} kg·m² would raise body {body_names[i]!r}'s "
                f"principal moment {_num(moments[real].max())} kg·m²; use a floor below it"
            )
        out.append((body_names[i], moments))
    return out


def _assembled_reference(mech: Mechanism) -> NDArray[np.float64]:
    """:attr:`Mechanism.q_reference` closed to 1e-12 m (a declaration may round it)."""
    from ..mechanism.closure import solve_closure

    try:
        q_act = mech.q_reference[mech.actuated_idx]
        return solve_closure(mech, q_act, mech.q_reference, check_limits=False).q
    except ExoPinError:
        return np.asarray(mech.q_reference, dtype=float)


def _children(model: pin.Model, i: int) -> Iterator[int]:
    return (j for j in range(1, model.njoints) if model.parents[j] == i)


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
    if not math.isfinite(timestep_s) or timestep_s <= 0:
        raise ExportError(f"timestep_s must be a positive number of seconds, got {timestep_s!r}")
    if not math.isfinite(inertia_floor_kgm2) or inertia_floor_kgm2 < _MJ_MINVAL:
        raise ExportError(
            f"inertia_floor_kgm2 must be at least MuJoCo's mjMINVAL = {_MJ_MINVAL:g} kg·m², "
            f"got {inertia_floor_kgm2!r}"
        )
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

    kinds = [("", np.zeros(3))] + [_joint_kind_axis(model, i) for i in range(1, model.njoints)]
    body_names = _body_names(model)
    site_frames = _site_frames(mech, body_names)
    floored = _floored_bodies(model, body_names, inertia_floor_kgm2)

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
        listed = "; ".join(f"{n} {_vec(ev)}" for n, ev in floored)
        root.append(
            ET.Comment(
                f" boundinertia raises principal moments below {_num(inertia_floor_kgm2)} kg m^2 "
                f"to it. Bodies concerned (exact principal moments): {listed}. "
            )
        )
    ET.SubElement(
        root,
        "compiler",
        angle="radian",
        autolimits="true",
        inertiafromgeom="false",
        boundinertia=_num(inertia_floor_kgm2),
    )
    option = ET.SubElement(
        root,
        "option",
        timestep=_num(timestep_s),
        integrator="RK4",
        gravity=_vec(model.gravity.linear),
    )
    ET.SubElement(option, "flag", contact="disable")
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
        _set_pose(body, model.jointPlacements[i])
        inertia = model.inertias[i]
        full = inertia.inertia
        ET.SubElement(
            body,
            "inertial",
            pos=_vec(inertia.lever),
            mass=_num(inertia.mass),
            fullinertia=_vec(
                [full[0, 0], full[1, 1], full[2, 2], full[0, 1], full[0, 2], full[1, 2]]
            ),
        )
        iv = model.joints[i].idx_v
        lo, hi = model.lowerPositionLimit[iv], model.upperPositionLimit[iv]
        joint = ET.SubElement(
            body,
            "joint",
            name=model.names[i],
            type=kind,
            pos="0 0 0",
            axis=_vec(axis),
            armature=_num(model.armature[iv]),
            damping="0",
            limited="false",
        )
        if math.isfinite(lo) and math.isfinite(hi) and lo < hi:
            joint.set("range", f"{_num(lo)} {_num(hi)}")
        if spring_stiffness_n_per_m is not None and model.names[i] == mech.spring_joint:
            assert mech.spring_reference_length_m is not None
            k = spring_stiffness_n_per_m
            joint.set("stiffness", _num(k))
            # qfrc_passive = −k·(L − springref) = F0 + k·(L_ref − L)
            joint.set("springref", _num(mech.spring_reference_length_m + spring_preload_n / k))
        elements[i] = body
        mj_order.append(i)
        for j in _children(model, i):
            add_body(j)

    for i in _children(model, 0):
        add_body(i)

    for fid in site_frames:
        frame = model.frames[fid]
        site = ET.SubElement(elements[frame.parentJoint], "site", name=frame.name)
        _set_pose(site, frame.placement)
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
    q_assembled = _assembled_reference(mech)
    q_ref = [q_assembled[model.joints[i].idx_q] for i in mj_order]
    ET.SubElement(keyframe, "key", name="reference", qpos=_vec(q_ref))

    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def _add_visuals(mech: Mechanism, elements: dict[int, ET.Element], site_frames: list[int]) -> None:
    """Spheres at the joints and capsules from each body's origin to the points it carries."""
    model = mech.model
    for i, element in elements.items():
        if i == 0:
            continue
        ET.SubElement(element, "geom", type="sphere", size=_num(2 * _VISUAL_RADIUS_M))
        ends = [model.jointPlacements[j].translation for j in _children(model, i)] + [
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
                size=_num(_VISUAL_RADIUS_M),
                fromto=f"0 0 0 {_vec(p)}",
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


# --- MuJoCo side (imports mujoco) ----------------------------------------------------------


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
        mjcf: MJCF text from :func:`mechanism_to_mjcf`, or its compiled ``mujoco.MjModel``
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
