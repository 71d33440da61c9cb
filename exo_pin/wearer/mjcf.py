"""The device on the wearer as MJCF, for MuJoCo (an independent engine), and MuJoCo's moments.

:func:`wearer_to_mjcf` writes the combined ``pin.Model`` of a :class:`WearerModel` (human plus
device) as nested MJCF bodies, one per one-dof joint (hinge or slide about its axis, in
``model.parents`` order), with the joint placements, the inertias about their centres of mass and
the gravity of the Pinocchio model. A site marks every human body's frame (named after the body,
so that ground loads can be placed by name) and each pin of the device's loops; each pin is one
``<equality><connect site1 site2/>``. The text is written without importing MuJoCo.

:func:`mujoco_wearer_moments` imports MuJoCo to compute the wearer's generalized forces from
``mj_inverse``: with ``v = N·v_h`` the combined model's velocity as a function of the wearer's
coordinate speeds (``N`` from MuJoCo's own site Jacobians of the connects and the human model's
coupling map), the wearer's moments are ``u = Nᵀ·(qfrc_inverse − Jᵀ·f_ground − τ_spring)``.
``Nᵀ`` annihilates MuJoCo's soft-constraint force (``Nᵀ·J_cᵀ = 0``), so only that projection is
comparable with rigid inverse dynamics.

Conventions of the file:

- ``qpos`` = Pinocchio's ``q`` joint by joint (no ``ref`` offsets, radians); go by joint name.
- Massless bodies (OpenSim's translation joints, the device's massless rods) keep zero mass;
  ``<compiler boundinertia>`` raises only zero principal moments (rods about their own axis, point
  masses) to the floor, which never enters the planar dynamics of these models.
- A connect pulls the full 3-D distance of its two sites together, where exo-pin's pins hold only
  in the device's plane (axial play across it). For a planar wearer both agree (the out-of-plane
  row is identically zero); for a 3-D wearer the file over-constrains the pins.
- Contacts disabled, no damping, joint limits off, no visual geoms except a sphere per site.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..errors import ExportError
from ..export.mjcf import DEFAULT_INERTIA_FLOOR_KGM2, DEFAULT_TIMESTEP_S
from ..export.tree import add_header, add_inertial, check_numerics, children
from ..export.tree import joint_kind_axis as _joint_kind_axis
from ..export.tree import num as _num
from ..export.tree import principal_moments as _principal_moments
from ..export.tree import set_pose as _set_pose
from ..export.tree import vec as _vec
from ..human.osim import PointLoad
from .device import WearerModel

if TYPE_CHECKING:  # pragma: no cover
    import mujoco

    from .motion import WearerMotion

__all__ = [
    "LOOP_PINS",
    "loop_sites",
    "mujoco_wearer_moments",
    "wearer_to_mjcf",
    "write_wearer_mjcf",
]

LOOP_PINS = (("knee", "knee_device", "knee_body"), ("cs", "cs_device", "cs_body"))
"""The two pins of each device leg: name, the device's frame, the wearer's frame."""


def _body_name(model: pin.Model, i: int) -> str:
    return f"{model.names[i]}_body"


def loop_sites(wm: WearerModel) -> list[tuple[str, str, str]]:
    """``(connect name, device site, wearer site)`` for every pin of every leg."""
    out = []
    for side, leg in wm.legs.items():
        for pin_name, a, b in LOOP_PINS:
            fa, fb = wm.model.frames[leg.frames[a]], wm.model.frames[leg.frames[b]]
            out.append((f"{side}_{pin_name}_pin", fa.name, fb.name))
    return out


def _check_floor(model: pin.Model, floor: float) -> None:
    """The floor may only raise degenerate (zero) principal moments."""
    for i in range(1, model.njoints):
        moments = _principal_moments(model.inertias[i])
        real = (moments < floor) & (moments > 1e-12 * max(moments.max(), 0.0))
        if real.any():
            raise ExportError(
                f"inertia_floor_kgm2 = {_num(floor)} kg·m² would raise body "
                f"{_body_name(model, i)!r}'s principal moment {_num(moments[real].max())} kg·m²; "
                "use a floor below it"
            )


def wearer_to_mjcf(
    wm: WearerModel,
    *,
    timestep_s: float = DEFAULT_TIMESTEP_S,
    inertia_floor_kgm2: float = DEFAULT_INERTIA_FLOOR_KGM2,
    spring: tuple[float, float] | None = None,
) -> str:
    """The wearer with the device as MJCF text (MuJoCo ≥ 3; MuJoCo is not imported).

    Args:
        wm: the combined model (:func:`~exo_pin.wearer.device.build_wearer`).
        timestep_s: ``<option timestep>`` [s].
        inertia_floor_kgm2: ``<compiler boundinertia>`` [kg·m²] (≥ MuJoCo's 1e-15).
        spring: ``(k [N/m], F0 [N])``: a linear MuJoCo joint spring on each CS slide with the
            force ``F = F0 + k·(L_ref − L)`` opening it (``stiffness``, ``springref``), so that
            ``qfrc_passive`` holds it. ``None``: no spring in the file.

    Raises:
        ExportError: a joint is not a one-dof revolute/prismatic joint, an argument is out of
            range, or the floor would raise a real principal moment.
    """
    model = wm.model
    check_numerics(timestep_s, inertia_floor_kgm2)
    if spring is not None:
        k, f0 = (float(x) for x in spring)
        if not (math.isfinite(k) and k > 0 and math.isfinite(f0)):
            raise ExportError(
                f"spring must be (k > 0 N/m, finite F0 N), got ({spring[0]!r}, {spring[1]!r})"
            )
        if not wm.legs:
            raise ExportError("a spring was asked for, but the model has no device legs")
    kinds = [("", np.zeros(3))] + [_joint_kind_axis(model, i) for i in range(1, model.njoints)]
    _check_floor(model, inertia_floor_kgm2)
    slides = {leg.v_idx[3]: leg for leg in wm.legs.values()}

    name = f"{wm.human.name}_wearer" if getattr(wm.human, "name", "") else "wearer"
    root = ET.Element("mujoco", model=name)
    root.append(
        ET.Comment(
            " Generated by exo_pin.wearer.mjcf: the human model plus the exoskeleton. qpos = "
            "Pinocchio q by joint name; loops are site-to-site connect constraints. "
        )
    )
    add_header(
        root,
        inertia_floor_kgm2=inertia_floor_kgm2,
        timestep_s=timestep_s,
        gravity=model.gravity.linear,
    )
    worldbody = ET.SubElement(root, "worldbody")
    named = set(wm.human.body_frame.values())
    pins = {f for _, a, b in loop_sites(wm) for f in (a, b)}
    site_frames = [
        fid
        for fid, frame in enumerate(model.frames)
        if (fid in named or frame.name in pins) and frame.parentJoint != 0
    ]
    carries = {model.frames[f].parentJoint for f in site_frames}
    # element[i]: the MuJoCo body holding joint i; offset[i]: joint i's frame in that body
    elements: dict[int, ET.Element] = {0: worldbody}
    offset: dict[int, pin.SE3] = {0: pin.SE3.Identity()}

    def mergeable(p: int) -> bool:
        """Joint ``p`` has no mass, no site and one child: its child joins its body."""
        return (
            p != 0
            and model.inertias[p].mass == 0.0
            and p not in carries
            and len(list(children(model, p))) == 1
        )

    def add_joint(i: int) -> None:
        p = model.parents[i]
        kind, axis = kinds[i]
        G = offset[p] * model.jointPlacements[i]
        if mergeable(p):
            body = elements[p]
            frame = G
        else:
            body = ET.SubElement(elements[p], "body", name=_body_name(model, i))
            _set_pose(body, G)
            frame = pin.SE3.Identity()
        elements[i], offset[i] = body, frame
        inertia = frame.act(model.inertias[i])
        if not mergeable(i):
            if inertia.mass <= 0.0:
                raise ExportError(
                    f"body {_body_name(model, i)!r} (joint {model.names[i]!r}) has no mass: "
                    "MuJoCo refuses a massless moving body; give the device's parts a mass"
                )
            add_inertial(body, inertia)
        iv = model.joints[i].idx_v
        joint = ET.SubElement(
            body,
            "joint",
            name=model.names[i],
            type=kind,
            pos=_vec(frame.translation),
            axis=_vec(frame.rotation @ axis),
            armature=_num(model.armature[iv]),
            damping="0",
            limited="false",
        )
        if spring is not None and iv in slides:
            k, f0 = spring
            # qfrc_passive = −k·(L − springref) = F0 + k·(L_ref − L)
            joint.set("stiffness", _num(k))
            joint.set("springref", _num(slides[iv].L_ref_m + f0 / k))
        for j in children(model, i):
            add_joint(j)

    for i in children(model, 0):
        add_joint(i)

    for fid in site_frames:
        frame = model.frames[fid]
        site = ET.SubElement(elements[frame.parentJoint], "site", name=frame.name, size="0.01")
        _set_pose(site, offset[frame.parentJoint] * frame.placement)
    # inertial first, then joints, sites, child bodies (the order MJCF reads best in)
    order = {"inertial": 0, "joint": 1, "site": 2, "body": 3}
    for element in {id(e): e for e in elements.values()}.values():
        kids = sorted(element, key=lambda c: order.get(c.tag, 4))
        for c in list(element):
            element.remove(c)
        element.extend(kids)
    if wm.legs:
        equality = ET.SubElement(root, "equality")
        for cname, a, b in loop_sites(wm):
            ET.SubElement(equality, "connect", name=cname, site1=a, site2=b)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def write_wearer_mjcf(
    wm: WearerModel, path: str | Path, *, overwrite: bool = False, **options: Any
) -> Path:
    """Write :func:`wearer_to_mjcf` to ``path`` (its folder is created).

    Raises:
        ExportError: the file exists and ``overwrite`` is false, or it is the wearer's model.
    """
    path = Path(path)
    src = Path(str(wm.human.path))
    if src.exists() and path.resolve() == src.resolve():
        raise ExportError(f"{path} is the wearer's model file; choose another file name")
    if path.exists() and not overwrite:
        raise ExportError(f"{path} exists; pass overwrite=True to replace it")
    text = wearer_to_mjcf(wm, **options)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


# --- MuJoCo side (imports mujoco) ----------------------------------------------------------


def _id(mj_model: mujoco.MjModel, kind: Any, name: str) -> int:
    import mujoco

    i = mujoco.mj_name2id(mj_model, kind, name)
    if i < 0:
        raise ExportError(f"the MuJoCo model has no {kind.name[6:].lower()} {name!r}")
    return int(i)


def _addresses(mj_model: mujoco.MjModel, model: pin.Model) -> tuple[NDArray[np.intp], ...]:
    import mujoco

    qadr = np.empty(model.nq, dtype=np.intp)
    vadr = np.empty(model.nv, dtype=np.intp)
    for i in range(1, model.njoints):
        jid = _id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, model.names[i])
        qadr[model.joints[i].idx_q] = mj_model.jnt_qposadr[jid]
        vadr[model.joints[i].idx_v] = mj_model.jnt_dofadr[jid]
    return qadr, vadr


def mujoco_wearer_moments(
    mjcf: str | mujoco.MjModel,
    wm: WearerModel,
    motion: WearerMotion,
    loads: Sequence[Sequence[PointLoad]],
    *,
    spring_force_N: dict[str, NDArray[np.float64]] | None = None,
) -> tuple[NDArray[np.float64], float]:
    """The wearer's generalized forces from MuJoCo's ``mj_inverse``, frame by frame.

    At each frame ``qpos, qvel, qacc`` are the motion's; the ground loads (force, point and
    torque in ground) go into ``xfrc_applied`` of their bodies (moved to the body's centre of
    mass). ``qfrc_inverse`` is the force the joints and the applied wrenches must supply, so the
    joints' share is ``qfrc_inverse − Jᵀ·xfrc`` (``mj_applyFT``, MuJoCo's Jacobians). The passive
    block of ``N`` solves MuJoCo's connect Jacobians (least squares: the out-of-plane rows are
    zero for a planar wearer); the human block is the coupling map of ``motion``.

    Args:
        mjcf: the text from :func:`wearer_to_mjcf` or its compiled model.
        wm, motion: the combined model and its motion (:func:`~exo_pin.wearer.motion.follow`).
        loads: per frame, the ground loads applied to the wearer.
        spring_force_N: per side, the CS force per frame, applied as a generalized force on the
            slide (leave ``None`` when the spring is in the file or absent).

    Returns:
        ``(u, residual_m)``: ``u`` of shape ``(T, n)`` in the wearer's coordinate order, and the
        largest connect violation ``|site1 − site2|`` over the frames [m] (a closure check).
    """
    import mujoco

    m = mjcf if isinstance(mjcf, mujoco.MjModel) else mujoco.MjModel.from_xml_string(mjcf)
    d = mujoco.MjData(m)
    model = wm.model
    qadr, vadr = _addresses(m, model)
    # a ground load acts on the MuJoCo body that carries its human body's site
    bodies = {
        b: int(m.site_bodyid[_id(m, mujoco.mjtObj.mjOBJ_SITE, model.frames[f].name)])
        for b, f in wm.human.body_frame.items()
        if model.frames[f].parentJoint != 0
    }
    pins = [
        (_id(m, mujoco.mjtObj.mjOBJ_SITE, a), _id(m, mujoco.mjtObj.mjOBJ_SITE, b))
        for _, a, b in loop_sites(wm)
    ]
    pas = wm.passive_idx
    act = np.setdiff1d(np.arange(model.nv), pas)
    T = len(motion.time_s)
    u = np.zeros((T, motion.coupling.shape[2]))
    worst = 0.0
    jac = np.zeros((3, m.nv))
    jb = np.zeros((3, m.nv))
    for i in range(T):
        d.qpos[:] = m.qpos0
        d.qpos[qadr] = motion.q[i]
        d.qvel[:] = 0.0
        d.qvel[vadr] = motion.v[i]
        d.qacc[:] = 0.0
        d.qacc[vadr] = motion.a[i]
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        d.xfrc_applied[:] = 0.0
        for ld in loads[i]:
            bid = bodies[ld.body]
            f = np.asarray(ld.force, float)
            p = np.asarray(ld.point, float)
            t = np.asarray(ld.torque, float)
            d.xfrc_applied[bid, :3] += f
            d.xfrc_applied[bid, 3:] += t + np.cross(p - d.xipos[bid], f)
        mujoco.mj_inverse(m, d)
        ground = np.zeros(m.nv)
        for bid in range(m.nbody):
            if np.any(d.xfrc_applied[bid]):
                mujoco.mj_applyFT(
                    m,
                    d,
                    d.xfrc_applied[bid, :3].copy(),
                    d.xfrc_applied[bid, 3:].copy(),
                    d.xipos[bid].copy(),
                    bid,
                    ground,
                )
        force = (d.qfrc_inverse - ground)[vadr]
        if spring_force_N is not None:
            for s, leg in wm.legs.items():
                if s in spring_force_N:
                    force[leg.v_idx[3]] -= spring_force_N[s][i]
        rows = []
        for sa, sb in pins:
            mujoco.mj_jacSite(m, d, jac, None, sa)
            mujoco.mj_jacSite(m, d, jb, None, sb)
            rows.append((jac - jb)[:, vadr])
            worst = max(worst, float(np.linalg.norm(d.site_xpos[sa] - d.site_xpos[sb])))
        Jh = motion.coupling[i]
        N = Jh.copy()
        if rows:
            Jc = np.vstack(rows)
            N[pas] = -np.linalg.lstsq(Jc[:, pas], Jc[:, act] @ Jh[act], rcond=None)[0]
        u[i] = N.T @ force
    return u, worst
